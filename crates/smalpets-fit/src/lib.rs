//! Fitting a SMAL-bound Gaussian avatar to a view dataset (paper §3).
//!
//! Start from [`fit::fit`]: registration, Stage I (bound) and Stage II (unbound) on a
//! [`data::TrainData`], configured by [`options::FitOptions`].
//!
//! - [`data`]: training views at the training resolution, premultiplied.
//! - [`hull`]: the visual hull of a view dataset, the 3D target of registration.
//! - [`register`]: orientation search and coarse body fit to the hull.
//! - [`body_fit`]: the body's silhouette pulled onto every view's mask before Stage I.
//! - [`silhouette`]: the differentiable silhouette of a mesh and its soft-IoU loss.
//! - [`body`]: the SMAL parameters being fitted, their optimiser and mesh terms.
//! - [`bound`]: Stage I Gaussians bound to faces, with the face-frame covariance and its gradient.
//! - [`stage1`], [`stage2`]: one training step of each stage.
//! - [`photo_step`]: render, compare, backpropagate; held-out PSNR/SSIM.
//! - [`image_loss`]: the photometric loss L_rgb = (1−λ)·L1 + λ·(1−SSIM) with its
//!   gradient, and PSNR/SSIM for reports.
//! - [`densify`]: 3DGS adaptive density control (clone, split, prune, opacity reset).
//! - [`hug`]: after Stage II, the body's offsets drawn onto the Gaussians it will carry.
//! - [`splat_reg`]: opacity, opacity-entropy and scale regularisers on the Gaussians.
//! - [`options`]: every weight, learning rate and schedule, and the fast/default/paper presets.

pub mod body;
pub mod body_fit;
pub mod bound;
pub mod data;
pub mod densify;
pub mod fit;
pub mod hug;
pub mod hull;
pub mod image_loss;
pub mod options;
pub mod photo_step;
pub mod register;
pub mod sh_bands;
pub mod silhouette;
pub mod splat_reg;
pub mod stage1;
pub mod stage2;
pub mod unseen;

/// Why a fit could not run.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error(transparent)]
    Smal(#[from] smalpets_smal::SmalError),
    #[error(transparent)]
    Raster(#[from] smalpets_raster::RasterError),
    #[error("the views show no foreground: every mask is empty, so there is no animal to fit")]
    NoForeground,
    #[error("the dataset has no training views")]
    NoTrainViews,
    #[error(transparent)]
    Option(#[from] crate::options::OptionError),
    #[error("{}: cannot resume from this checkpoint: {problem}", path.display())]
    Checkpoint {
        path: std::path::PathBuf,
        problem: String,
    },
    #[error(transparent)]
    Write(#[from] smalpets_core::atomic::WriteError),
    /// The caller's progress callback asked the fit to stop.
    #[error("the fit was cancelled")]
    Cancelled,
}
