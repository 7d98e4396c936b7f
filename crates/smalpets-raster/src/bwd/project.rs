//! Backward of the projection, one Gaussian at a time (one rayon task per chunk, each
//! writing only its own gradient slots). The forward intermediates are recomputed with
//! `project::geometry` instead of being stored.

use super::rasterize::IsectGrad;
use super::sh::colour_vjp;
use crate::mat::{self, M3};
use crate::options::RenderOptions;
use crate::project::{View, geometry, raw_colour, sigmoid, view_dir};
use multiversion::multiversion;
use smalpets_splat::Gaussians;

/// One Gaussian's parameter gradients (slices into `GaussianGrads`).
pub(crate) struct GradSlots<'a> {
    pub v_mean: &'a mut [f32],
    pub v_log_scale: &'a mut [f32],
    pub v_quat: &'a mut [f32],
    pub v_opacity_logit: &'a mut f32,
    pub v_sh: &'a mut [f32],
    pub v_cov3d: &'a mut [f32],
    pub mean2d_grad_norm: &'a mut f32,
}

/// Chains the summed screen-space gradient `sg` of Gaussian `i` to its parameters
/// (multiversioned like `project::project_one`).
#[multiversion(targets(
    "x86_64+avx512f+avx512bw+avx512cd+avx512dq+avx512vl+avx2+fma+bmi1+bmi2+lzcnt+popcnt",
    "x86_64+avx2+fma+bmi1+bmi2+lzcnt+popcnt",
))]
pub(crate) fn project_vjp(
    g: &Gaussians,
    i: usize,
    view: &View,
    opts: &RenderOptions,
    degree: usize,
    sg: &IsectGrad,
    out: GradSlots<'_>,
) {
    let Some(geo) = geometry(g, i, view, opts) else {
        return;
    };
    let [v_mx, v_my, v_ca, v_cb, v_cc, v_ln_o, vr, vg, vb, v_depth] = *sg;
    *out.mean2d_grad_norm = (v_mx * v_mx + v_my * v_my).sqrt();

    // Opacity: ln o = ln σ(l) + ln comp.
    *out.v_opacity_logit = v_ln_o * (1.0 - sigmoid(g.opacity_logits[i]));

    // Colour (clamped at 0) → SH coefficients and view direction.
    let mut v_mean = [0.0f32; 3];
    let raw = raw_colour(g, i, view, degree);
    let v_col: [f32; 3] = std::array::from_fn(|c| if raw[c] > 0.0 { [vr, vg, vb][c] } else { 0.0 });
    let stride = 3 * g.coeffs();
    let sh = &g.sh[i * stride..(i + 1) * stride];
    let (dir, dist) = if degree == 0 {
        ([0.0; 3], 1.0)
    } else {
        view_dir(g, i, view)
    };
    let v_dir = colour_vjp(degree, sh, dir, v_col, out.v_sh);
    if degree > 0 {
        v_mean = mat::normalize_vjp(dir, dist, v_dir);
    }

    // Conic → blurred 2D covariance: d(K) = −K d(Σ) K.
    let [ka, kb, kc] = geo.conic;
    let k2 = [[ka, kb], [kb, kc]];
    let gc = [[v_ca, 0.5 * v_cb], [0.5 * v_cb, v_cc]];
    let kg: [[f32; 2]; 2] =
        std::array::from_fn(|r| std::array::from_fn(|c| k2[r][0] * gc[0][c] + k2[r][1] * gc[1][c]));
    let v2: [[f32; 2]; 2] = std::array::from_fn(|r| {
        std::array::from_fn(|c| -(kg[r][0] * k2[0][c] + kg[r][1] * k2[1][c]))
    });
    // Single-parameter gradients of (xx, xy, yy).
    let (mut v_a0, mut v_b0, mut v_c0) = (v2[0][0], 2.0 * v2[0][1], v2[1][1]);
    if opts.antialiased && geo.comp > 0.0 {
        let [a0, b, c0] = geo.cov2d;
        let (a, c) = (a0 + opts.eps2d, c0 + opts.eps2d);
        let det_o = a0 * c0 - b * b;
        // ∂L/∂comp = ∂L/∂ln o / comp; d comp = comp/2 (d det_o/det_o − d det_b/det_b).
        let f = 0.5 * v_ln_o;
        v_a0 += f * (c0 / det_o - c / geo.det);
        v_c0 += f * (a0 / det_o - a / geo.det);
        v_b0 += f * (-2.0 * b / det_o + 2.0 * b / geo.det);
    }
    let v2 = [[v_a0, 0.5 * v_b0], [0.5 * v_b0, v_c0]];

    // Σ₂ᴰ = T Σ Tᵀ: ∂Σ = Tᵀ V T, ∂T = 2 V T Σ.
    let t = &geo.t;
    let vt: [[f32; 3]; 2] =
        std::array::from_fn(|r| std::array::from_fn(|c| v2[r][0] * t[0][c] + v2[r][1] * t[1][c]));
    let v_cov: M3 =
        std::array::from_fn(|r| std::array::from_fn(|c| t[0][r] * vt[0][c] + t[1][r] * vt[1][c]));
    let v_t: [[f32; 3]; 2] = std::array::from_fn(|r| {
        std::array::from_fn(|c| 2.0 * (0..3).map(|k| vt[r][k] * geo.cov3d[k][c]).sum::<f32>())
    });
    out.v_cov3d.copy_from_slice(&[
        v_cov[0][0],
        2.0 * v_cov[0][1],
        2.0 * v_cov[0][2],
        v_cov[1][1],
        2.0 * v_cov[1][2],
        v_cov[2][2],
    ]);

    // Σ = M Mᵀ with M = R S.
    let rs: M3 = std::array::from_fn(|r| std::array::from_fn(|c| geo.rot[r][c] * geo.scale[c]));
    let v_m = mat::mul(&v_cov, &rs).map(|row| row.map(|x| 2.0 * x));
    let v_rot: M3 = std::array::from_fn(|r| std::array::from_fn(|c| v_m[r][c] * geo.scale[c]));
    for c in 0..3 {
        let v_s: f32 = (0..3).map(|r| v_m[r][c] * geo.rot[r][c]).sum();
        out.v_log_scale[c] = v_s * geo.scale[c];
    }
    let v_qn = mat::quat_to_rot_vjp(geo.quat, &v_rot);
    out.v_quat
        .copy_from_slice(&mat::normalize_vjp(geo.quat, geo.quat_norm, v_qn));

    // T = J W → J → camera-space mean.
    let v_j: [[f32; 3]; 2] = std::array::from_fn(|r| {
        std::array::from_fn(|k| (0..3).map(|c| v_t[r][c] * view.rot[k][c]).sum())
    });
    let [x, y, z] = geo.pc;
    let rz = 1.0 / z;
    let [u, v] = geo.tan;
    let mut v_pc = [0.0f32; 3];
    v_pc[2] += (-view.fx * v_j[0][0] - view.fy * v_j[1][1]
        + view.fx * u * v_j[0][2]
        + view.fy * v * v_j[1][2])
        * rz
        * rz;
    let v_u = -view.fx * rz * v_j[0][2];
    let v_v = -view.fy * rz * v_j[1][2];
    if !geo.clamped[0] {
        v_pc[0] += v_u * rz;
        v_pc[2] -= v_u * u * rz;
    }
    if !geo.clamped[1] {
        v_pc[1] += v_v * rz;
        v_pc[2] -= v_v * v * rz;
    }
    // mean2d = (fx x/z + cx, fy y/z + cy), depth = z.
    v_pc[0] += view.fx * rz * v_mx;
    v_pc[1] += view.fy * rz * v_my;
    v_pc[2] += -(view.fx * x * v_mx + view.fy * y * v_my) * rz * rz + v_depth;

    let v_world = mat::mat_t_vec(&view.rot, v_pc);
    for k in 0..3 {
        out.v_mean[k] = v_mean[k] + v_world[k];
    }
}
