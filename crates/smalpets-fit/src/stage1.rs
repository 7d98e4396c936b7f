//! Stage I (bound): a fixed number of Gaussians per SMAL face at learnable barycentric
//! coordinates, with rotation and scale from their face, trained jointly with the body
//! (paper §3). L_bound = L_rgb + L_edge + L_lap + ‖d‖² + ‖θ_sub − θ̂_sub‖² + λ_opac·mean(−o).
//!
//! Per step: pose the body, place the splats on its faces, render one training view,
//! then carry ∂L/∂mean and ∂L/∂Σ of every splat back to its face's vertices (summed in a
//! fixed order, so a run is deterministic) and through LBS to the body parameters.

use glam::{Mat3, Quat, Vec3};
use rayon::prelude::*;
use smalpets_core::adam::{Adam, AdamConfig};
use smalpets_core::rng::{Rng, SeededRng};
use smalpets_raster::RenderOptions;
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::{logit, rgb_to_sh_dc, sh_coeffs};

use crate::body::Body;
use crate::body_fit::OutlineTerm;
use crate::bound::{
    BoundGrads, FaceFrame, bary_mean, bound_forward, face_frame, frame_backward, mean_backward,
};
use crate::data::TrainData;
use crate::options::FitOptions;
use crate::photo_step::PhotoStep;
use crate::sh_bands;
use crate::splat_reg::opacity_loss;
use smalpets_smal::mesh_distance::vertex;

/// Thickness of bound splats along the face normal (the paper's ε).
const EPSILON: f32 = 1e-3;

/// The bound splats: face, barycentric logits, opacity and colour of each.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoundCloud {
    pub faces: Vec<u32>,
    pub logits: Vec<f32>,
    pub opacity_logits: Vec<f32>,
    /// SH DC coefficients, `N × 3`.
    pub sh_dc: Vec<f32>,
    /// Higher SH bands, `N × (C−1) × 3`.
    pub sh_rest: Vec<f32>,
    pub sh_degree: usize,
}

fn face_verts(verts: &[f32], f: [u32; 3]) -> [Vec3; 3] {
    f.map(|k| vertex(verts, k))
}

impl BoundCloud {
    /// `per_face` splats on every face, spread inside it, coloured from the training
    /// views they project into.
    pub fn init(
        faces: &[[u32; 3]],
        verts: &[f32],
        per_face: usize,
        sh_degree: usize,
        data: &TrainData,
        rng: &mut SeededRng,
    ) -> Self {
        let n = faces.len() * per_face;
        let mut cloud = Self {
            faces: Vec::with_capacity(n),
            logits: Vec::with_capacity(3 * n),
            opacity_logits: vec![logit(0.8); n],
            sh_dc: Vec::with_capacity(3 * n),
            sh_rest: vec![0.0; n * (sh_coeffs(sh_degree) - 1) * 3],
            sh_degree,
        };
        for (fi, f) in faces.iter().enumerate() {
            for _ in 0..per_face {
                cloud.faces.push(fi as u32);
                cloud
                    .logits
                    .extend((0..3).map(|_| rng.random::<f32>() * 1.5 - 0.75));
                let i = cloud.faces.len() - 1;
                let v = face_verts(verts, *f);
                let p = bound_forward(v, cloud.logit(i), EPSILON).mean;
                cloud.sh_dc.extend(sample_colour(data, p).map(rgb_to_sh_dc));
            }
        }
        cloud
    }

    pub fn len(&self) -> usize {
        self.faces.len()
    }

    pub fn is_empty(&self) -> bool {
        self.faces.is_empty()
    }

    fn logit(&self, i: usize) -> [f32; 3] {
        [
            self.logits[3 * i],
            self.logits[3 * i + 1],
            self.logits[3 * i + 2],
        ]
    }

    /// Places the splats on the posed mesh: fills `out` and returns what the backward
    /// pass needs.
    pub fn place(&self, mesh_faces: &[[u32; 3]], verts: &[f32], out: &mut Gaussians) -> Placed {
        let frames: Vec<(FaceFrame, Quat, Vec3)> = mesh_faces
            .par_iter()
            .map(|&f| {
                let frame = face_frame(face_verts(verts, f), EPSILON);
                let (q, ls) = frame.quat_log_scale();
                (frame, q, ls)
            })
            .collect();
        let n = self.len();
        out.sh_degree = self.sh_degree;
        out.means.resize(3 * n, 0.0);
        out.log_scales.resize(3 * n, 0.0);
        out.quats.resize(4 * n, 0.0);
        out.opacity_logits.clone_from(&self.opacity_logits);
        let bary: Vec<[f32; 3]> = (
            out.means.par_chunks_mut(3),
            out.log_scales.par_chunks_mut(3),
            out.quats.par_chunks_mut(4),
        )
            .into_par_iter()
            .enumerate()
            .with_min_len(1024)
            .map(|(i, (mean, log_scale, quat))| {
                let fi = self.faces[i] as usize;
                let (p, bary) = bary_mean(face_verts(verts, mesh_faces[fi]), self.logit(i));
                let (_, q, ls) = &frames[fi];
                mean.copy_from_slice(&p.to_array());
                log_scale.copy_from_slice(&ls.to_array());
                quat.copy_from_slice(&[q.w, q.x, q.y, q.z]);
                bary
            })
            .collect();
        sh_bands::merge(&self.sh_dc, &self.sh_rest, self.sh_degree, &mut out.sh);
        Placed {
            frames: frames.into_iter().map(|(f, _, _)| f).collect(),
            bary,
        }
    }
}

/// The bound splats' geometry on the posed mesh, kept for the backward pass.
pub struct Placed {
    /// Per mesh face.
    pub frames: Vec<FaceFrame>,
    /// Per splat.
    pub bary: Vec<[f32; 3]>,
}

/// The average colour of `p` over the training views where it lands inside the mask
/// (occlusion ignored: an initial guess only), grey when no view sees it.
pub fn sample_colour(data: &TrainData, p: Vec3) -> [f32; 3] {
    let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
    for &j in data.train.iter().step_by((data.train.len() / 12).max(1)) {
        let view = &data.views[j];
        let Some((u, v, _)) = view.camera.project(p) else {
            continue;
        };
        let (w, h) = (view.camera.width() as f32, view.camera.height() as f32);
        if u < 0.0 || v < 0.0 || u >= w || v >= h {
            continue;
        }
        let k = v as usize * view.camera.width() as usize + u as usize;
        let a = view.alpha[k];
        if a > 0.5 {
            for c in 0..3 {
                sum[c] += view.rgb_premul[3 * k + c] / a;
            }
            n += 1.0;
        }
    }
    if n == 0.0 {
        [0.5; 3]
    } else {
        sum.map(|s| s / n)
    }
}

/// The full 3×3 symmetric ∂L/∂Σ from the rasterizer's six unique values (whose
/// off-diagonals count both symmetric entries).
pub fn cov_grad_matrix(v: &[f32]) -> Mat3 {
    let (xx, xy, xz, yy, yz, zz) = (v[0], 0.5 * v[1], 0.5 * v[2], v[3], 0.5 * v[4], v[5]);
    Mat3::from_cols(
        Vec3::new(xx, xy, xz),
        Vec3::new(xy, yy, yz),
        Vec3::new(xz, yz, zz),
    )
}

/// Optimiser of the bound cloud: logits, opacities, SH DC, SH rest.
pub fn bound_adam(cloud: &BoundCloud, opts: &FitOptions) -> Adam {
    Adam::new(
        AdamConfig::default(),
        &[
            (opts.lr.barycentric, cloud.logits.len()),
            (opts.lr.opacity, cloud.opacity_logits.len()),
            (opts.lr.sh_dc, cloud.sh_dc.len()),
            (opts.lr.sh_dc * opts.lr.sh_rest_factor, cloud.sh_rest.len()),
        ],
    )
}

/// Values logged for one Stage I step.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepLog {
    pub loss: f32,
    pub rgb: f32,
}

/// One Stage I step on training view `view_index` with background `bg`; `outline`
/// adds the body's own silhouette term (`weights.body_mask`).
#[allow(clippy::too_many_arguments)]
pub fn step(
    body: &mut Body<'_>,
    cloud: &mut BoundCloud,
    adam: &mut Adam,
    photo: &mut PhotoStep,
    data: &TrainData,
    view_index: usize,
    render: &RenderOptions,
    opts: &FitOptions,
    outline: Option<&mut OutlineTerm>,
) -> Result<StepLog, crate::FitError> {
    let model = body.model;
    let verts = body.forward()?.to_vec();
    let mut g = Gaussians::new(cloud.sh_degree);
    let placed = cloud.place(&model.faces, &verts, &mut g);
    let w = &opts.weights;
    let (loss, grads) = photo.run(&g, &data.views[view_index], render, w.dssim, w.mask)?;
    // Splat gradients → face vertices: the positions per splat, the shared frames per
    // face from the sum of their splats' ∂L/∂Σ (parallel, then summed serially in a
    // fixed order, so a run is deterministic).
    let per_splat: Vec<BoundGrads> = (0..cloud.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            let v = face_verts(&verts, model.faces[cloud.faces[i] as usize]);
            let v_mean = Vec3::from_slice(&grads.splat.v_means[3 * i..3 * i + 3]);
            mean_backward(v, placed.bary[i], v_mean)
        })
        .collect();
    let mut face_cov = vec![[0.0f32; 6]; model.faces.len()];
    for (i, &fi) in cloud.faces.iter().enumerate() {
        let sum = &mut face_cov[fi as usize];
        for (s, g) in sum.iter_mut().zip(&grads.splat.v_cov3d[6 * i..6 * i + 6]) {
            *s += g;
        }
    }
    let per_face: Vec<[Vec3; 3]> = (
        model.faces.par_iter(),
        placed.frames.par_iter(),
        face_cov.par_iter(),
    )
        .into_par_iter()
        .with_min_len(512)
        .map(|(&f, frame, cov)| frame_backward(face_verts(&verts, f), frame, cov_grad_matrix(cov)))
        .collect();
    let mut add = |f: [u32; 3], v: &[Vec3; 3]| {
        for (k, &vi) in f.iter().enumerate() {
            for c in 0..3 {
                body.v_verts[3 * vi as usize + c] += v[k][c];
            }
        }
    };
    let mut v_logits = vec![0.0f32; cloud.logits.len()];
    for (i, bg) in per_splat.iter().enumerate() {
        add(model.faces[cloud.faces[i] as usize], &bg.v);
        v_logits[3 * i..3 * i + 3].copy_from_slice(&bg.logits);
    }
    for (&f, v) in model.faces.iter().zip(&per_face) {
        add(f, v);
    }
    let reg = opacity_loss(
        &cloud.opacity_logits,
        w.opacity,
        &mut grads.splat.v_opacity_logits,
    );
    adam.step(
        &mut [
            &mut cloud.logits,
            &mut cloud.opacity_logits,
            &mut cloud.sh_dc,
            &mut cloud.sh_rest,
        ],
        &[
            &v_logits,
            &grads.splat.v_opacity_logits,
            grads.v_sh_dc,
            grads.v_sh_rest,
        ],
    );
    let silhouette = match outline {
        Some(o) => o.add(
            &model.faces,
            &verts,
            view_index,
            w.body_mask,
            &mut body.v_verts,
        )?,
        None => 0.0,
    };
    let terms = body.step(w);
    let mesh = w.body_mask * silhouette
        + w.edge * terms.edge as f32
        + w.laplacian * terms.laplacian as f32
        + w.offsets * terms.offsets as f32
        + w.pose_subset * terms.pose_subset as f32;
    Ok(StepLog {
        loss: loss.rgb + w.mask * loss.mask + w.opacity * reg + mesh,
        rgb: loss.rgb,
    })
}

/// The bound cloud on the current body as a plain Gaussian cloud (the start of Stage II).
pub fn detach(body: &mut Body<'_>, cloud: &BoundCloud) -> Result<Gaussians, crate::FitError> {
    let verts = body.forward()?.to_vec();
    let mut g = Gaussians::new(cloud.sh_degree);
    cloud.place(&body.model.faces, &verts, &mut g);
    Ok(g)
}
