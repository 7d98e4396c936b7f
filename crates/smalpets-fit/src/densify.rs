//! 3DGS adaptive density control for Stage II: clone, split, prune and opacity reset.
//!
//! Statistics are accumulated every step from the rasterizer's per-Gaussian screen-space
//! mean-gradient norm; every `interval` steps, Gaussians whose average norm exceeds the
//! threshold are cloned (small ones) or split in two (large ones, samples drawn from the
//! Gaussian itself, scales divided by 1.6), and nearly transparent or oversized ones are
//! pruned. As in 3DGS the new cloud is the surviving Gaussians in their old order followed
//! by the new ones, so an optimiser follows with `retain_rows(keep)` then
//! `push_rows(added)` (new Gaussians start with zero moments, as 3DGS does).

use glam::{Mat3, Quat, Vec3};
use smalpets_core::rng::{SeededRng, normal};
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::{logit, sigmoid};

/// Density-control settings (DESIGN.md defaults).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DensifyOptions {
    /// Mean screen-space gradient above which a Gaussian is densified, in 3DGS NDC units.
    pub grad_threshold: f32,
    /// Clone below, split above this largest scale, relative to the scene extent.
    pub percent_dense: f32,
    /// Prune below this opacity.
    pub min_opacity: f32,
    /// Prune Gaussians whose largest scale exceeds this fraction of the scene extent.
    pub max_scale: f32,
    /// Upper bound on the number of Gaussians.
    pub max_count: usize,
    /// Prune Gaussians farther than this from the body's surface, in body lengths
    /// (0 disables), while densifying: skinning would
    /// carry them with faces they do not sit on, and motion drags them off as loose
    /// splats. L_dist pulls the body towards the cloud, not the cloud in, so nothing
    /// else removes them. Hair reaches past the body model's outline (a horse's mane
    /// and tail), and a Gaussian on its way there during densification is pruned too:
    /// on the SPAR3D horse at `default`, 0.05 lost the mane and tail tip (Stage II 35.1
    /// → 30.5 dB), 0.08 gave 35.66 dB and 0.12 gives 36.21 dB (its farthest final
    /// Gaussian 0.075 off the body, 0.050 at 0.08; all ten motions pass either way).
    pub max_body_distance: f32,
    /// Opacity every Gaussian is reset to every `opacity_reset_every` iterations while
    /// densifying (3DGS: 0.01), so that floaters must earn their opacity back.
    pub reset_opacity: f32,
}

impl Default for DensifyOptions {
    fn default() -> Self {
        Self {
            grad_threshold: 2e-4,
            percent_dense: 0.01,
            min_opacity: 0.005,
            max_scale: 0.1,
            max_count: 150_000,
            max_body_distance: 0.12,
            reset_opacity: 0.01,
        }
    }
}

/// Running per-Gaussian statistics between densification steps.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DensifyStats {
    grad_sum: Vec<f32>,
    seen: Vec<u32>,
}

impl DensifyStats {
    pub fn new(n: usize) -> Self {
        Self {
            grad_sum: vec![0.0; n],
            seen: vec![0; n],
        }
    }

    /// Adds one step's screen-space gradient norms (in pixels) of an image of
    /// `width × height`; zero norms mean "not visible" and are not counted, as in 3DGS.
    /// The norm is converted to NDC units (×size/2), so the 3DGS threshold applies.
    pub fn accumulate(&mut self, mean2d_grad_norm_px: &[f32], width: u32, height: u32) {
        let to_ndc = 0.5 * width.max(height) as f32;
        for (i, &g) in mean2d_grad_norm_px.iter().enumerate() {
            if g > 0.0 {
                self.grad_sum[i] += g * to_ndc;
                self.seen[i] += 1;
            }
        }
    }

    fn mean(&self, i: usize) -> f32 {
        if self.seen[i] == 0 {
            0.0
        } else {
            self.grad_sum[i] / self.seen[i] as f32
        }
    }
}

/// Counts of what one density-control step did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct DensifyReport {
    pub cloned: usize,
    pub split: usize,
    pub pruned: usize,
    /// Of the pruned, those beyond `max_body_distance`.
    pub pruned_far: usize,
}

fn max_scale(g: &Gaussians, i: usize) -> f32 {
    let s = &g.log_scales[3 * i..3 * i + 3];
    s[0].max(s[1]).max(s[2]).exp()
}

fn copy_one(src: &Gaussians, i: usize, dst: &mut Gaussians) {
    let c = 3 * src.coeffs();
    dst.means.extend_from_slice(&src.means[3 * i..3 * i + 3]);
    dst.log_scales
        .extend_from_slice(&src.log_scales[3 * i..3 * i + 3]);
    dst.quats.extend_from_slice(&src.quats[4 * i..4 * i + 4]);
    dst.opacity_logits.push(src.opacity_logits[i]);
    dst.sh.extend_from_slice(&src.sh[c * i..c * i + c]);
}

/// What a density-control step changed: which old Gaussians survive (in order) and how
/// many new ones follow them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DensifyOutcome {
    pub keep: Vec<bool>,
    pub added: usize,
    pub report: DensifyReport,
}

/// One density-control step on `g` with the statistics gathered since the last one and
/// the scene extent (radius of the cameras' look-at region); `far` marks the Gaussians
/// beyond `max_body_distance` (empty: none).
pub fn densify_and_prune(
    g: &mut Gaussians,
    stats: &DensifyStats,
    extent: f32,
    far: &[bool],
    opts: &DensifyOptions,
    rng: &mut SeededRng,
) -> DensifyOutcome {
    let n = g.len();
    let mut kept = Gaussians::new(g.sh_degree);
    let mut fresh = Gaussians::new(g.sh_degree);
    let mut keep = vec![false; n];
    let mut report = DensifyReport::default();
    let mut budget = opts.max_count.saturating_sub(n);
    let big = opts.percent_dense * extent;
    for i in 0..n {
        let opacity = sigmoid(g.opacity_logits[i]);
        let scale = max_scale(g, i);
        let is_far = far.get(i).copied().unwrap_or(false);
        if opacity < opts.min_opacity || scale > opts.max_scale * extent || is_far {
            report.pruned += 1;
            report.pruned_far += is_far as usize;
            continue;
        }
        let hot = stats.mean(i) >= opts.grad_threshold && budget > 0;
        if hot && scale > big {
            // Split into two samples of the Gaussian, each 1.6× smaller; the parent goes.
            let q = &g.quats[4 * i..4 * i + 4];
            let rot = Mat3::from_quat(Quat::from_xyzw(q[1], q[2], q[3], q[0]).normalize());
            let s = Vec3::from_slice(&g.log_scales[3 * i..3 * i + 3]).exp();
            let mean = Vec3::from_slice(&g.means[3 * i..3 * i + 3]);
            for _ in 0..2 {
                let z = Vec3::new(normal(rng), normal(rng), normal(rng));
                let p = mean + rot * (s * z);
                copy_one(g, i, &mut fresh);
                let k = fresh.len() - 1;
                fresh.means[3 * k..3 * k + 3].copy_from_slice(&p.to_array());
                for a in 0..3 {
                    fresh.log_scales[3 * k + a] -= 1.6f32.ln();
                }
            }
            report.split += 1;
            budget -= 1;
            continue;
        }
        keep[i] = true;
        copy_one(g, i, &mut kept);
        if hot {
            copy_one(g, i, &mut fresh);
            report.cloned += 1;
            budget -= 1;
        }
    }
    let added = fresh.len();
    for j in 0..added {
        copy_one(&fresh, j, &mut kept);
    }
    *g = kept;
    DensifyOutcome {
        keep,
        added,
        report,
    }
}

/// The 3DGS opacity reset: every opacity is clamped to at most `max_opacity`.
pub fn reset_opacity(g: &mut Gaussians, max_opacity: f32) {
    let cap = logit(max_opacity);
    g.opacity_logits.iter_mut().for_each(|o| *o = o.min(cap));
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::rng::seeded;

    fn cloud() -> Gaussians {
        let mut g = Gaussians::new(0);
        // 0: hot and small → clone; 1: hot and big → split; 2: cold → kept;
        // 3: transparent → pruned; 4: huge → pruned.
        for (scale, opacity) in [
            (0.001, 0.5),
            (0.05, 0.5),
            (0.001, 0.5),
            (0.001, 0.001),
            (0.5, 0.9),
        ] {
            let s = f32::ln(scale);
            g.push(
                [0.0; 3],
                [s, s, s],
                [1.0, 0.0, 0.0, 0.0],
                logit(opacity),
                &[0.0; 3],
            );
        }
        g
    }

    #[test]
    fn clone_split_prune_follow_3dgs() {
        let mut g = cloud();
        let mut stats = DensifyStats::new(g.len());
        // 1e-5 per pixel at 256 px is 1.28e-3 in NDC units: above the 1e-3 threshold.
        stats.accumulate(&[1e-5, 1e-5, 0.0, 1e-5, 1e-5], 256, 256);
        stats.accumulate(&[0.0; 5], 256, 256);
        let out = densify_and_prune(
            &mut g,
            &stats,
            1.0,
            &[],
            &DensifyOptions {
                grad_threshold: 1e-3,
                ..Default::default()
            },
            &mut seeded(1),
        );
        assert_eq!(
            out.report,
            DensifyReport {
                cloned: 1,
                split: 1,
                pruned: 2,
                pruned_far: 0,
            }
        );
        assert_eq!(out.keep, vec![true, false, true, false, false]);
        assert_eq!(out.added, 3, "one clone and two split halves");
        assert_eq!(g.len(), 5);
        // Survivors first (0 and 2), then the clone of 0, then the split halves of 1,
        // 1.6× smaller than their parent.
        assert!((g.log_scales[6] - 0.001f32.ln()).abs() < 1e-6);
        assert!((g.log_scales[9] - (0.05f32 / 1.6).ln()).abs() < 1e-5);
        // The same cloud with the cold one beyond the body: pruned, and counted.
        let mut g = cloud();
        let far = [false, false, true, false, false];
        let out = densify_and_prune(
            &mut g,
            &stats,
            1.0,
            &far,
            &Default::default(),
            &mut seeded(1),
        );
        assert!(!out.keep[2]);
        assert_eq!((out.report.pruned, out.report.pruned_far), (3, 1));
    }

    #[test]
    fn cap_limits_growth_and_reset_clamps() {
        let mut g = cloud();
        let mut stats = DensifyStats::new(g.len());
        stats.accumulate(&[1.0; 5], 64, 64);
        let opts = DensifyOptions {
            max_count: 5,
            ..Default::default()
        };
        let out = densify_and_prune(&mut g, &stats, 1.0, &[], &opts, &mut seeded(1));
        assert_eq!(out.added, 0, "the cloud is at its cap");
        reset_opacity(&mut g, 0.01);
        assert!(g.opacity_logits.iter().all(|&o| sigmoid(o) <= 0.01 + 1e-6));
    }
}
