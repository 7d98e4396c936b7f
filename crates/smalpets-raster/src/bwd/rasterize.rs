//! Backward compositing of one 16×16 tile, back to front.
//!
//! **Parallel decomposition:** one rayon task per tile, the same depth-sorted list walked
//! from the last drawn entry to the first; per-pixel state (T, the colour-behind term Q)
//! in stack arrays, recomputed from T_final and the per-pixel last count, so no per-pixel
//! lists are stored. **Determinism:** each tile writes one gradient record per list entry
//! (`IsectGrad`), the caller sums them per Gaussian in a fixed order.
//! **Vectorisation:** rows of 16 lanes as in the forward (same `e` and α expressions, so
//! the drawn set is identical); a Gaussian's gradient sums stay in 7 lane registers over
//! all of its rows in the tile and are reduced once, all ten sums in one shuffle tree
//! (`lane_sums`). Rows past the last entry drawn in them are skipped.
//!
//! Per pixel, with T⁻ᵢ the transmittance in front of i and Sᵢ = Σ_{j>i} wⱼcⱼ + T_final·bg:
//! ∂C/∂αᵢ = cᵢT⁻ᵢ − Sᵢ/(1−αᵢ), ∂A/∂αᵢ = T_final/(1−αᵢ) for A = 1 − T_final. All image
//! gradients fold into the scalar Q = v·S − v_A·T_final, so
//! ∂L/∂αᵢ = T⁻ᵢ·(v·cᵢ) − Q/(1−αᵢ), then Q += wᵢ·(v·cᵢ) (colour and depth alike).

use crate::fast_exp;
use crate::project::Splat2d;
use crate::rasterize::{
    ALPHA_MAX, Rows, Span, TILE, TilePixels, lane_x, lanes, lanes_mut, span, splat_rows,
};
use multiversion::multiversion;
use multiversion::target::match_target;

/// A tile's image gradients, prepared by the caller: `v` on colour, `v_depth` on the
/// accumulated depth Σ wᵢ zᵢ, and the initial Q = T_final·(v·bg − v_alpha).
#[derive(Debug, Clone, Copy)]
pub(crate) struct TileGrads {
    pub v_rgb: [Rows<f32>; 3],
    pub v_depth: Rows<f32>,
    pub q: Rows<f32>,
}

impl Default for TileGrads {
    fn default() -> Self {
        Self {
            v_rgb: [[[0.0; TILE]; TILE]; 3],
            v_depth: [[0.0; TILE]; TILE],
            q: [[0.0; TILE]; TILE],
        }
    }
}

/// Gradient of one (tile, Gaussian) pair, w.r.t. the splat's screen parameters:
/// mean2d (x, y), conic (a, b, c), ln o, colour (r, g, b) and depth z.
pub(crate) type IsectGrad = [f32; 10];

/// Writes the tile's gradient records into `out`, one per entry of `list`. `DEPTH` is
/// false when there is no depth gradient, which drops its terms from the pixel loop.
#[multiversion(targets(
    "x86_64+avx512f+avx512bw+avx512cd+avx512dq+avx512vl+avx2+fma+bmi1+bmi2+lzcnt+popcnt",
    "x86_64+avx2+fma+bmi1+bmi2+lzcnt+popcnt",
))]
pub(crate) fn backward_tile<const DEPTH: bool>(
    list: &[Splat2d],
    x0: u32,
    y0: u32,
    saved: &TilePixels,
    grads: &mut TileGrads,
    out: &mut [IsectGrad],
) {
    // A row is one register on AVX-512: no narrow windows there, and its own lane sums.
    match_target! {
        "x86_64+avx512f" => backward_list::<DEPTH, true>(list, x0, y0, saved, grads, out, false),
        _ => backward_list::<DEPTH, false>(list, x0, y0, saved, grads, out, true),
    }
}

/// [`backward_tile`]'s body, with or without the narrow windows of [`span`]; `AVX512`
/// (true only inside the AVX-512 version) sums the lanes with its shuffles.
#[inline(always)]
fn backward_list<const DEPTH: bool, const AVX512: bool>(
    list: &[Splat2d],
    x0: u32,
    y0: u32,
    saved: &TilePixels,
    grads: &mut TileGrads,
    out: &mut [IsectGrad],
    narrow: bool,
) {
    let tile = Fixed {
        px: lane_x(x0),
        y0,
        saved,
        row_end: saved.last.map(|row| row.into_iter().max().unwrap_or(0)),
    };
    let end = tile.row_end.iter().copied().max().unwrap_or(0) as usize;
    out[end..].fill([0.0; 10]);
    let mut t = saved.t;
    for k in (0..end).rev() {
        let s = &list[k];
        let kk = k as u32;
        let rows = match span(s, x0, narrow) {
            Span::Four(off) => lane_grads::<4, DEPTH>(s, kk, off, &tile, &mut t, grads),
            Span::Eight(off) => lane_grads::<8, DEPTH>(s, kk, off, &tile, &mut t, grads),
            Span::Row => lane_grads::<TILE, DEPTH>(s, kk, 0, &tile, &mut t, grads),
        };
        let [ve, ve_dx, ve_dy, ve_dx2, ve_dxdy, ve_dy2, sr, sg, sb, sz] = sums::<AVX512>(&rows);
        // Back to the natural conic (the splat stores it scaled by log₂e).
        const LN_2: f32 = std::f32::consts::LN_2;
        let (a, b, c) = (-2.0 * LN_2 * s.na, -LN_2 * s.nb, -2.0 * LN_2 * s.nc);
        out[k] = [
            a * ve_dx + b * ve_dy,
            b * ve_dx + c * ve_dy,
            -0.5 * ve_dx2,
            -ve_dxdy,
            -0.5 * ve_dy2,
            ve,
            sr,
            sg,
            sb,
            sz,
        ];
    }
}

/// What the backward reads of a tile and never changes over its list.
struct Fixed<'a> {
    /// Pixel-centre x of each lane.
    px: [f32; TILE],
    /// The tile's first pixel row.
    y0: u32,
    saved: &'a TilePixels,
    /// Per row, the count up to the last entry drawn anywhere in it: rows past it are
    /// skipped.
    row_end: [u32; TILE],
}

/// Per lane, the sums of list entry `kk` (splat `s`) over the `W` lanes from `off` of its
/// rows, stepping the transmittance `t` and the Q term back past it: ∂L/∂e and its
/// dx, dy, dx², dx·dy, dy² moments, and the colour and depth weights, as full 16-lane
/// rows for the one fixed reduction tree (zeros in the lanes left out, as they would
/// have summed).
#[inline(always)]
fn lane_grads<const W: usize, const DEPTH: bool>(
    s: &Splat2d,
    kk: u32,
    off: usize,
    tile: &Fixed<'_>,
    t: &mut Rows<f32>,
    grads: &mut TileGrads,
) -> [[f32; TILE]; 10] {
    let Fixed {
        px,
        y0,
        saved,
        row_end,
    } = tile;
    let y0 = *y0;
    // Locals, so the row loop keeps them in registers instead of reloading the splat.
    let Splat2d {
        mx,
        my,
        na,
        nb,
        nc,
        ln_o,
        rgb: [cr, cg, cb],
        z,
        ..
    } = *s;
    let emin = s.emin();
    let pxw: &[f32; W] = lanes(px, off);
    let mut acc = [[0.0f32; W]; 7];
    for row in splat_rows(s, y0) {
        if kk >= row_end[row] {
            continue;
        }
        let dy = (y0 + row as u32) as f32 + 0.5 - my;
        let bq = nb * dy;
        let cq = nc * dy * dy + ln_o;
        let last: &[u32; W] = lanes(&saved.last[row], off);
        let t: &mut [f32; W] = lanes_mut(&mut t[row], off);
        let q: &mut [f32; W] = lanes_mut(&mut grads.q[row], off);
        let [vr, vg, vb] = &grads.v_rgb;
        let (vr, vg, vb, vz) = (
            lanes::<W, _>(&vr[row], off),
            lanes::<W, _>(&vg[row], off),
            lanes::<W, _>(&vb[row], off),
            lanes::<W, _>(&grads.v_depth[row], off),
        );
        let [s_ve, s_vedy, s_vedy2, s_r, s_g, s_b, s_z] = &mut acc;
        for l in 0..W {
            let dx = pxw[l] - mx;
            let e = na.mul_add(dx, bq).mul_add(dx, cq);
            let ex = fast_exp::exp2(e);
            let alpha = ex.min(ALPHA_MAX);
            let valid = (e >= emin) & (kk < last[l]);
            let inv = 1.0 / (1.0 - alpha);
            let t_before = t[l] * inv;
            let w = alpha * t_before;
            let dz = if DEPTH { vz[l] * z } else { 0.0 };
            let dot = vr[l].mul_add(cr, vg[l].mul_add(cg, vb[l].mul_add(cb, dz)));
            let v_alpha = t_before.mul_add(dot, -q[l] * inv);
            // ∂L/∂e for the natural exponent (α = e^(e₂ ln 2), so dα/de = α).
            let v_e = if valid & (ex < ALPHA_MAX) {
                alpha * v_alpha
            } else {
                0.0
            };
            let w = if valid { w } else { 0.0 };
            s_ve[l] += v_e;
            s_vedy[l] = v_e.mul_add(dy, s_vedy[l]);
            s_vedy2[l] = (v_e * dy).mul_add(dy, s_vedy2[l]);
            s_r[l] = w.mul_add(vr[l], s_r[l]);
            s_g[l] = w.mul_add(vg[l], s_g[l]);
            s_b[l] = w.mul_add(vb[l], s_b[l]);
            if DEPTH {
                s_z[l] = w.mul_add(vz[l], s_z[l]);
            }
            if valid {
                t[l] = t_before;
                q[l] = w.mul_add(dot, q[l]);
            }
        }
    }
    // Passing the lane sums through black_box keeps LLVM from splitting them into 112
    // scalars for the reduction below (and re-packing them on every row).
    let acc = std::hint::black_box(acc);
    let [s_ve, s_vedy, s_vedy2, s_r, s_g, s_b, s_z] = &acc;
    let mut rows = [[0.0f32; TILE]; 10];
    for l in 0..W {
        let dx = pxw[l] - mx;
        let i = off + l;
        rows[0][i] = s_ve[l];
        rows[1][i] = s_ve[l] * dx;
        rows[2][i] = s_vedy[l];
        rows[3][i] = s_ve[l] * dx * dx;
        rows[4][i] = s_vedy[l] * dx;
        rows[5][i] = s_vedy2[l];
        rows[6][i] = s_r[l];
        rows[7][i] = s_g[l];
        rows[8][i] = s_b[l];
        rows[9][i] = s_z[l];
    }
    rows
}

/// [`lane_sums_avx512`] where `AVX512`, else [`lane_sums`].
#[inline(always)]
fn sums<const AVX512: bool>(v: &[[f32; TILE]; 10]) -> [f32; 10] {
    #[cfg(target_arch = "x86_64")]
    if AVX512 {
        // SAFETY: `AVX512` is set only in backward_tile's AVX-512 version.
        return unsafe { lane_sums_avx512(v) };
    }
    lane_sums(v)
}

/// One level of a pairwise lane-sum tree over two rows: every group of 2W lanes of `a`
/// and of `b` is halved (lane k plus lane k + W), and the halves interleave, a's then b's.
/// Portable code on fixed lane positions (LLVM turns it into shuffles, if not the best).
#[inline(always)]
fn fold<const W: usize>(a: &[f32; TILE], b: &[f32; TILE]) -> [f32; TILE] {
    std::array::from_fn(|i| {
        let (j, k) = (i / (2 * W), i % (2 * W));
        let src = if k < W { a } else { b };
        let base = 2 * W * j + k % W;
        src[base] + src[base + W]
    })
}

/// The lane sums of ten rows, each by the fixed tree (l, l + 8), (l, l + 4), (l, l + 2),
/// (l, l + 1) — deterministic — but all rows at once: eleven shuffle-and-adds instead of
/// ten separate horizontal sums.
#[inline(always)]
fn lane_sums(v: &[[f32; TILE]; 10]) -> [f32; 10] {
    let z = [0.0; TILE];
    let l1: [[f32; TILE]; 5] = std::array::from_fn(|p| fold::<8>(&v[2 * p], &v[2 * p + 1]));
    let l2 = [
        fold::<4>(&l1[0], &l1[1]),
        fold::<4>(&l1[2], &l1[3]),
        fold::<4>(&l1[4], &z),
    ];
    let l3 = [fold::<2>(&l2[0], &l2[1]), fold::<2>(&l2[2], &z)];
    let s = fold::<1>(&l3[0], &l3[1]);
    // Where each row's sum ends up (follow the interleaving through the four levels).
    [0, 8, 4, 12, 2, 10, 6, 14, 1, 9].map(|l| s[l])
}

/// [`lane_sums`] in AVX-512 shuffles (LLVM does not find them for the portable code):
/// the same tree, so bit-identical results. Each level halves the lane groups of two
/// rows with one shuffle pair and an add: 128-bit lanes (`shuffle_f32x4`) for the first
/// two levels, within 128-bit lanes (`shuffle_ps`) for the last two.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn lane_sums_avx512(v: &[[f32; TILE]; 10]) -> [f32; 10] {
    use std::arch::x86_64::*;
    // SAFETY: `__m512` is 16 f32 lanes in memory order, the layout of `[f32; 16]`.
    let x: [__m512; 10] = unsafe { std::mem::transmute(*v) };
    let z = _mm512_setzero_ps();
    let mut l1 = [z; 5];
    for p in 0..5 {
        let (a, b) = (x[2 * p], x[2 * p + 1]);
        // [a₀₋₇ + a₈₋₁₅ | b₀₋₇ + b₈₋₁₅]
        l1[p] = _mm512_add_ps(
            _mm512_shuffle_f32x4::<0x44>(a, b),
            _mm512_shuffle_f32x4::<0xEE>(a, b),
        );
    }
    let fold4 = |a, b| {
        _mm512_add_ps(
            _mm512_shuffle_f32x4::<0x88>(a, b),
            _mm512_shuffle_f32x4::<0xDD>(a, b),
        )
    };
    // 128-bit lane k of these holds row 4·i + k's four partial sums (rows 10, 11 are 0).
    let l2 = [fold4(l1[0], l1[1]), fold4(l1[2], l1[3]), fold4(l1[4], z)];
    let l3 = [
        _mm512_add_ps(
            _mm512_shuffle_ps::<0x44>(l2[0], l2[1]),
            _mm512_shuffle_ps::<0xEE>(l2[0], l2[1]),
        ),
        _mm512_add_ps(
            _mm512_shuffle_ps::<0x44>(l2[2], z),
            _mm512_shuffle_ps::<0xEE>(l2[2], z),
        ),
    ];
    let s = _mm512_add_ps(
        _mm512_shuffle_ps::<0x88>(l3[0], l3[1]),
        _mm512_shuffle_ps::<0xDD>(l3[0], l3[1]),
    );
    // SAFETY: as above.
    let s: [f32; TILE] = unsafe { std::mem::transmute(s) };
    [0, 4, 8, 12, 1, 5, 9, 13, 2, 6].map(|l| s[l])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_sums_match_a_pairwise_sum_of_each_row() {
        let mut rng = smalpets_core::rng::seeded(3);
        use smalpets_core::rng::Rng;
        let v: [[f32; TILE]; 10] =
            std::array::from_fn(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0f32)));
        let pairwise = |a: &[f32; TILE]| {
            let b: [f32; 8] = std::array::from_fn(|i| a[i] + a[i + 8]);
            let c: [f32; 4] = std::array::from_fn(|i| b[i] + b[i + 4]);
            (c[0] + c[2]) + (c[1] + c[3])
        };
        assert_eq!(lane_sums(&v), v.map(|r| pairwise(&r)));
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            assert_eq!(unsafe { lane_sums_avx512(&v) }, lane_sums(&v));
        }
    }

    /// The 4- and 8-lane windows draw and differentiate exactly what the whole row does
    /// (the AVX2 path; an AVX-512 machine would not run them otherwise): splats of a
    /// random scene of small Gaussians through the real projector, composited over one
    /// tile and stepped back both ways. Any column the projector's bound left out of a
    /// window but the whole row drew would show as a difference.
    #[test]
    fn narrow_windows_match_the_whole_row() {
        use crate::RenderOptions;
        use crate::project::{View, project_one};
        use crate::rasterize::{Span, composite_list, span};
        use glam::Vec3;
        use smalpets_core::camera::{Camera, Intrinsics};
        use smalpets_core::rng::{Rng, normal};

        let cam = Camera::look_at(
            Intrinsics::from_fov_y(50f32.to_radians(), 48, 48),
            Vec3::new(0.0, -3.0, 0.0),
            Vec3::ZERO,
            Vec3::Z,
        );
        let view = View::new(&cam);
        let mut rng = smalpets_core::rng::seeded(11);
        let mut g = smalpets_splat::Gaussians::new(0);
        for _ in 0..900 {
            let mean: [f32; 3] = std::array::from_fn(|_| rng.random_range(-0.8..0.8));
            let size = rng.random_range(0.004f32..0.12).ln();
            let log_scale: [f32; 3] = std::array::from_fn(|_| size + rng.random_range(-0.4..0.4));
            let quat: [f32; 4] = std::array::from_fn(|_| normal(&mut rng));
            let sh: [f32; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.5));
            g.push(mean, log_scale, quat, rng.random_range(-2.0..4.0), &sh);
        }
        let opts = RenderOptions::default();
        // The tile of pixels 16..32 × 16..32 (tile 1, 1), where the scene is centred.
        let (x0, y0) = (16, 16);
        let mut list: Vec<Splat2d> = (0..g.len())
            .filter_map(|i| {
                let (s, r, _) = project_one(&g, i, &view, &opts, 0);
                (r[0] <= 1 && 1 < r[1] && r[2] <= 1 && 1 < r[3]).then_some(s)
            })
            .collect();
        list.sort_by(|a, b| a.z.total_cmp(&b.z));
        let spans = list.iter().map(|s| span(s, x0, true));
        let (four, eight) = spans.fold((0, 0), |(f, e), s| match s {
            Span::Four(_) => (f + 1, e),
            Span::Eight(_) => (f, e + 1),
            Span::Row => (f, e),
        });
        assert!(
            four > 20 && eight > 20 && four + eight + 20 < list.len(),
            "spans: {four} of 4 lanes, {eight} of 8, {} in all",
            list.len()
        );

        let forward = |narrow| {
            let mut px = TilePixels::default();
            composite_list::<true>(&list, x0, y0, &mut px, narrow);
            px
        };
        let (full, win) = (forward(false), forward(true));
        // Whole tiles compared (`==` counts −0 and 0 equal); the arrays are too big to print.
        assert!(full.rgb == win.rgb, "colour differs");
        assert!(full.depth == win.depth, "depth differs");
        assert!(full.t == win.t, "transmittance differs");
        assert!(full.last == win.last, "last-drawn counts differ");
        assert!(
            full.t.iter().flatten().any(|&t| t < 0.5),
            "the tile is drawn"
        );

        let mut grads = TileGrads::default();
        for row in grads.v_rgb.iter_mut().chain([&mut grads.v_depth]) {
            *row = std::array::from_fn(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0)));
        }
        let backward = |narrow| {
            let (mut tg, mut out) = (grads, vec![[0.0; 10]; list.len()]);
            backward_list::<true, false>(&list, x0, y0, &full, &mut tg, &mut out, narrow);
            (out, tg.q)
        };
        let (full_grads, win_grads) = (backward(false), backward(true));
        assert!(full_grads == win_grads, "gradients differ");
        assert!(full_grads.0.iter().flatten().any(|&v| v != 0.0));
    }
}
