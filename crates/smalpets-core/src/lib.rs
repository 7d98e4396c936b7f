//! Shared foundations every smalpets stage stands on.
//!
//! - [`adam`]: the Adam optimiser over flat parameter arrays, one learning rate each.
//! - [`camera`]: pinhole cameras in one convention (OpenCV), with nerfstudio conversions.
//! - [`atomic`]: write files and folders so a crash never leaves a half-written result.
//! - [`rng`]: the one seeded random generator, so runs are reproducible.
//! - [`tensors`]: named-tensor (safetensors) files with checked reads, for model and avatar files.
//! - [`testdata`]: resolve `../shared/...` fixtures with a clear message when missing.

pub mod adam;
pub mod atomic;
pub mod camera;
pub mod rng;
pub mod stats;
pub mod tensors;
pub mod testdata;
