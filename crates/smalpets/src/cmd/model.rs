//! `smalpets model ...`: inspect a body model, pose it and write the mesh or a picture,
//! build a model from a segmented template mesh, and convert a SMAL pickle to our format.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use smalpets_smal::builder::inputs::{BuildFiles, read_build_input};
use smalpets_smal::builder::{BuildOptions, JointSource, build_model};
use smalpets_smal::{BodyModel, BodyParams, Lbs, quadruped};

use super::body_model::SmalArg;
use smalpets_pipeline::mesh_out::{self, MeshFormat};
use smalpets_pipeline::picture as render;

#[derive(Debug, clap::Subcommand)]
pub enum ModelCommand {
    /// Print a body model's vertex/face/joint counts, joints with their parents, shape
    /// directions and shape families.
    Info(InfoArgs),
    /// Shape and pose a body model, then write the mesh (.obj, .ply, .glb) or a shaded
    /// picture of it (.png).
    ///
    /// Example: smalpets model pose --family horse --set LLeg1=0,-70,0 --set LLeg2=0,60,0
    /// -o horse.png
    Pose(PoseArgs),
    /// Build a SMAL-format model from a template mesh with per-face part labels, a
    /// kinematic tree and optional example shapes.
    ///
    /// Joints go at part boundaries (as a joint regressor, so they follow shape), skinning
    /// weights are diffused from the part labels over the surface, shape directions are
    /// the PCA of the example shapes, and a left/right map is detected when the template
    /// is mirror-symmetric across y = 0. The template may be an .obj mesh or an .npz
    /// holding `v_template` and `f` (and optionally `face_part`, `joint_names` and
    /// `family_mean_vertices`, as in the SMAL topology file).
    Build(BuildArgs),
    /// Convert an official SMAL pickle (or a smalpets model file) to a smalpets model file.
    Convert(ConvertArgs),
}

#[derive(Debug, clap::Args)]
pub struct InfoArgs {
    #[command(flatten)]
    pub smal: SmalArg,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct PoseArgs {
    #[command(flatten)]
    pub smal: SmalArg,
    /// Start from this shape family's mean β (e.g. cat, dog, horse for the built-in model).
    #[arg(long, value_name = "NAME")]
    pub family: Option<String>,
    /// Set one shape coefficient: INDEX=VALUE or NAME=VALUE (names: `smalpets model info`).
    /// Applied after --family. Repeatable.
    #[arg(long = "beta", value_name = "K=V")]
    pub betas: Vec<String>,
    /// Rotate a joint: JOINT=RX,RY,RZ, an axis-angle vector in DEGREES (direction = axis,
    /// length = angle) in the SMAL frame (x forward, y left, z up), relative to the
    /// joint's parent. JOINT is a joint name or a plain word (left_front_leg, tail, head,
    /// jaw, ears, spine, ...). E.g. LLeg1=0,-70,0 swings the left front leg forward.
    /// Repeatable.
    #[arg(long = "set", value_name = "JOINT=RX,RY,RZ")]
    pub sets: Vec<String>,
    /// Output file: .obj, .ply or .glb for the mesh, .png for a shaded picture.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Picture size in pixels (PNG output).
    #[arg(long, default_value_t = 512, value_name = "PX")]
    pub size: u32,
}

#[derive(Debug, clap::Args)]
pub struct BuildArgs {
    /// Template mesh: .obj, or .npz with `v_template` and `f`.
    #[arg(long, value_name = "MESH")]
    pub template: PathBuf,
    /// Per-face part labels (joint indices): .json (an array, or {"face_part": [...]}) or
    /// .npz (`face_part`). Optional when the template .npz holds `face_part`.
    #[arg(long, value_name = "LABELS")]
    pub parts: Option<PathBuf>,
    /// Kinematic tree: .json (an array of parents, or {"parents": [...], "joint_names":
    /// [...]}) or .npz (`parents` or a 2 × J `kintree_table`); the root's parent is -1.
    #[arg(long, value_name = "TREE")]
    pub parents: PathBuf,
    /// Joint names, comma-separated, in joint order (default: from the tree or template
    /// file, else SMAL's names for 35 joints).
    #[arg(long, value_name = "A,B,...", value_delimiter = ',')]
    pub joint_names: Option<Vec<String>>,
    /// Example shapes with the template's topology (.obj each, or an .npz stack
    /// `family_mean_vertices`/`shapes` with optional `family_names`). Default: the
    /// template .npz's `family_mean_vertices`, if any.
    #[arg(long, value_name = "MESH", num_args = 1..)]
    pub shapes: Vec<PathBuf>,
    /// Model name stored in the file (default: the template's file stem).
    #[arg(long)]
    pub name: Option<String>,
    /// Rounds of skinning-weight smoothing over the surface (about one vertex ring each).
    #[arg(long, default_value_t = BuildOptions::default().smoothing_iterations)]
    pub smoothing: usize,
    /// Output model file (.safetensors).
    #[arg(short, long, value_name = "MODEL")]
    pub output: PathBuf,
}

#[derive(Debug, clap::Args)]
pub struct ConvertArgs {
    /// Input: an official SMAL pickle (.pkl) or a smalpets model file.
    pub input: PathBuf,
    /// Output smalpets model file (.safetensors).
    #[arg(short, long, value_name = "MODEL")]
    pub output: PathBuf,
}

pub fn run(c: ModelCommand) -> anyhow::Result<()> {
    match c {
        ModelCommand::Info(a) => info(&a),
        ModelCommand::Pose(a) => pose(&a),
        ModelCommand::Build(a) => build(&a),
        ModelCommand::Convert(a) => convert(&a),
    }
}

/// Names of a model's shape directions, when known (the built-in model's are named).
fn shape_names(model: &BodyModel) -> Option<Vec<&'static str>> {
    quadruped::named_shapes(model).map(|s| s.iter().map(|p| p.name).collect())
}

fn info(a: &InfoArgs) -> anyhow::Result<()> {
    let m = a.smal.load()?;
    if a.json {
        let joints: Vec<_> = m
            .joint_names
            .iter()
            .zip(&m.parents)
            .map(|(name, &p)| {
                serde_json::json!({
                    "name": name,
                    "parent": usize::try_from(p).ok().map(|p| &m.joint_names[p]),
                })
            })
            .collect();
        let shape: Vec<_> = match shape_names(&m) {
            Some(names) => quadruped::SHAPE_PARAMS
                .iter()
                .zip(names)
                .map(|(p, n)| serde_json::json!({ "name": n, "step": p.step, "description": p.description }))
                .collect(),
            None => Vec::new(),
        };
        let out = serde_json::json!({
            "model": m.name,
            "source": a.smal.describe(),
            "vertices": m.num_verts(),
            "faces": m.num_faces(),
            "shape_coefficients": m.num_betas(),
            "pose_blend_shapes": m.posedirs.is_some(),
            "left_right_map": m.sym_idx.is_some(),
            "face_part_labels": m.face_parts.is_some(),
            "pose_prior": m.pose_prior.is_some(),
            "joints": joints,
            "shape_directions": shape,
            "families": m.families.iter().map(|f| serde_json::json!({ "name": f.name, "mean": f.mean })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("model: {} ({})", m.name, a.smal.describe());
    println!(
        "vertices: {}  faces: {}  joints: {}  shape coefficients: {}  pose blend shapes: {}",
        m.num_verts(),
        m.num_faces(),
        m.num_joints(),
        m.num_betas(),
        if m.posedirs.is_some() { "yes" } else { "no" }
    );
    println!(
        "left/right map: {}  face part labels: {}  pose prior: {}",
        yes(m.sym_idx.is_some()),
        yes(m.face_parts.is_some()),
        yes(m.pose_prior.is_some())
    );
    println!("joints (index, name, parent):");
    for (j, (name, &p)) in m.joint_names.iter().zip(&m.parents).enumerate() {
        let parent = if p < 0 {
            "(root)".to_string()
        } else {
            m.joint_names[p as usize].clone()
        };
        println!("  {j:>3} {name:<12} {parent}");
    }
    match shape_names(&m) {
        Some(names) => {
            println!("shape directions (β_k scales a proportion by 1 + step·β_k):");
            for (k, p) in quadruped::SHAPE_PARAMS.iter().enumerate() {
                println!(
                    "  {k:>3} {:<15} step {:.2}  {}",
                    names[k], p.step, p.description
                );
            }
        }
        None => println!("shape directions: {} (unnamed)", m.num_betas()),
    }
    if m.families.is_empty() {
        println!("families: none");
    } else {
        println!("families (mean β):");
        for f in &m.families {
            let mean: Vec<String> = f.mean.iter().map(|x| format!("{x:.2}")).collect();
            println!("  {:<22} [{}]", f.name, mean.join(", "));
        }
    }
    Ok(())
}

fn yes(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}

/// Parses a finite number, naming the option it came from.
fn number(s: &str, what: &str) -> anyhow::Result<f32> {
    let v: f32 = s
        .trim()
        .parse()
        .with_context(|| format!("{what}: `{s}` is not a number"))?;
    if !v.is_finite() {
        bail!("{what}: `{s}` is not a finite number");
    }
    Ok(v)
}

/// The shape and pose parameters `--family`, `--beta` and `--set` describe.
pub fn pose_params(
    model: &BodyModel,
    family: Option<&str>,
    betas: &[String],
    sets: &[String],
) -> anyhow::Result<BodyParams> {
    let mut p = BodyParams::zeros(model);
    if let Some(name) = family {
        let f = model.family(name).with_context(|| {
            let known: Vec<&str> = model.families.iter().map(|f| f.name.as_str()).collect();
            format!(
                "the body model has no shape family `{name}` (its families: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            )
        })?;
        p.betas[..f.mean.len()].copy_from_slice(&f.mean);
    }
    let names = shape_names(model);
    for b in betas {
        let (k, v) = b
            .split_once('=')
            .with_context(|| format!("--beta `{b}` is not K=VALUE"))?;
        let k = k.trim();
        let idx = match k.parse::<usize>() {
            Ok(i) => i,
            Err(_) => names
                .as_ref()
                .and_then(|n| n.iter().position(|x| *x == k))
                .with_context(|| match &names {
                    Some(n) => format!("--beta `{b}`: no shape direction named `{k}` (names: {})", n.join(", ")),
                    None => format!("--beta `{b}`: `{k}` is not an index and this model's shape directions have no names"),
                })?,
        };
        if idx >= p.betas.len() {
            bail!(
                "--beta `{b}`: the model has {} shape coefficients (0..{})",
                p.betas.len(),
                p.betas.len().saturating_sub(1)
            );
        }
        p.betas[idx] = number(v, &format!("--beta `{b}`"))?;
    }
    // Joint names, plain words and the rotation syntax live in the rig crate, shared
    // with `smalpets pose`.
    let spec = smalpets_rig::pose::parse_pose(model, None, sets)?;
    Ok(smalpets_rig::pose::apply(&p, &spec.resolve(model)))
}

fn pose(a: &PoseArgs) -> anyhow::Result<()> {
    let format = MeshFormat::of(&a.output);
    let is_png = a
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if format.is_none() && !is_png {
        bail!(
            "cannot tell the output format of {}: use .obj, .ply, .glb or .png",
            a.output.display()
        );
    }
    if !(16..=8192).contains(&a.size) {
        bail!("--size {} is out of range (16 to 8192 pixels)", a.size);
    }
    smalpets_core::atomic::check_writable(&a.output)?;
    let model = a.smal.load()?;
    let params = pose_params(&model, a.family.as_deref(), &a.betas, &a.sets)?;
    let verts = Lbs::new().forward(&model, &params)?.verts.clone();
    match format {
        Some(f) => mesh_out::write_mesh(&a.output, f, &verts, &model.faces)?,
        None => render::write_png(
            &a.output,
            &render::render_body(&verts, &model.faces, a.size),
        )?,
    }
    println!("wrote {}", a.output.display());
    Ok(())
}

fn build(a: &BuildArgs) -> anyhow::Result<()> {
    smalpets_core::atomic::check_writable(&a.output)?;
    let name = a.name.clone().unwrap_or_else(|| stem(&a.template));
    let files = BuildFiles {
        template: a.template.clone(),
        parts: a.parts.clone(),
        parents: a.parents.clone(),
        joint_names: a.joint_names.clone(),
        shapes: a.shapes.clone(),
        name,
    };
    let input = read_build_input(&files)?;
    let options = BuildOptions {
        smoothing_iterations: a.smoothing,
        ..Default::default()
    };
    // The builder checks the inputs against each other; name the files it was given.
    let (model, report) = build_model(&input, &options).with_context(|| {
        let mut names = vec![a.template.display().to_string()];
        names.extend(a.parts.iter().map(|p| p.display().to_string()));
        names.push(a.parents.display().to_string());
        format!("the inputs {} do not fit together", names.join(", "))
    })?;
    smalpets_smal::save_model(&model, &a.output)?;
    println!(
        "built {}: {} vertices, {} faces, {} joints, {} shape directions",
        model.name,
        model.num_verts(),
        model.num_faces(),
        model.num_joints(),
        model.num_betas()
    );
    for (j, s) in report.joint_sources.iter().enumerate() {
        if *s == JointSource::PartCentroid {
            println!(
                "  note: part `{}` does not touch its parent's part; its joint is the part's centroid",
                model.joint_names[j]
            );
        }
    }
    if !report.shape_stds.is_empty() {
        let stds: Vec<String> = report
            .shape_stds
            .iter()
            .map(|s| format!("{s:.4}"))
            .collect();
        println!(
            "  shape directions (PCA of the examples; norm of each over all vertices, model units): {}",
            stds.join(", ")
        );
    }
    match &report.symmetry {
        Some(s) => println!(
            "  left/right map detected (max mirror error {:.2e})",
            s.max_error
        ),
        None => println!("  no left/right map: the template is not mirror-symmetric across y = 0"),
    }
    let fam: Vec<&str> = model.families.iter().map(|f| f.name.as_str()).collect();
    if !fam.is_empty() {
        println!("  families: {}", fam.join(", "));
    }
    println!("wrote {}", a.output.display());
    Ok(())
}

fn convert(a: &ConvertArgs) -> anyhow::Result<()> {
    smalpets_core::atomic::check_writable(&a.output)?;
    let model = smalpets_smal::load_model(&a.input)?;
    smalpets_smal::save_model(&model, &a.output)?;
    println!(
        "converted {} ({} vertices, {} joints, {} shape coefficients) to {}",
        a.input.display(),
        model.num_verts(),
        model.num_joints(),
        model.num_betas(),
        a.output.display()
    );
    Ok(())
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("model")
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn pose_arguments_parse_and_bad_ones_say_why() {
        let m = quadruped::builtin();
        let p = pose_params(
            m,
            Some("horse"),
            &strings(&["tail_length=1.5", "0=-1"]),
            &strings(&["LLeg1=0,-90,0"]),
        )
        .unwrap();
        assert_eq!(p.betas[0], -1.0);
        assert_eq!(p.betas[7], 1.5);
        assert_eq!(p.betas[3], m.family("horse").unwrap().mean[3]);
        assert!((p.pose[3 * 7 + 1] + std::f32::consts::FRAC_PI_2).abs() < 1e-6);

        let err = |b: &[&str], s: &[&str], f: Option<&str>| {
            format!(
                "{:#}",
                pose_params(m, f, &strings(b), &strings(s)).unwrap_err()
            )
        };
        let e = err(&[], &["LeftLeg=0,1,0"], None);
        assert!(
            e.contains("no joint named `LeftLeg`") && e.contains("LLeg1"),
            "{e}"
        );
        assert!(err(&[], &["LLeg1=0,nan,0"], None).contains("not a finite number"));
        assert!(err(&[], &["LLeg1=0,1"], None).contains("three comma-separated"));
        assert!(err(&["wings=2"], &[], None).contains("no shape direction named `wings`"));
        assert!(err(&["99=1"], &[], None).contains("10 shape coefficients"));
        assert!(err(&["0=inf"], &[], None).contains("not a finite number"));
        assert!(err(&[], &[], Some("unicorn")).contains("no shape family `unicorn`"));
    }

    #[test]
    fn pose_writes_each_format_and_refuses_unwritable_outputs() {
        let dir = tempfile::tempdir().unwrap();
        for ext in ["obj", "ply", "glb", "png"] {
            let out = dir.path().join(format!("dog.{ext}"));
            let args = PoseArgs {
                smal: SmalArg::default(),
                family: Some("dog".into()),
                betas: vec![],
                sets: strings(&["Head=0,0,20"]),
                output: out.clone(),
                size: 64,
            };
            pose(&args).unwrap();
            assert!(std::fs::metadata(&out).unwrap().len() > 1000, "{ext}");
        }
        let bad = PoseArgs {
            smal: SmalArg::default(),
            family: None,
            betas: vec![],
            sets: vec![],
            output: dir.path().join("missing-folder/x.obj"),
            size: 64,
        };
        assert!(format!("{:#}", pose(&bad).unwrap_err()).contains("missing-folder"));
        let txt = PoseArgs {
            output: dir.path().join("x.txt"),
            ..bad
        };
        assert!(format!("{:#}", pose(&txt).unwrap_err()).contains("use .obj, .ply, .glb or .png"));
        // Only the four outputs are left: no temporary or partial files.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 4);
    }

    #[test]
    fn build_on_the_shared_smal_arrays_writes_a_loadable_model() {
        smalpets_core::needs_shared!();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("smal-built.safetensors");
        let args = BuildArgs {
            template: smalpets_core::testdata::shared("data/smal/smal_template_topology.npz"),
            parts: None,
            parents: smalpets_core::testdata::shared("data/smal/smal_kintree_reconstructed.npz"),
            joint_names: None,
            shapes: vec![],
            name: None,
            smoothing: BuildOptions::default().smoothing_iterations,
            output: out.clone(),
        };
        build(&args).unwrap();
        let m = smalpets_smal::read_model(&out).unwrap();
        assert_eq!(
            (m.num_verts(), m.num_joints(), m.num_betas()),
            (3889, 35, 5)
        );
        assert_eq!(m.families.len(), 5);
        assert!(m.sym_idx.is_some());
        let bad = BuildArgs {
            parents: args.template.clone(),
            output: dir.path().join("bad.safetensors"),
            ..args
        };
        let e = format!("{:#}", build(&bad).unwrap_err());
        assert!(
            e.contains("parents") && e.contains("smal_template_topology.npz"),
            "{e}"
        );
        assert!(!dir.path().join("bad.safetensors").exists());
    }
}
