//! Animating a fitted avatar.
//!
//! Start from [`skinning::FaceSkinning`]: the face-based skinning of paper §3 that binds
//! each Gaussian to its K nearest mesh faces and carries it along when the mesh moves.
//! [`drive::Driver`] poses an avatar's body (LBS, or a mesh given directly) and skins
//! its Gaussians; [`pose`] addresses joints by name and reads pose files; [`motion`]
//! holds the shipped motion library, keyframed clips and the procedural gait;
//! [`sequence`] reads per-frame pose arrays and mesh sequences; [`quality`] measures
//! how well the Gaussians follow the body over a motion.

pub mod avatar;
pub mod drive;
pub mod error;
pub mod motion;
pub mod pose;
pub mod quality;
pub mod sequence;
pub mod skinning;

pub use error::RigError;
