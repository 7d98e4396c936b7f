//! Every weight, learning rate and schedule of the fit, as one named, documented set of
//! options with the DESIGN.md defaults, and the three presets.
//!
//! `paper` is the paper's schedule (15k bound + 25k unbound iterations, densification in
//! the first 15k of Stage II). `default` and `fast` shorten the schedule and the image
//! size for a 2-core CPU; the weights stay the paper's.

use serde::{Deserialize, Serialize};

use crate::densify::DensifyOptions;
use crate::hug::HugOptions;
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
    /// SH DC coefficients.
    pub sh_dc: f32,
    /// Higher SH bands learn at `sh_dc × sh_rest_factor` (3DGS: 1/20).
    pub sh_rest_factor: f32,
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
            sh_rest_factor: 0.05,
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
    /// Stage I's splats lie on the body, so every outline pixel the body misses is a
    /// background pixel in its renders: on the InstantMesh cat, Stage I held-out PSNR
    /// 25.2 / 26.0 / 27.1 / 27.9 dB at weights 1 / 3 / 6 / 10, and the SPAR3D horse
    /// 27.1 dB at 6 (body IoU 0.86 → 0.89); 6 keeps the photometric term in charge of
    /// the body inside the outline.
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
            body_mask: 6.0,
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
    /// An asset's views are rendered at this multiple of `image_size` and downsampled
    /// to it, which anti-aliases the training images.
    pub views_oversample: u32,
    /// Joints whose pose is held near the registration pose (θ_sub): front legs,
    /// back legs and mouth in SMAL order.
    pub pose_subset: Vec<usize>,
    /// Faces each Gaussian follows when skinning is baked (the paper's K).
    pub skinning_k: usize,
    /// The body drawn onto the Stage II Gaussians before the skinning is baked.
    #[serde(default)]
    pub hug: HugOptions,
    pub lr: LearningRates,
    pub weights: LossWeights,
    /// Seed of every random choice (view order, initialisation, densification).
    pub seed: u64,
}

impl FitOptions {
    /// The options of a preset.
    pub fn preset(preset: Preset) -> Self {
        // `default`'s Stage I is 3000 iterations: at 2000 the InstantMesh cartoon cat's
        // bound Gaussians were still learning (held-out 25.88 dB, 26.33 at 3000), below
        // the paper's 26.6 dB that the body fit is held to.
        // `default` binds 2 Gaussians per face, not the 4 of GaussianDog's 512² config:
        // at 128 px a face of the body covers about a pixel. Measured at 4 → 2 on the
        // SPAR3D horse, the SPAR3D tabby and the InstantMesh cat: Stage I held-out PSNR
        // 27.32 / 29.60 / 27.62 → 27.24 / 29.44 / 27.90 dB, Stage II 36.34 / 36.64 / 36.54
        // → 36.19 / 36.52 / 36.43 dB, and both stages' time down by about a third.
        let (stage1_iters, stage2_iters, densify_until, image_size, sh_degree, per_face) =
            match preset {
                Preset::Fast => (150, 150, 100, 64, 0, 4),
                Preset::Default => (3000, 4000, 2500, 128, 1, 2),
                Preset::Paper => (15_000, 25_000, 15_000, 512, 3, 4),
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
            gaussians_per_face: per_face,
            sh_degree,
            sh_raise_every: 1000,
            image_size,
            views_oversample: 2,
            pose_subset: (7..=14).chain(17..=24).chain([32]).collect(),
            skinning_k: 10,
            hug: HugOptions::default(),
            lr: LearningRates::default(),
            weights: LossWeights::default(),
            seed: 0,
        }
    }
}

impl FitOptions {
    /// The fast preset cut to seconds at 32 px, one registration finalist: a smoke run
    /// that still goes through every step of a fit (registration, both stages with
    /// densification and an opacity reset), for tests of what runs around a fit.
    pub fn smoke() -> Self {
        let mut o = Self::preset(Preset::Fast);
        o.gaussians_per_face = 1;
        o.stage1_iters = 60;
        o.stage2_iters = 60;
        o.densify_until = 40;
        o.densify_every = 20;
        o.opacity_reset_every = 30;
        o.image_size = 32;
        o.registration.finalists = 1;
        o.registration.orientations_per_start = 1;
        o.registration.refine_iters = 20;
        o
    }
}

/// One option outside the values a fit can run with: its dotted name (as `--option`
/// and `report.json` spell it), its value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("option `{name}` = {value} is out of range ({allowed})")]
pub struct OptionError {
    pub name: String,
    pub value: String,
    pub allowed: String,
}

/// Collects range checks of named values, stopping at the first failure.
struct Check(Result<(), OptionError>);

impl Check {
    fn test(&mut self, name: &str, value: impl std::fmt::Display, ok: bool, allowed: &str) {
        if self.0.is_ok() && !ok {
            self.0 = Err(OptionError {
                name: name.to_string(),
                value: value.to_string(),
                allowed: allowed.to_string(),
            });
        }
    }

    /// A count within `lo..=hi`.
    fn count(&mut self, name: &str, v: usize, lo: usize, hi: usize) {
        self.test(name, v, (lo..=hi).contains(&v), &format!("{lo} to {hi}"));
    }

    /// A finite number ≥ 0 (a weight, rate or distance).
    fn non_negative(&mut self, name: &str, v: f32) {
        self.test(name, v, v.is_finite() && v >= 0.0, "a finite number ≥ 0");
    }

    /// A finite number > 0.
    fn positive(&mut self, name: &str, v: f32) {
        self.test(name, v, v.is_finite() && v > 0.0, "a finite number > 0");
    }

    /// A finite number within `lo..=hi`.
    fn within(&mut self, name: &str, v: f32, lo: f32, hi: f32) {
        self.test(
            name,
            v,
            v.is_finite() && (lo..=hi).contains(&v),
            &format!("{lo} to {hi}"),
        );
    }
}

/// Largest iteration count of any one schedule: a fit of more would run for weeks.
const MAX_ITERS: usize = 10_000_000;

impl FitOptions {
    /// Checks every option against the values a fit can run with (after a preset and
    /// `--option` overrides are merged); `joints` is the body model's joint count, which
    /// [`FitOptions::pose_subset`] indexes.
    pub fn validate(&self, joints: usize) -> Result<(), OptionError> {
        let mut c = Check(Ok(()));
        c.count("stage1_iters", self.stage1_iters, 0, MAX_ITERS);
        c.count("stage2_iters", self.stage2_iters, 0, MAX_ITERS);
        c.test(
            "densify_until",
            self.densify_until,
            self.densify_until <= self.stage2_iters,
            &format!("0 to stage2_iters = {}", self.stage2_iters),
        );
        c.count("densify_every", self.densify_every, 1, MAX_ITERS);
        c.count(
            "opacity_reset_every",
            self.opacity_reset_every,
            1,
            MAX_ITERS,
        );
        c.count("gaussians_per_face", self.gaussians_per_face, 1, 64);
        c.count("sh_degree", self.sh_degree, 0, 3);
        c.count("sh_raise_every", self.sh_raise_every, 1, MAX_ITERS);
        c.count("image_size", self.image_size as usize, 16, 4096);
        c.count("views_oversample", self.views_oversample as usize, 1, 4);
        c.count(
            "views_oversample × image_size",
            self.views_oversample.saturating_mul(self.image_size) as usize,
            16,
            8192,
        );
        c.count("skinning_k", self.skinning_k, 1, 64);
        if let Some(&j) = self.pose_subset.iter().find(|&&j| j >= joints) {
            c.test(
                "pose_subset",
                j,
                false,
                &format!("joint indices 0 to {} of the body model", joints.max(1) - 1),
            );
        }
        let h = &self.hug;
        c.count("hug.iters", h.iters, 0, 10_000);
        c.within("hug.step", h.step, 0.0, 1.0);
        c.count("hug.smooth", h.smooth, 0, 100);
        c.non_negative("hug.reach", h.reach);
        c.count("hug.sample", h.sample, 1, 100_000_000);
        c.positive("hug.soft", h.soft);
        c.non_negative("hug.hold", h.hold);
        let d = &self.densify;
        c.positive("densify.grad_threshold", d.grad_threshold);
        c.within(
            "densify.percent_dense",
            d.percent_dense,
            f32::MIN_POSITIVE,
            1.0,
        );
        c.within("densify.min_opacity", d.min_opacity, 0.0, 0.99);
        c.positive("densify.max_scale", d.max_scale);
        c.count("densify.max_count", d.max_count, 1, 100_000_000);
        c.non_negative("densify.max_body_distance", d.max_body_distance);
        c.within("densify.reset_opacity", d.reset_opacity, 1e-4, 1.0);
        let lr = &self.lr;
        for (name, v) in [
            ("lr.means", lr.means),
            ("lr.means_final", lr.means_final),
            ("lr.sh_dc", lr.sh_dc),
            ("lr.sh_rest_factor", lr.sh_rest_factor),
            ("lr.scales", lr.scales),
            ("lr.rotations", lr.rotations),
            ("lr.opacity", lr.opacity),
            ("lr.barycentric", lr.barycentric),
            ("lr.shape", lr.shape),
            ("lr.pose", lr.pose),
            ("lr.pose_stage2_factor", lr.pose_stage2_factor),
            ("lr.global", lr.global),
            ("lr.offsets", lr.offsets),
        ] {
            c.non_negative(name, v);
        }
        let w = &self.weights;
        c.within("weights.dssim", w.dssim, 0.0, 1.0);
        for (name, v) in [
            ("weights.edge", w.edge),
            ("weights.laplacian", w.laplacian),
            ("weights.offsets", w.offsets),
            ("weights.pose_subset", w.pose_subset),
            ("weights.opacity", w.opacity),
            ("weights.dist", w.dist),
            ("weights.scale", w.scale),
            ("weights.mask", w.mask),
            ("weights.body_mask", w.body_mask),
        ] {
            c.non_negative(name, v);
        }
        let r = &self.registration;
        c.count("registration.refine_iters", r.refine_iters, 0, MAX_ITERS);
        c.count(
            "registration.orientations_per_start",
            r.orientations_per_start,
            1,
            24,
        );
        c.count("registration.hull_grid", r.hull_grid, 8, 256);
        c.count("registration.finalists", r.finalists, 1, 64);
        let b = &r.body_fit;
        c.count("registration.body_fit.size", b.size as usize, 16, 1024);
        c.count(
            "registration.body_fit.fine_size",
            b.fine_size as usize,
            16,
            1024,
        );
        c.count(
            "registration.body_fit.views_per_step",
            b.views_per_step,
            1,
            256,
        );
        c.count("registration.body_fit.screen_views", b.screen_views, 1, 256);
        for (name, v) in [
            ("registration.body_fit.screen_iters", b.screen_iters),
            ("registration.body_fit.pose_iters", b.pose_iters),
            ("registration.body_fit.shape_iters", b.shape_iters),
            ("registration.body_fit.offset_iters", b.offset_iters),
        ] {
            c.count(name, v, 0, MAX_ITERS);
        }
        for (name, v) in [
            ("registration.body_fit.pose_pull", b.pose_pull),
            ("registration.body_fit.shape_pull", b.shape_pull),
            ("registration.body_fit.offset_laplacian", b.offset_laplacian),
            ("registration.body_fit.offset_l2", b.offset_l2),
        ] {
            c.non_negative(name, v);
        }
        c.0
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
    fn presets_are_valid_and_out_of_range_options_are_named() {
        for p in [Preset::Fast, Preset::Default, Preset::Paper] {
            FitOptions::preset(p).validate(35).unwrap();
        }
        let bad = |f: &dyn Fn(&mut FitOptions)| {
            let mut o = FitOptions::preset(Preset::Fast);
            f(&mut o);
            o.validate(35).unwrap_err().to_string()
        };
        assert_eq!(
            bad(&|o| o.sh_degree = 4),
            "option `sh_degree` = 4 is out of range (0 to 3)"
        );
        let e = bad(&|o| o.densify_until = o.stage2_iters + 1);
        assert!(
            e.contains("densify_until") && e.contains("stage2_iters = 150"),
            "{e}"
        );
        assert!(bad(&|o| o.weights.dist = -1.0).contains("weights.dist"));
        assert!(bad(&|o| o.lr.means = f32::NAN).contains("lr.means"));
        assert!(bad(&|o| o.pose_subset.push(40)).contains("0 to 34"));
        assert!(bad(&|o| o.registration.body_fit.size = 0).contains("body_fit.size"));
    }

    #[test]
    fn every_number_the_fit_uses_is_a_named_option() {
        // report.json's "options" is this serialisation; these once were constants.
        let v = serde_json::to_value(FitOptions::default()).unwrap();
        for path in [
            "/registration/refine_iters",
            "/registration/hull_half_extent",
            "/registration/hull_agree",
            "/registration/hull_min_voxels",
            "/registration/refine_lr",
            "/registration/refine_pose_pull",
            "/lr/sh_rest_factor",
            "/densify/reset_opacity",
            "/views_oversample",
        ] {
            assert!(v.pointer(path).is_some(), "{path} is not in the options");
        }
    }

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
