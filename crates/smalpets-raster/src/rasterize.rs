//! Forward compositing of one 16×16 tile.
//!
//! **Parallel decomposition:** one rayon task per tile, one front-to-back pass over the
//! tile's depth-sorted list, all pixel state in stack arrays, no allocation.
//! **Vectorisation:** pixels are processed as rows of 16 lanes (`[f32; 16]`) with
//! branch-free per-lane selects, so LLVM emits one AVX-512 or two AVX2 registers per
//! row; [`forward_tile`] is compiled for AVX-512, AVX2+FMA and baseline x86-64 and picks
//! at run time (`multiversion`). Only the rows inside a Gaussian's support are visited.
//! **Rules (3DGS):** α = min(0.99, 2^e) where `e ≥ emin` (see `project`), a Gaussian
//! that would take T below 1e-4 is not drawn and ends the pixel; T_final goes to the
//! background. A finished pixel keeps −T in its `t` lane, so "finished" costs no extra
//! state; the tile stops once every lane is finished.
//! **Saved state:** T_final and the count of list entries up to the last drawn one per
//! pixel, from which the backward pass recomputes everything else.

use crate::fast_exp;
use crate::project::Splat2d;
use multiversion::multiversion;

/// Tile side in pixels.
pub(crate) const TILE: usize = 16;

/// A tile's worth of one per-pixel quantity, row-major.
pub(crate) type Rows<T> = [[T; TILE]; TILE];

/// What the forward pass leaves per tile.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TilePixels {
    pub rgb: [Rows<f32>; 3],
    /// Σ wᵢ zᵢ (not yet divided by alpha).
    pub depth: Rows<f32>,
    /// Final transmittance.
    pub t: Rows<f32>,
    /// Number of list entries up to and including the last one drawn.
    pub last: Rows<u32>,
}

impl Default for TilePixels {
    fn default() -> Self {
        Self {
            rgb: [[[0.0; TILE]; TILE]; 3],
            depth: [[0.0; TILE]; TILE],
            t: [[1.0; TILE]; TILE],
            last: [[0; TILE]; TILE],
        }
    }
}

/// Transmittance below which a pixel is finished.
pub(crate) const T_MIN: f32 = 1e-4;
/// Opacity clamp.
pub(crate) const ALPHA_MAX: f32 = 0.99;

/// Whether every lane of a row is finished (holds −T), as one vector compare: the
/// short-circuit `all` compiles to a chain of scalar compares and branches.
#[inline(always)]
fn finished(t: &[f32; TILE]) -> bool {
    t.iter().fold(true, |all, &t| all & (t < 0.0))
}

/// Pixel-centre x offsets of a tile row starting at pixel column `x0`.
#[inline(always)]
pub(crate) fn lane_x(x0: u32) -> [f32; TILE] {
    std::array::from_fn(|l| (x0 + l as u32) as f32 + 0.5)
}

/// The rows of tile-local indices a splat's support covers in a tile whose first pixel
/// row is `y0`.
#[inline(always)]
pub(crate) fn splat_rows(s: &Splat2d, y0: u32) -> std::ops::Range<usize> {
    let r0 = (i32::from(s.y0) - y0 as i32).max(0) as usize;
    let r1 = (i32::from(s.y1) - y0 as i32 + 1).clamp(0, TILE as i32) as usize;
    r0..r1.max(r0)
}

/// Composites `list` (depth-sorted) over the tile whose top-left pixel is (x0, y0);
/// `SAVE` also records the per-pixel last-drawn count for the backward pass.
#[multiversion(targets(
    "x86_64+avx512f+avx512bw+avx512cd+avx512dq+avx512vl+avx2+fma+bmi1+bmi2+lzcnt+popcnt",
    "x86_64+avx2+fma+bmi1+bmi2+lzcnt+popcnt",
))]
pub(crate) fn forward_tile<const SAVE: bool>(
    list: &[Splat2d],
    x0: u32,
    y0: u32,
    out: &mut TilePixels,
) {
    *out = TilePixels::default();
    let px = lane_x(x0);
    for (k, s) in list.iter().enumerate() {
        let count = k as u32 + 1;
        // Locals, so the row loop keeps them in registers instead of reloading the splat.
        let Splat2d {
            mx,
            my,
            na,
            nb,
            nc,
            ln_o,
            emin,
            rgb: [cr, cg, cb],
            z,
            ..
        } = *s;
        for row in splat_rows(s, y0) {
            let t = &mut out.t[row];
            if finished(t) {
                continue;
            }
            let dy = (y0 + row as u32) as f32 + 0.5 - my;
            let bq = nb * dy;
            let cq = nc * dy * dy + ln_o;
            let last = &mut out.last[row];
            let [r, g, b] = &mut out.rgb;
            let (r, g, b, d) = (&mut r[row], &mut g[row], &mut b[row], &mut out.depth[row]);
            for l in 0..TILE {
                let dx = px[l] - mx;
                let e = na.mul_add(dx, bq).mul_add(dx, cq);
                let alpha = fast_exp::exp2(e).min(ALPHA_MAX);
                let tt = t[l];
                let test = tt * (1.0 - alpha);
                let inside = e >= emin;
                // A finished lane has tt < 0, so `test` < 0 and it never draws again.
                let draw = inside & (test >= T_MIN);
                let finish = inside & (tt > 0.0) & (test < T_MIN);
                let w = if draw { alpha * tt } else { 0.0 };
                r[l] = w.mul_add(cr, r[l]);
                g[l] = w.mul_add(cg, g[l]);
                b[l] = w.mul_add(cb, b[l]);
                d[l] = w.mul_add(z, d[l]);
                t[l] = if draw {
                    test
                } else if finish {
                    -tt
                } else {
                    tt
                };
                if SAVE && draw {
                    last[l] = count;
                }
            }
        }
        if k % 16 == 15 && out.t.iter().all(finished) {
            break;
        }
    }
    for t in out.t.iter_mut().flatten() {
        *t = t.abs();
    }
}
