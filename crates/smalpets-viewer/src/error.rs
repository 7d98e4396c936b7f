//! What can stop the viewer: an avatar that does not fit its body model, an empty one,
//! a motion that changes the body's shape (the page poses one shape only).

#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error(transparent)]
    Rig(#[from] smalpets_rig::error::RigError),
    #[error(transparent)]
    Smal(#[from] smalpets_smal::SmalError),
    #[error("the avatar has no Gaussians to show")]
    NoGaussians,
    #[error("motion `{0}` changes the body's shape, which the viewer cannot play")]
    MotionShape(String),
}
