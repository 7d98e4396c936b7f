//! The model builder: a SMAL-format [`BodyModel`] from a template mesh, per-face part
//! labels, a kinematic tree and (optionally) example shapes or named shape directions.
//!
//! Every piece is derived from the part labels, so any segmented mesh becomes a poseable
//! model: joints at part boundaries ([`joints`]), skinning weights diffused from the
//! parts over the surface (`skinning`), shape directions by PCA of examples (`pca`),
//! and a left/right map when the template is mirror-symmetric ([`symmetry`]). The
//! built-in quadruped goes through [`build_model`] too. [`inputs`] reads the builder's
//! inputs from mesh and array files for `smalpets model build`.

pub mod inputs;
pub mod joints;
mod pca;
mod skinning;
pub mod symmetry;
pub(crate) mod topology;

pub use joints::JointSource;
pub use symmetry::Symmetry;

use crate::{BodyModel, ShapeFamily, SmalError};

/// One example shape for PCA: the template's vertices moved (same topology).
#[derive(Debug, Clone, PartialEq)]
pub struct ExampleShape {
    /// A family name ("cat", "horse"…): named examples become shape-family priors.
    pub name: Option<String>,
    /// `V × 3` vertices, same order as the template.
    pub vertices: Vec<f32>,
}

/// Where the shape space comes from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum ShapeBasis {
    /// No shape space (β has length 0).
    #[default]
    None,
    /// PCA of example shapes about the template (see `pca`(self)).
    Examples(Vec<ExampleShape>),
    /// Directions given as they are (`K` of them, each `V × 3`: the vertex offset per unit
    /// β), e.g. the built-in quadruped's named proportions.
    Directions(Vec<Vec<f32>>),
}

/// Everything the builder needs, already read into memory.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildInput {
    /// Name stored in the model.
    pub name: String,
    /// Template vertices, `V × 3`, SMAL frame (x forward, y left, z up).
    pub v_template: Vec<f32>,
    /// Triangles, `F × 3`.
    pub faces: Vec<[u32; 3]>,
    /// Part label of each face: the index of the joint that moves it.
    pub face_parts: Vec<u32>,
    /// Labels the skinning weights diffuse from (and the model keeps), when they differ
    /// from `face_parts`: the built-in quadruped gives the strip between two touching
    /// sibling parts to their parent. The joints always sit at `face_parts`'
    /// boundaries.
    pub skin_parts: Option<Vec<u32>>,
    /// Parent of each joint, -1 for the root (joint 0).
    pub parents: Vec<i32>,
    pub joint_names: Vec<String>,
    pub shapes: ShapeBasis,
}

/// Tunables of the builder; [`Default`] gives the values used for SMAL data and the
/// built-in quadruped.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildOptions {
    /// Rounds of neighbour averaging of the skinning weights (about one vertex ring each).
    pub smoothing_iterations: usize,
    /// Skinning influences kept per vertex.
    pub max_influences: usize,
    /// Standard deviation of each β coefficient in a family prior made from an example
    /// (β units, where the examples have unit spread): cov = family_std² · I.
    pub family_std: f32,
    /// Largest mirror mismatch accepted for a symmetry map, as a fraction of body size.
    pub symmetry_tolerance: f32,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            smoothing_iterations: 6,
            max_influences: 4,
            family_std: 0.1,
            symmetry_tolerance: 1e-3,
        }
    }
}

/// What the builder found, for the CLI to print and tests to check.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildReport {
    /// How each joint's regressor row was found.
    pub joint_sources: Vec<JointSource>,
    /// The detected mirror map, if the template is symmetric.
    pub symmetry: Option<Symmetry>,
    /// Largest extent of the template's bounding box (the "body size").
    pub body_size: f32,
    /// Root second moment of each PCA component, in model units (empty unless examples).
    pub shape_stds: Vec<f64>,
    /// β of each example shape (empty unless examples).
    pub example_betas: Vec<Vec<f32>>,
}

/// Builds a body model; see the module docs for how each part is derived.
pub fn build_model(
    input: &BuildInput,
    options: &BuildOptions,
) -> Result<(BodyModel, BuildReport), SmalError> {
    check_input(input)?;
    let nv = input.v_template.len() / 3;
    let vp = topology::VertexParts::new(nv, &input.faces, &input.face_parts);
    let children = topology::children(&input.parents);
    let neighbours = topology::vertex_neighbours(nv, &input.faces);

    let (j_regressor, joint_sources) = joints::joint_regressor(&vp, &input.parents, &children);
    let skin_vp = input
        .skin_parts
        .as_ref()
        .map(|parts| topology::VertexParts::new(nv, &input.faces, parts));
    let weights = skinning::skinning_weights(
        skin_vp.as_ref().unwrap_or(&vp),
        &neighbours,
        &input.parents,
        &children,
        options.smoothing_iterations,
        options.max_influences,
    );

    let body_size = body_size(&input.v_template);
    let symmetry = symmetry::detect(&input.v_template, options.symmetry_tolerance * body_size);

    let (shapedirs, shape_stds, example_betas, families) = match &input.shapes {
        ShapeBasis::None => (Vec::new(), Vec::new(), Vec::new(), Vec::new()),
        ShapeBasis::Directions(dirs) => (dirs.concat(), Vec::new(), Vec::new(), Vec::new()),
        ShapeBasis::Examples(ex) => {
            let views: Vec<&[f32]> = ex.iter().map(|e| e.vertices.as_slice()).collect();
            let p = pca::pca(&input.v_template, &views);
            let k = p.stds.len();
            let var = options.family_std * options.family_std;
            let families = ex
                .iter()
                .zip(&p.example_betas)
                .filter_map(|(e, b)| {
                    e.name.as_ref().map(|name| ShapeFamily {
                        name: name.clone(),
                        mean: b.clone(),
                        cov: (0..k * k)
                            .map(|i| if i % (k + 1) == 0 { var } else { 0.0 })
                            .collect(),
                    })
                })
                .collect();
            (p.directions, p.stds, p.example_betas, families)
        }
    };

    let model = BodyModel {
        name: input.name.clone(),
        v_template: input.v_template.clone(),
        faces: input.faces.clone(),
        shapedirs,
        posedirs: None,
        j_regressor,
        weights,
        parents: input.parents.clone(),
        joint_names: input.joint_names.clone(),
        sym_idx: symmetry.as_ref().map(|s| s.sym_idx.clone()),
        face_parts: Some(
            input
                .skin_parts
                .as_ref()
                .unwrap_or(&input.face_parts)
                .clone(),
        ),
        families,
        pose_prior: None,
    };
    let report = BuildReport {
        joint_sources,
        symmetry,
        body_size,
        shape_stds,
        example_betas,
    };
    Ok((model, report))
}

/// Largest extent of the axis-aligned bounding box of `verts` (V × 3).
pub fn body_size(verts: &[f32]) -> f32 {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in verts.chunks_exact(3) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f32::max)
}

fn bad(problem: String) -> SmalError {
    SmalError::Build { problem }
}

fn check_input(input: &BuildInput) -> Result<(), SmalError> {
    let n = input.v_template.len();
    if n == 0 || !n.is_multiple_of(3) {
        return Err(bad(format!(
            "the template has {n} coordinates, which is not a positive multiple of 3"
        )));
    }
    let nv = n / 3;
    if input.v_template.iter().any(|x| !x.is_finite()) {
        return Err(bad("the template has a non-finite vertex coordinate".into()));
    }
    if input.faces.is_empty() {
        return Err(bad("the template has no faces".into()));
    }
    if let Some((i, f)) = input
        .faces
        .iter()
        .enumerate()
        .find(|(_, f)| f.iter().any(|&v| v as usize >= nv))
    {
        return Err(bad(format!(
            "face {i} {f:?} refers to a vertex beyond the template's {nv} vertices"
        )));
    }
    let nj = input.parents.len();
    topology::check_tree(&input.parents)
        .map_err(|e| bad(format!("the kinematic tree is invalid: {e}")))?;
    if input.joint_names.len() != nj {
        return Err(bad(format!(
            "there are {} joint names for {nj} joints in the kinematic tree",
            input.joint_names.len()
        )));
    }
    let labels = std::iter::once(("face-part", &input.face_parts))
        .chain(input.skin_parts.iter().map(|s| ("skinning part", s)));
    for (what, parts) in labels {
        if parts.len() != input.faces.len() {
            return Err(bad(format!(
                "there are {} {what} labels for {} faces",
                parts.len(),
                input.faces.len()
            )));
        }
        if let Some((i, p)) = parts.iter().enumerate().find(|(_, p)| **p as usize >= nj) {
            return Err(bad(format!(
                "face {i} has {what} label {p}, but there are only {nj} joints"
            )));
        }
    }
    let mut used = vec![false; nj];
    input
        .face_parts
        .iter()
        .for_each(|&p| used[p as usize] = true);
    if let Some(j) = used.iter().position(|u| !u) {
        return Err(bad(format!(
            "no face is labelled with part {j} (joint `{}`), so that joint has no place on the mesh",
            input.joint_names[j]
        )));
    }
    let shape_lens: Vec<(usize, &[f32])> = match &input.shapes {
        ShapeBasis::None => Vec::new(),
        ShapeBasis::Examples(ex) => ex
            .iter()
            .map(|e| e.vertices.as_slice())
            .enumerate()
            .collect(),
        ShapeBasis::Directions(d) => d.iter().map(Vec::as_slice).enumerate().collect(),
    };
    for (i, s) in shape_lens {
        if s.len() != n {
            return Err(bad(format!(
                "shape {i} has {} coordinates but the template has {n}",
                s.len()
            )));
        }
        if s.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!("shape {i} has a non-finite coordinate")));
        }
    }
    Ok(())
}
