//! Every way an export can fail, each a full sentence naming what was being written.

/// Why an export could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{what}: the mesh has no vertices or no faces, so there is nothing to export")]
    EmptyMesh { what: String },
    #[error("{what}: {problem}")]
    BadMesh { what: String, problem: String },
    #[error("the avatar has no Gaussians, so there is nothing to export")]
    NoGaussians,
    #[error(transparent)]
    Rig(#[from] smalpets_rig::RigError),
    #[error("motion `{clip}` has no frames")]
    EmptyClip { clip: String },
    #[error("motion `{clip}`: the frame rate {fps} is not a positive number")]
    BadFps { clip: String, fps: f32 },
    #[error("motion `{clip}`, frame {frame}: the body cannot be posed")]
    Pose {
        clip: String,
        frame: usize,
        #[source]
        source: smalpets_smal::SmalError,
    },
    #[error("the avatar's own body parameters do not fit the body model")]
    AvatarParams(#[source] smalpets_smal::SmalError),
    #[error(transparent)]
    Write(#[from] smalpets_core::atomic::WriteError),
    #[error(transparent)]
    Splat(#[from] smalpets_splat::SplatError),
}
