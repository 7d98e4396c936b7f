//! Stage II (unbound): the Gaussians leave their faces and are optimised directly, with
//! 3DGS density control early on, while the body follows them through L_dist (paper §3):
//! L_unbound = L_rgb + L_edge + L_lap + ‖d‖² + ‖θ_sub − θ̂_sub‖² + λ_dist·L_dist + L_s
//! + λ_opac·mean(−o log o).
//!
//! The photometric gradient reaches only the Gaussians; L_dist reaches only the body.
//! The body therefore changes only through L_dist, its own terms and its silhouette
//! term (which keeps it on the outlines while free Gaussians and floaters pull on it
//! through L_dist), so it is updated on
//! every `BODY_EVERY`-th step, which is also when the closest-point index is rebuilt on
//! the current posed mesh (a k-d tree over 8k faces and a query per Gaussian are the
//! expensive part of the term). L_dist, a mean over the Gaussians, is estimated on at
//! most [`DIST_SAMPLE`] of them per body step, a stride that starts one further each
//! time, so that every Gaussian pulls in turn.

use smalpets_core::adam::{Adam, AdamConfig};
use smalpets_core::rng::SeededRng;
use smalpets_raster::RenderOptions;
use smalpets_splat::Gaussians;

use crate::body::Body;
use crate::body_fit::OutlineTerm;
use crate::data::TrainData;
use crate::densify::{DensifyReport, DensifyStats, densify_and_prune, reset_opacity};
use crate::options::FitOptions;
use crate::photo_step::PhotoStep;
use crate::sh_bands;
use crate::splat_reg::{opacity_entropy_loss, scale_loss};
use smalpets_smal::mesh_distance::{MeshDistance, distances_in_body_lengths};

/// The body is updated (and L_dist evaluated) every this-many steps.
pub const BODY_EVERY: usize = 10;

/// Most Gaussians L_dist is measured on per body step. A closest-point query costs about
/// 2 µs on one core: all of 40–90k Gaussians on 400 body steps of a `default` fit are
/// 12–35 million queries, about three quarters of the closest-point work that made up
/// 12% of the profile of the three.js horse's whole fit.
pub const DIST_SAMPLE: usize = 8192;

/// Every `stride`-th point (flat `N × 3`) from `start % stride`.
fn strided(points: &[f32], stride: usize, start: usize) -> Vec<f32> {
    points
        .chunks_exact(3)
        .skip(start % stride)
        .step_by(stride)
        .flatten()
        .copied()
        .collect()
}

/// Adam groups of the free cloud, with their row strides for density control.
const GROUPS: usize = 6;

/// The free cloud being optimised, SH split into DC and higher bands so each has its own
/// learning rate.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FreeCloud {
    pub g: Gaussians,
    sh_dc: Vec<f32>,
    sh_rest: Vec<f32>,
    adam: Adam,
    stats: DensifyStats,
}

impl FreeCloud {
    pub fn new(g: Gaussians, opts: &FitOptions) -> Self {
        let (mut sh_dc, mut sh_rest) = (Vec::new(), Vec::new());
        sh_bands::split(&g.sh, g.sh_degree, &mut sh_dc, &mut sh_rest);
        let lr = &opts.lr;
        let adam = Adam::new(
            AdamConfig::default(),
            &[
                (lr.means, g.means.len()),
                (lr.scales, g.log_scales.len()),
                (lr.rotations, g.quats.len()),
                (lr.opacity, g.opacity_logits.len()),
                (lr.sh_dc, sh_dc.len()),
                (lr.sh_dc * lr.sh_rest_factor, sh_rest.len()),
            ],
        );
        let stats = DensifyStats::new(g.len());
        Self {
            g,
            sh_dc,
            sh_rest,
            adam,
            stats,
        }
    }

    /// The optimised cloud.
    pub fn into_gaussians(mut self) -> Gaussians {
        sh_bands::merge(&self.sh_dc, &self.sh_rest, self.g.sh_degree, &mut self.g.sh);
        self.g
    }

    fn strides(&self) -> [usize; GROUPS] {
        let c = self.g.coeffs();
        [3, 3, 4, 1, 3, 3 * (c - 1)]
    }

    /// One density-control step; keeps the optimiser's moments of the survivors.
    /// `body` is the current body mesh (flat vertices, faces), which the far-pruning
    /// rule measures against.
    fn densify(
        &mut self,
        extent: f32,
        body: (&[f32], &[[u32; 3]]),
        opts: &FitOptions,
        rng: &mut SeededRng,
    ) -> DensifyReport {
        sh_bands::merge(&self.sh_dc, &self.sh_rest, self.g.sh_degree, &mut self.g.sh);
        let far = far_from_body(&self.g, body, opts.densify.max_body_distance);
        let out = densify_and_prune(&mut self.g, &self.stats, extent, &far, &opts.densify, rng);
        for (k, stride) in self.strides().into_iter().enumerate() {
            self.adam.retain_rows(k, stride, &out.keep);
            self.adam.push_rows(k, stride, out.added);
        }
        sh_bands::split(
            &self.g.sh,
            self.g.sh_degree,
            &mut self.sh_dc,
            &mut self.sh_rest,
        );
        self.stats = DensifyStats::new(self.g.len());
        out.report
    }
}

/// Which Gaussians are farther than `limit` body lengths (the mesh's largest
/// bounding-box side) from the mesh; empty when `limit` is 0.
fn far_from_body(g: &Gaussians, (verts, faces): (&[f32], &[[u32; 3]]), limit: f32) -> Vec<bool> {
    if limit <= 0.0 {
        return Vec::new();
    }
    distances_in_body_lengths(verts, faces, &g.means)
        .into_iter()
        .map(|d| d > limit)
        .collect()
}

/// Values logged for one Stage II step.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepLog {
    pub loss: f32,
    pub rgb: f32,
    pub dist: Option<f32>,
    pub densified: Option<DensifyReport>,
}

/// One Stage II step at iteration `it` (0-based within the stage); `outline` adds the
/// body's own silhouette term to its updates, as in Stage I.
#[allow(clippy::too_many_arguments)]
pub fn step(
    it: usize,
    body: &mut Body<'_>,
    cloud: &mut FreeCloud,
    photo: &mut PhotoStep,
    data: &TrainData,
    view_index: usize,
    render: &RenderOptions,
    opts: &FitOptions,
    rng: &mut SeededRng,
    outline: Option<&mut OutlineTerm>,
) -> Result<StepLog, crate::FitError> {
    let w = &opts.weights;
    let total = opts.stage2_iters.max(1) as f32;
    // 3DGS: the position learning rate is relative to the scene extent and decays
    // exponentially over the stage.
    let t = it as f32 / total;
    cloud.adam.groups[0].lr =
        data.extent() * opts.lr.means * (opts.lr.means_final / opts.lr.means).powf(t);

    sh_bands::merge(
        &cloud.sh_dc,
        &cloud.sh_rest,
        cloud.g.sh_degree,
        &mut cloud.g.sh,
    );
    let view = &data.views[view_index];
    let (loss, grads) = photo.run(&cloud.g, view, render, w.dssim, w.mask)?;
    if it < opts.densify_until {
        cloud.stats.accumulate(
            &grads.splat.mean2d_grad_norm,
            view.camera.width(),
            view.camera.height(),
        );
    }
    let v = grads.splat;
    let ls = scale_loss(&cloud.g.log_scales, w.scale, &mut v.v_log_scales);
    let ent = opacity_entropy_loss(&cloud.g.opacity_logits, w.opacity, &mut v.v_opacity_logits);
    cloud.adam.step(
        &mut [
            &mut cloud.g.means,
            &mut cloud.g.log_scales,
            &mut cloud.g.quats,
            &mut cloud.g.opacity_logits,
            &mut cloud.sh_dc,
            &mut cloud.sh_rest,
        ],
        &[
            &v.v_means,
            &v.v_log_scales,
            &v.v_quats,
            &v.v_opacity_logits,
            grads.v_sh_dc,
            grads.v_sh_rest,
        ],
    );

    let mut log = StepLog {
        loss: loss.rgb + w.mask * loss.mask + w.scale * ls + w.opacity * ent,
        rgb: loss.rgb,
        ..Default::default()
    };
    if it.is_multiple_of(BODY_EVERY) {
        let verts = body.forward()?.to_vec();
        let md = MeshDistance::new(&verts, &body.model.faces);
        let stride = cloud.g.len().div_ceil(DIST_SAMPLE).max(1);
        let sample = strided(&cloud.g.means, stride, it / BODY_EVERY);
        let dist = md.loss_and_grad(&sample, w.dist, &mut body.v_verts);
        if let Some(o) = outline {
            let faces = &body.model.faces;
            log.loss +=
                w.body_mask * o.add(faces, &verts, view_index, w.body_mask, &mut body.v_verts)?;
        }
        body.step(w);
        log.dist = Some(dist);
        log.loss += w.dist * dist;
    }
    let every = opts.densify_every.max(1);
    if it < opts.densify_until && it > 0 && it.is_multiple_of(every) {
        let verts = body.forward()?.to_vec();
        let mesh = (verts.as_slice(), body.model.faces.as_slice());
        log.densified = Some(cloud.densify(data.extent(), mesh, opts, rng));
    }
    if it < opts.densify_until && it > 0 && it.is_multiple_of(opts.opacity_reset_every.max(1)) {
        reset_opacity(&mut cloud.g, opts.densify.reset_opacity);
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::strided;

    #[test]
    fn the_distance_sample_takes_every_stride_th_point_from_a_moving_start() {
        let points: Vec<f32> = (0..10).flat_map(|i| [i as f32, 0.0, 0.0]).collect();
        let xs =
            |start| -> Vec<f32> { strided(&points, 3, start).chunks(3).map(|p| p[0]).collect() };
        assert_eq!(xs(0), [0.0, 3.0, 6.0, 9.0]);
        assert_eq!(xs(4), [1.0, 4.0, 7.0]);
        assert_eq!(strided(&points, 1, 7), points);
    }
}
