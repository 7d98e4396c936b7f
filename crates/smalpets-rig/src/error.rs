//! The rig crate's error: every way a pose, motion or sequence input can be unusable,
//! each a full sentence naming the input and the problem.

use std::path::PathBuf;

/// Why a pose, motion or mesh sequence could not be used.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("no joint named `{name}` (joints: {joints}; plain words: {words})")]
    UnknownJoint {
        name: String,
        joints: String,
        words: String,
    },
    #[error("{what} `{text}`: {problem}")]
    BadValue {
        what: String,
        text: String,
        problem: String,
    },
    #[error("{}: cannot read the file", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {problem}")]
    BadFile { path: PathBuf, problem: String },
    #[error(
        "no motion named `{name}` and no such file (library motions: {known}; or pass a .toml/.json/.npz motion file or a folder of meshes)"
    )]
    UnknownMotion { name: String, known: String },
    #[error(
        "{path}: the mesh has {got} vertices but the avatar's body has {want}; a mesh sequence must have the body's topology"
    )]
    Topology {
        path: PathBuf,
        got: usize,
        want: usize,
    },
    #[error(
        "cannot read `{text}` as a pose or motion; the closest phrases understood are {closest} (others: {examples})"
    )]
    UnknownPhrase {
        text: String,
        closest: String,
        examples: String,
    },
    #[error(
        "the avatar's body mesh ({verts} vertices, {faces} faces) is not the topology of body model `{model}` ({model_verts} vertices, {model_faces} faces)"
    )]
    AvatarModel {
        model: String,
        verts: usize,
        faces: usize,
        model_verts: usize,
        model_faces: usize,
    },
    #[error(transparent)]
    Smal(#[from] smalpets_smal::SmalError),
}

impl RigError {
    /// A malformed file, with the problem as a phrase.
    pub fn bad_file(path: impl Into<PathBuf>, problem: impl Into<String>) -> Self {
        Self::BadFile {
            path: path.into(),
            problem: problem.into(),
        }
    }
}
