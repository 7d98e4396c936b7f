//! The crate's one error type: every variant is a full sentence that names the input
//! file first (`PATH: what failed`), so the CLI can print it as one line and exit 2. A
//! cause (an I/O or decoder error) is the error's source and not repeated in the
//! message: the CLI prints it once, after a colon.

use std::path::PathBuf;

/// Why an asset could not be imported or a dataset written or read.
#[derive(Debug, thiserror::Error)]
pub enum ViewsError {
    #[error("{}: cannot read the file", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: the asset format is not supported (expected .glb, .gltf, .obj or .ply)", path.display())]
    UnsupportedFormat { path: PathBuf },
    #[error("{}: the glTF file, or a buffer or image it references, is missing or corrupt", path.display())]
    Gltf {
        path: PathBuf,
        #[source]
        source: gltf::Error,
    },
    #[error("{}: the OBJ file (or its MTL) cannot be loaded", path.display())]
    Obj {
        path: PathBuf,
        #[source]
        source: tobj::LoadError,
    },
    /// The PLY reader's error, which names the file itself.
    #[error(transparent)]
    Ply(Box<smalpets_splat::SplatError>),
    #[error("{}: the texture {} used by the asset is not a readable image", path.display(), texture.display())]
    Texture {
        path: PathBuf,
        texture: PathBuf,
        #[source]
        source: image::ImageError,
    },
    #[error("{}: the asset is malformed ({problem})", path.display())]
    Malformed { path: PathBuf, problem: String },
    #[error("{}: the asset has no triangles or Gaussians to render", path.display())]
    Empty { path: PathBuf },
    #[error("{}: the asset has non-finite (NaN or infinite) vertex positions or Gaussian parameters", path.display())]
    NonFinite { path: PathBuf },
    #[error(transparent)]
    Write(#[from] smalpets_core::atomic::WriteError),
    #[error("{}: cannot encode a PNG image", path.display())]
    Encode {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
    #[error("{}: the dataset is not a readable transforms.json dataset ({problem})", path.display())]
    Dataset { path: PathBuf, problem: String },
}

impl ViewsError {
    /// A malformed-asset error with a short description of the problem.
    pub fn malformed(path: impl Into<PathBuf>, problem: impl Into<String>) -> Self {
        Self::Malformed {
            path: path.into(),
            problem: problem.into(),
        }
    }
}
