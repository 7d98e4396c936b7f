//! Exports of a fitted avatar into the formats splatting and 3D tools already read.
//!
//! - [`sequence`]: the Gaussians as a 3DGS PLY or `.splat`, or a motion as a folder of
//!   per-frame files that splat viewers play;
//! - [`rigged`]: the body as a rigged glTF 2.0 GLB (SMAL skeleton, skin, vertex colours
//!   baked from the Gaussians by [`colour`], motions as animation clips);
//! - [`mod@splat_glb`]: a posed frame as a `KHR_gaussian_splatting` GLB;
//! - [`glb`]: the GLB container they share, and a plain (optionally coloured) mesh GLB.
//!
//! Motions come in as data ([`Clip`]: body parameters per frame); frames are posed by
//! the rig crate's [`smalpets_rig::drive::Driver`] (LBS, then face skinning).

pub mod clip;
pub mod colour;
pub mod error;
pub mod glb;
pub mod rigged;
pub mod sequence;
pub mod splat_glb;

pub use clip::Clip;
pub use error::ExportError;
pub use rigged::rigged_glb;
pub use sequence::{CloudFormat, write_cloud, write_sequence};
pub use splat_glb::splat_glb;
