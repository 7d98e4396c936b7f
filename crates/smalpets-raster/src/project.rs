//! Per-Gaussian projection: world Gaussian → screen-space splat (EWA).
//!
//! One rayon task per chunk of Gaussians; each writes only its own [`Splat2d`], so the
//! pass is embarrassingly parallel and deterministic. The math follows 3DGS / gsplat:
//! Σ = R S Sᵀ Rᵀ, camera covariance W Σ Wᵀ, the affine approximation J of the
//! perspective map (with gsplat's clamped tangents so off-screen Gaussians do not
//! explode), Σ₂ᴰ = J W Σ Wᵀ Jᵀ + eps2d·I, conic = (Σ₂ᴰ)⁻¹.
//!
//! **Support.** A pixel at Mahalanobis distance m gets α = o·exp(−m²/2). It is drawn only
//! where m² ≤ min(9, 2 ln(255·o)): the 3σ ellipse, cut further to the α ≥ 1/255
//! boundary for faint Gaussians. The test is exact and per pixel, so what a Gaussian
//! draws does not depend on tiles, and the bounding box of that ellipse is also the
//! culling box (tight culling at the α < 1/255 boundary). With e = −m²/2 + ln o the test
//! is the single compare `e ≥ emin`, emin = max(ln o − 4.5, −ln 255), and α = exp(e)
//! (the splat stores all of it in base 2, for the kernels' `exp2`).
//! [`geometry`] is shared with the backward pass, which recomputes rather than stores.

use crate::fast_exp;
use crate::mat::{self, M3};
use crate::options::RenderOptions;
use crate::rasterize::TILE;
use crate::sh;
use multiversion::multiversion;
use smalpets_core::camera::Camera;
use smalpets_splat::Gaussians;

/// Per-camera constants of the projection.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View {
    pub rot: M3,
    pub trans: [f32; 3],
    pub cam_pos: [f32; 3],
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    pub width: u32,
    pub height: u32,
    pub near: f32,
    /// Tangent limits (x/z, y/z) beyond which J is evaluated at the limit (gsplat).
    pub lim_x: [f32; 2],
    pub lim_y: [f32; 2],
    pub tiles_x: u32,
    pub tiles_y: u32,
}

impl View {
    pub fn new(cam: &Camera) -> Self {
        let k = &cam.intrinsics;
        let m = cam.camera_from_world.matrix3;
        let cols = [m.x_axis, m.y_axis, m.z_axis];
        let rot = std::array::from_fn(|i| std::array::from_fn(|j| cols[j][i]));
        let t = cam.camera_from_world.translation;
        let tan_x = 0.5 * k.width as f32 / k.fx;
        let tan_y = 0.5 * k.height as f32 / k.fy;
        Self {
            rot,
            trans: [t.x, t.y, t.z],
            cam_pos: cam.position().to_array(),
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
            width: k.width,
            height: k.height,
            near: cam.near,
            lim_x: [
                k.cx / k.fx + 0.3 * tan_x,
                (k.width as f32 - k.cx) / k.fx + 0.3 * tan_x,
            ],
            lim_y: [
                k.cy / k.fy + 0.3 * tan_y,
                (k.height as f32 - k.cy) / k.fy + 0.3 * tan_y,
            ],
            tiles_x: k.width.div_ceil(TILE as u32),
            tiles_y: k.height.div_ceil(TILE as u32),
        }
    }
}

/// One Gaussian as the tile kernels read it, 48 bytes: binning copies one per
/// (tile, Gaussian) pair, so every byte counts (the tile range lives in [`TileRect`]).
/// The exponent, in base 2, at pixel offset (dx, dy) from the mean is
/// `e = na·dx² + nb·dx·dy + nc·dy² + ln_o` with na = −a/2·log₂e, nb = −b·log₂e,
/// nc = −c/2·log₂e for the conic (a, b, c) and ln_o = log₂ o; the pixel is drawn iff
/// `e ≥ emin` (also base 2, see [`Splat2d::emin`]), with α = min(0.99, 2^e).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(16))]
pub(crate) struct Splat2d {
    pub mx: f32,
    pub my: f32,
    pub na: f32,
    pub nb: f32,
    pub nc: f32,
    pub ln_o: f32,
    pub rgb: [f32; 3],
    pub z: f32,
    /// Inclusive pixel-row range of the support (image heights are at most 32768).
    pub y0: i16,
    pub y1: i16,
    /// Inclusive pixel-column range of the support: the tile kernels visit only the
    /// lanes it reaches.
    pub x0: i16,
    pub x1: i16,
}

impl Splat2d {
    /// The exponent's support bound, `log₂ max(o·e^−4.5, 1/255)`: the 3σ ellipse, cut
    /// to α ≥ 1/255 for faint Gaussians. Derived from `ln_o` rather than stored, which
    /// keeps the splat at 48 bytes with its column range.
    #[inline(always)]
    pub fn emin(&self) -> f32 {
        const LOG2_E: f32 = std::f32::consts::LOG2_E;
        (self.ln_o - CUT_3SIGMA * LOG2_E).max(-LN_255 * LOG2_E)
    }
}

const _: () = assert!(std::mem::size_of::<Splat2d>() == 48);

/// A splat's tile range [x0, x1) × [y0, y1); empty when culled.
pub(crate) type TileRect = [u16; 4];

/// Whether a splat with this tile range is drawn at all.
pub(crate) fn is_visible(r: &TileRect) -> bool {
    r[0] < r[1] && r[2] < r[3]
}

/// Everything the projection of one Gaussian computes, kept for the backward pass.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Geometry {
    /// Unit quaternion and the norm of the stored one.
    pub quat: [f32; 4],
    pub quat_norm: f32,
    pub rot: M3,
    pub scale: [f32; 3],
    /// World covariance Σ = R S Sᵀ Rᵀ.
    pub cov3d: M3,
    /// Mean in camera space.
    pub pc: [f32; 3],
    /// Whether x/z, y/z were clamped when building J.
    pub clamped: [bool; 2],
    /// The clamped tangents x/z, y/z.
    pub tan: [f32; 2],
    /// T = J·W (2×3), so Σ₂ᴰ = T Σ Tᵀ (+ eps2d·I).
    pub t: [[f32; 3]; 2],
    /// Σ₂ᴰ without the low-pass: (xx, xy, yy).
    pub cov2d: [f32; 3],
    /// det(Σ₂ᴰ + eps2d·I).
    pub det: f32,
    /// (Σ₂ᴰ + eps2d·I)⁻¹ as (a, b, c).
    pub conic: [f32; 3],
    /// Antialiasing opacity factor (1 when off).
    pub comp: f32,
    pub mean2d: [f32; 2],
}

/// The projection of Gaussian `i`, or `None` when it is behind the near plane or
/// degenerate.
#[inline(always)]
pub(crate) fn geometry(
    g: &Gaussians,
    i: usize,
    view: &View,
    opts: &RenderOptions,
) -> Option<Geometry> {
    let p = [g.means[3 * i], g.means[3 * i + 1], g.means[3 * i + 2]];
    let pc0 = mat::mat_vec(&view.rot, p);
    let pc = [
        pc0[0] + view.trans[0],
        pc0[1] + view.trans[1],
        pc0[2] + view.trans[2],
    ];
    if pc[2].is_nan() || pc[2] < view.near {
        return None;
    }
    let q = &g.quats[4 * i..4 * i + 4];
    let quat_norm = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if quat_norm.is_nan() || quat_norm <= 1e-12 {
        return None;
    }
    let inv_norm = 1.0 / quat_norm;
    let quat = [
        q[0] * inv_norm,
        q[1] * inv_norm,
        q[2] * inv_norm,
        q[3] * inv_norm,
    ];
    let rot = mat::quat_to_rot(quat);
    let ls = &g.log_scales[3 * i..3 * i + 3];
    let scale = [
        fast_exp::exp(ls[0]),
        fast_exp::exp(ls[1]),
        fast_exp::exp(ls[2]),
    ];
    let rs: M3 = std::array::from_fn(|r| std::array::from_fn(|c| rot[r][c] * scale[c]));
    let cov3d = mat::mul_t(&rs, &rs);

    let rz = 1.0 / pc[2];
    let (tx, ty) = (pc[0] * rz, pc[1] * rz);
    let tan = [
        tx.clamp(-view.lim_x[0], view.lim_x[1]),
        ty.clamp(-view.lim_y[0], view.lim_y[1]),
    ];
    let clamped = [tan[0] != tx, tan[1] != ty];
    let j = [
        [view.fx * rz, 0.0, -view.fx * tan[0] * rz],
        [0.0, view.fy * rz, -view.fy * tan[1] * rz],
    ];
    let t: [[f32; 3]; 2] = std::array::from_fn(|r| {
        std::array::from_fn(|c| (0..3).map(|k| j[r][k] * view.rot[k][c]).sum())
    });
    let ts: [[f32; 3]; 2] = std::array::from_fn(|r| {
        std::array::from_fn(|c| (0..3).map(|k| t[r][k] * cov3d[k][c]).sum())
    });
    let dot = |a: &[f32; 3], b: &[f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cov2d = [dot(&ts[0], &t[0]), dot(&ts[0], &t[1]), dot(&ts[1], &t[1])];
    let (a, b, c) = (cov2d[0] + opts.eps2d, cov2d[1], cov2d[2] + opts.eps2d);
    let det = a * c - b * b;
    if det.is_nan() || det <= 1e-12 {
        return None;
    }
    let inv_det = 1.0 / det;
    let conic = [c * inv_det, -b * inv_det, a * inv_det];
    let comp = if opts.antialiased {
        ((cov2d[0] * cov2d[2] - b * b) / det).max(0.0).sqrt()
    } else {
        1.0
    };
    let mean2d = [view.fx * tx + view.cx, view.fy * ty + view.cy];
    Some(Geometry {
        quat,
        quat_norm,
        rot,
        scale,
        cov3d,
        pc,
        clamped,
        tan,
        t,
        cov2d,
        det,
        conic,
        comp,
        mean2d,
    })
}

/// The logistic function (opacity from its logit), with the fast exp.
#[inline(always)]
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + fast_exp::exp(-x))
}

/// Unit direction from the camera centre to Gaussian `i`, and the distance.
#[inline(always)]
pub(crate) fn view_dir(g: &Gaussians, i: usize, view: &View) -> ([f32; 3], f32) {
    let d: [f32; 3] = std::array::from_fn(|k| g.means[3 * i + k] - view.cam_pos[k]);
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
    (d.map(|x| x / n), n)
}

/// The pre-clamp colour of Gaussian `i` at SH `degree`.
#[inline(always)]
pub(crate) fn raw_colour(g: &Gaussians, i: usize, view: &View, degree: usize) -> [f32; 3] {
    let stride = 3 * g.coeffs();
    let shs = &g.sh[i * stride..(i + 1) * stride];
    let dir = if degree == 0 {
        [0.0; 3]
    } else {
        view_dir(g, i, view).0
    };
    sh::colour(degree, shs, dir)
}

/// The support's two cuts in natural-log units, shared by the projector's pixel box and
/// [`Splat2d::emin`] so that the box holds every pixel the kernels draw: the exponent
/// −4.5 of the 3σ ellipse, and α ≥ 1/255.
const CUT_3SIGMA: f32 = 4.5;
const LN_255: f32 = 5.541_264;

/// Projects Gaussian `i` into its splat, tile range (empty when culled) and screen
/// radius. Compiled for AVX-512, AVX2+FMA and baseline x86-64 (chosen at run time), so
/// rounding and `ln` are single instructions or inlined code rather than libm calls.
#[multiversion(targets(
    "x86_64+avx512f+avx512bw+avx512cd+avx512dq+avx512vl+avx2+fma+bmi1+bmi2+lzcnt+popcnt",
    "x86_64+avx2+fma+bmi1+bmi2+lzcnt+popcnt",
))]
pub(crate) fn project_one(
    g: &Gaussians,
    i: usize,
    view: &View,
    opts: &RenderOptions,
    degree: usize,
) -> (Splat2d, TileRect, f32) {
    let culled = (Splat2d::default(), [0; 4], 0.0);
    let Some(geo) = geometry(g, i, view, opts) else {
        return culled;
    };
    let o = sigmoid(g.opacity_logits[i]) * geo.comp;
    if o.is_nan() || o * 255.0 <= 1.0 {
        return culled;
    }
    let ln_o = o.ln();
    let m2 = (2.0 * (ln_o + LN_255)).min(2.0 * CUT_3SIGMA);
    let hx = (m2 * (geo.cov2d[0] + opts.eps2d)).sqrt();
    let hy = (m2 * (geo.cov2d[2] + opts.eps2d)).sqrt();
    let [mx, my] = geo.mean2d;
    // Pixel columns whose centre i + 0.5 lies within [mx − hx, mx + hx].
    let x0 = (mx - hx - 0.5).ceil().max(0.0);
    let x1 = (mx + hx - 0.5).floor().min(view.width as f32 - 1.0);
    let y0 = (my - hy - 0.5).ceil().max(0.0);
    let y1 = (my + hy - 0.5).floor().min(view.height as f32 - 1.0);
    // NaN-safe: a NaN bound fails these comparisons and the Gaussian is culled.
    if !(x0 <= x1 && y0 <= y1) {
        return culled;
    }
    let (x0, x1, y0, y1) = (x0 as u32, x1 as u32, y0 as u32, y1 as u32);
    let tile = TILE as u32;
    let rgb = raw_colour(g, i, view, degree).map(|c| c.max(0.0));
    let [a, b, c] = geo.conic;
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    (
        Splat2d {
            mx,
            my,
            na: -0.5 * LOG2_E * a,
            nb: -LOG2_E * b,
            nc: -0.5 * LOG2_E * c,
            ln_o: LOG2_E * ln_o,
            rgb,
            z: geo.pc[2],
            y0: y0 as i16,
            y1: y1 as i16,
            x0: x0 as i16,
            x1: x1 as i16,
        },
        [
            (x0 / tile) as u16,
            (x1 / tile + 1) as u16,
            (y0 / tile) as u16,
            (y1 / tile + 1) as u16,
        ],
        hx.max(hy),
    )
}
