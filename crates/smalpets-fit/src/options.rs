//! Every weight, learning rate and schedule of the fit, as one named, documented set of
//! options with the DESIGN.md defaults, and the three presets.
//!
//! `paper` is the paper's schedule (15k bound + 25k unbound iterations, densification in
//! the first 15k of Stage II). `default` and `fast` shorten the schedule and the image
//! size for a 2-core CPU; the weights stay the paper's.

use serde::{Deserialize, Serialize};

use crate::densify::DensifyOptions;
use crate::register::RegistrationOptions;

/// A named schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// Seconds to a minute: tests and previews.
    Fast,
    /// Minutes on 2 cores.
    Default,
    /// The paper's 15k + 25k iterations.
    Paper,
}

/// Adam learning rates per parameter group.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LearningRates {
    /// Gaussian means at the start of Stage II, decaying exponentially to `means_final`;
    /// both in units of the scene extent, as in 3DGS (1.1 × the camera distance, 2.2 for
    /// the views `smalpets views` renders).
    pub means: f32,
    pub means_final: f32,
    /// SH DC coefficients; higher bands use `sh_dc / 20`.
    pub sh_dc: f32,
    pub scales: f32,
    pub rotations: f32,
    pub opacity: f32,
    /// Stage I barycentric logits.
    pub barycentric: f32,
    /// SMAL shape β.
    pub shape: f32,
    /// SMAL pose θ and global orientation; multiplied by `pose_stage2_factor` in Stage II.
    pub pose: f32,
    pub pose_stage2_factor: f32,
    /// Global translation and scale.
    pub global: f32,
    /// Per-vertex offsets d.
    pub offsets: f32,
}

impl Default for LearningRates {
    fn default() -> Self {
        Self {
            means: 1.6e-4,
            means_final: 1.6e-6,
            sh_dc: 2.5e-3,
            scales: 5e-3,
            rotations: 1e-3,
            opacity: 2.5e-2,
            barycentric: 1e-2,
            shape: 2e-3,
            pose: 5e-4,
            pose_stage2_factor: 0.1,
            global: 1e-4,
            offsets: 1e-4,
        }
    }
}

/// Loss weights (paper §3 and DESIGN.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LossWeights {
    /// λ of L_rgb = (1−λ)·L1 + λ·(1−SSIM).
    pub dssim: f32,
    pub edge: f32,
    pub laplacian: f32,
    /// ‖d‖² on vertex offsets.
    pub offsets: f32,
    /// ‖θ_sub − θ̂_sub‖² on legs and mouth.
    pub pose_subset: f32,
    /// λ_opac on mean(−o) (Stage I) and mean(−o log o) (Stage II).
    pub opacity: f32,
    /// λ_dist on the point-to-mesh distance (Stage II).
    pub dist: f32,
    /// Weight of L_s = mean(‖S‖² + max S − min S) (Stage II).
    pub scale: f32,
    /// Weight of the silhouette term (alpha vs. the dataset's mask), which keeps the
    /// background clean; 0 disables it.
    pub mask: f32,
    /// Weight of the body mesh's own silhouette term in Stage I and in Stage II's body
    /// updates (1 − soft IoU against the view's mask, [`crate::body_fit::OutlineTerm`]),
    /// which keeps the body on the outlines while the Gaussians pull on it; 0 disables it.
    pub body_mask: f32,
}

impl Default for LossWeights {
    fn default() -> Self {
        Self {
            dssim: 0.2,
            edge: 1.0,
            laplacian: 1.0,
            offsets: 1.0,
            pose_subset: 1.0,
            opacity: 0.001,
            dist: 10.0,
            scale: 1.0,
            mask: 0.1,
            body_mask: 1.0,
        }
    }
}

/// Everything that controls a fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    pub preset: Preset,
    /// The search for the body's pose and orientation, and its fit to the outlines.
    pub registration: RegistrationOptions,
    /// Stage I iterations.
    pub stage1_iters: usize,
    /// Stage II iterations.
    pub stage2_iters: usize,
    /// Densify during the first this-many Stage II iterations.
    pub densify_until: usize,
    /// Densify every this-many iterations.
    pub densify_every: usize,
    /// Reset opacities every this-many Stage II iterations (while densifying).
    pub opacity_reset_every: usize,
    pub densify: DensifyOptions,
    /// Gaussians per SMAL face in Stage I.
    pub gaussians_per_face: usize,
    /// Highest SH degree; raised one band every `sh_raise_every` iterations.
    pub sh_degree: usize,
    pub sh_raise_every: usize,
    /// Training images are resized to this size (square datasets).
    pub image_size: u32,
    /// Joints whose pose is held near the registration pose (θ_sub): front legs,
    /// back legs and mouth in SMAL order.
    pub pose_subset: Vec<usize>,
    /// Faces each Gaussian follows when skinning is baked (the paper's K).
    pub skinning_k: usize,
    pub lr: LearningRates,
    pub weights: LossWeights,
    /// Seed of every random choice (view order, initialisation, densification).
    pub seed: u64,
}

impl FitOptions {
    /// The options of a preset.
    pub fn preset(preset: Preset) -> Self {
        let (stage1_iters, stage2_iters, densify_until, image_size, sh_degree) = match preset {
            Preset::Fast => (150, 150, 100, 64, 0),
            Preset::Default => (2000, 4000, 2500, 128, 1),
            Preset::Paper => (15_000, 25_000, 15_000, 512, 3),
        };
        Self {
            preset,
            registration: RegistrationOptions::for_preset(preset),
            stage1_iters,
            stage2_iters,
            densify_until,
            densify_every: if preset == Preset::Fast { 50 } else { 100 },
            opacity_reset_every: 3000,
            densify: DensifyOptions::default(),
            gaussians_per_face: 4,
            sh_degree,
            sh_raise_every: 1000,
            image_size,
            pose_subset: (7..=14).chain(17..=24).chain([32]).collect(),
            skinning_k: 10,
            lr: LearningRates::default(),
            weights: LossWeights::default(),
            seed: 0,
        }
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        Self::preset(Preset::Default)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_preset_matches_the_paper() {
        let p = FitOptions::preset(Preset::Paper);
        assert_eq!(
            (p.stage1_iters, p.stage2_iters, p.densify_until),
            (15_000, 25_000, 15_000)
        );
        assert_eq!(p.weights.dist, 10.0);
        assert_eq!(p.weights.opacity, 0.001);
        assert_eq!(p.skinning_k, 10);
        assert_eq!(p.gaussians_per_face, 4);
        assert_eq!(p.pose_subset.len(), 17);
    }
}
