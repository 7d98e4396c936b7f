//! Asset import: every supported file becomes one in-memory [`Asset`] — a triangle
//! [`Mesh`] in the asset's own world frame (scene graph, skinning and texture transforms
//! already applied) or a Gaussian cloud — plus [`AssetStats`] describing what the file
//! held. One module per format; this one dispatches on the extension.

mod gltf;
mod gltf_guards;
mod obj;
mod ply;

use std::path::{Path, PathBuf};

use smalpets_splat::Gaussians;

use crate::error::ViewsError;
use crate::mesh::Mesh;

/// Frames per second at which `--frame N` samples glTF animations (time = N / 30 s).
pub const ANIMATION_FPS: f32 = 30.0;

/// Import choices.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImportOptions {
    /// Pose skinned glTF meshes at this animation frame (time `frame / 30` s, looping over
    /// the clip) instead of the rest pose of the skeleton's nodes.
    pub frame: Option<u32>,
    /// Which glTF animation `frame` samples: an index or a name; the first by default.
    pub animation: Option<String>,
}

/// What the file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AssetFormat {
    Gltf,
    Obj,
    PlyMesh,
    PlySplat,
}

/// A named animation clip.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimationInfo {
    pub name: String,
    pub duration_secs: f32,
}

/// A skin (skeleton) of a glTF file.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinInfo {
    pub name: String,
    pub joints: usize,
}

/// What an asset file contains, for `smalpets asset info` and for tests.
#[derive(Debug, Clone, PartialEq)]
pub struct AssetStats {
    pub format: AssetFormat,
    pub meshes: usize,
    pub primitives: usize,
    pub triangles: usize,
    pub vertices: usize,
    pub gaussians: usize,
    /// Base-colour texture sizes (width, height).
    pub textures: Vec<(u32, u32)>,
    pub materials: usize,
    /// How many primitives carry vertex colours.
    pub vertex_colored_primitives: usize,
    pub skins: Vec<SkinInfo>,
    pub animations: Vec<AnimationInfo>,
    pub nodes: usize,
}

impl AssetStats {
    fn new(format: AssetFormat) -> Self {
        Self {
            format,
            meshes: 0,
            primitives: 0,
            triangles: 0,
            vertices: 0,
            gaussians: 0,
            textures: Vec::new(),
            materials: 0,
            vertex_colored_primitives: 0,
            skins: Vec::new(),
            animations: Vec::new(),
            nodes: 0,
        }
    }

    /// Fills the counts that follow from the imported mesh.
    fn count_mesh(&mut self, mesh: &Mesh) {
        self.primitives = mesh.primitives.len();
        self.triangles = mesh.triangle_count();
        self.vertices = mesh.vertex_count();
        self.textures = mesh.textures.iter().map(|t| t.size()).collect();
        self.materials = mesh.materials.len();
        self.vertex_colored_primitives = mesh
            .primitives
            .iter()
            .filter(|p| p.colors.is_some())
            .count();
    }
}

/// The geometry an asset holds.
#[derive(Debug, Clone)]
pub enum AssetContent {
    Mesh(Mesh),
    Splat(Gaussians),
}

/// An imported asset.
#[derive(Debug, Clone)]
pub struct Asset {
    pub path: PathBuf,
    pub content: AssetContent,
    pub stats: AssetStats,
}

impl Asset {
    /// A Gaussian cloud held in memory as an asset (`path` names it in messages), as a
    /// 3DGS PLY of it would import.
    pub fn splat(path: PathBuf, g: Gaussians) -> Self {
        let mut stats = AssetStats::new(AssetFormat::PlySplat);
        stats.gaussians = g.len();
        Self {
            path,
            content: AssetContent::Splat(g),
            stats,
        }
    }

    /// Axis-aligned bounds of the geometry (min, max) in the asset's frame.
    pub fn bounds(&self) -> (glam::Vec3, glam::Vec3) {
        let pts = self.weighted_points();
        pts.iter().fold(
            (glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY),
            |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)),
        )
    }

    /// The geometry as weighted points: triangle centroids by area for meshes,
    /// Gaussian centres by opacity for splats (so faint floaters count little).
    pub fn weighted_points(&self) -> Vec<(glam::Vec3, f32)> {
        match &self.content {
            AssetContent::Mesh(m) => m.area_weighted_points(),
            AssetContent::Splat(g) => (0..g.len())
                .map(|i| {
                    let p = glam::Vec3::from_slice(&g.means[3 * i..3 * i + 3]);
                    (p, smalpets_splat::gaussians::sigmoid(g.opacity_logits[i]))
                })
                .collect(),
        }
    }

    /// Every vertex position (mesh) or Gaussian centre (splat), for bounds and scaling.
    pub fn positions(&self) -> Vec<glam::Vec3> {
        match &self.content {
            AssetContent::Mesh(m) => m.used_positions().collect(),
            AssetContent::Splat(g) => g
                .means
                .chunks_exact(3)
                .map(glam::Vec3::from_slice)
                .collect(),
        }
    }
}

/// Loads a .glb/.gltf, .obj or .ply file. Errors name the file; a returned asset has
/// at least one triangle (or Gaussian) and only finite positions.
pub fn load_asset(path: impl AsRef<Path>, opts: &ImportOptions) -> Result<Asset, ViewsError> {
    let path = path.as_ref();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !path.is_file() {
        return Err(ViewsError::Read {
            path: path.to_path_buf(),
            source: std::fs::File::open(path)
                .err()
                .unwrap_or_else(|| std::io::Error::other("it is not a regular file")),
        });
    }
    let (content, stats) = match ext.as_str() {
        "glb" | "gltf" => gltf::load(path, opts)?,
        "obj" => obj::load(path)?,
        "ply" => ply::load(path)?,
        _ => {
            return Err(ViewsError::UnsupportedFormat {
                path: path.to_path_buf(),
            });
        }
    };
    if let AssetContent::Mesh(m) = &content {
        m.validate(path)?;
    }
    Ok(Asset {
        path: path.to_path_buf(),
        content,
        stats,
    })
}
