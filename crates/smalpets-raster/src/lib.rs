//! Differentiable CPU Gaussian-splat rasterizer (3DGS forward and hand-written backward).
//!
//! Start from [`Rasterizer`]: [`Rasterizer::render`] draws a [`smalpets_splat::Gaussians`]
//! cloud through a [`smalpets_core::camera::Camera`] (OpenCV axes) into RGB, alpha and
//! expected depth; [`Rasterizer::render_differentiable`] + [`Rasterizer::backward`] give
//! the gradients of any image loss w.r.t. every parameter (and the 3D covariances).
//!
//! The stages, gsplat-style, forward and backward mirrored:
//! - `project` — EWA projection, SH colour, support and culling (`sh`: the SH basis);
//! - `tiles` — one radix sort by depth, then a counting sort by 16×16 tile;
//! - `rasterize` — vectorised front-to-back compositing per tile (`fast_exp`: its exp);
//! - `bwd` — the same stages backwards;
//! - [`bench_scene`] — the benchmark scene shared with the PyTorch reference;
//! - [`reference`](mod@crate::reference) — a slow, obviously-correct f64 renderer the tests compare against.

pub mod bench_scene;
mod bwd;
mod error;
mod fast_exp;
mod mat;
mod options;
mod project;
mod rasterize;
mod rasterizer;
pub mod reference;
pub mod sh;
mod tiles;

pub use error::RasterError;
pub use options::{EPS2D, GaussianGrads, ImageGrads, RenderOptions, RenderOutput, eps2d_for};
pub use rasterizer::Rasterizer;
