//! Forward compositing of one 16×16 tile.
//!
//! **Parallel decomposition:** one rayon task per tile, one front-to-back pass over the
//! tile's depth-sorted list, all pixel state in stack arrays, no allocation.
//! **Vectorisation:** pixels are processed as rows of 16 lanes (`[f32; 16]`) with
//! branch-free per-lane selects, so LLVM emits one AVX-512 or two AVX2 registers per
//! row; [`forward_tile`] is compiled for AVX-512, AVX2+FMA and baseline x86-64 and picks
//! at run time (`multiversion`). Only the rows inside a Gaussian's support are visited,
//! and, below AVX-512, of a splat at most 4 or 8 pixels wide only a 4- or 8-lane window
//! of them ([`span`]).
//! **Rules (3DGS):** α = min(0.99, 2^e) where `e ≥ emin` (see `project`), a Gaussian
//! that would take T below 1e-4 is not drawn and ends the pixel; T_final goes to the
//! background. A finished pixel keeps −T in its `t` lane, so "finished" costs no extra
//! state; the tile stops once every lane is finished.
//! **Saved state:** T_final and the count of list entries up to the last drawn one per
//! pixel, from which the backward pass recomputes everything else.

use crate::fast_exp;
use crate::project::Splat2d;
use multiversion::multiversion;
use multiversion::target::match_target;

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
fn finished<const W: usize>(t: &[f32; W]) -> bool {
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

/// Which lanes of a tile row a splat is drawn on: a 4- or 8-lane window from the given
/// lane (one SSE or one AVX2 register), or the whole row.
pub(crate) enum Span {
    Four(usize),
    Eight(usize),
    Row,
}

/// The narrowest window that holds a splat's support columns in a tile whose first pixel
/// column is `x0`; the lanes left out would not draw. At the fit's working sizes most
/// splats span a few pixels, so on AVX2 (two registers per 16-lane row) this halves or
/// quarters the pixel work. `narrow` is false where a row is one register (AVX-512):
/// there a window saves nothing and the extra kernels cost time.
#[inline(always)]
pub(crate) fn span(s: &Splat2d, x0: u32, narrow: bool) -> Span {
    let lo = (i32::from(s.x0) - x0 as i32).max(0);
    let hi = (i32::from(s.x1) - x0 as i32).min(TILE as i32 - 1);
    let at = |w: usize| lo.min((TILE - w) as i32) as usize;
    match hi - lo {
        _ if !narrow => Span::Row,
        d if d < 4 => Span::Four(at(4)),
        d if d < 8 => Span::Eight(at(8)),
        _ => Span::Row,
    }
}

/// The `W` lanes from `off` of a tile row.
#[inline(always)]
pub(crate) fn lanes<const W: usize, T>(row: &[T; TILE], off: usize) -> &[T; W] {
    row[off..off + W].try_into().expect("window inside the row")
}

/// [`lanes`], mutable.
#[inline(always)]
pub(crate) fn lanes_mut<const W: usize, T>(row: &mut [T; TILE], off: usize) -> &mut [T; W] {
    (&mut row[off..off + W])
        .try_into()
        .expect("window inside the row")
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
    let narrow = match_target! { "x86_64+avx512f" => false, _ => true };
    composite_list::<SAVE>(list, x0, y0, out, narrow);
}

/// [`forward_tile`]'s body, with or without the narrow windows of [`span`].
#[inline(always)]
pub(crate) fn composite_list<const SAVE: bool>(
    list: &[Splat2d],
    x0: u32,
    y0: u32,
    out: &mut TilePixels,
    narrow: bool,
) {
    *out = TilePixels::default();
    let px = lane_x(x0);
    for (k, s) in list.iter().enumerate() {
        let count = k as u32 + 1;
        match span(s, x0, narrow) {
            Span::Four(off) => composite::<4, SAVE>(s, count, off, y0, &px, out),
            Span::Eight(off) => composite::<8, SAVE>(s, count, off, y0, &px, out),
            Span::Row => composite::<TILE, SAVE>(s, count, 0, y0, &px, out),
        }
        if k % 16 == 15 && out.t.iter().all(finished) {
            break;
        }
    }
    for t in out.t.iter_mut().flatten() {
        *t = t.abs();
    }
}

/// Draws splat `s` (list entry `count − 1`) on the `W` lanes from `off` of its rows.
#[inline(always)]
fn composite<const W: usize, const SAVE: bool>(
    s: &Splat2d,
    count: u32,
    off: usize,
    y0: u32,
    px: &[f32; TILE],
    out: &mut TilePixels,
) {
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
    let px: &[f32; W] = lanes(px, off);
    for row in splat_rows(s, y0) {
        let t: &mut [f32; W] = lanes_mut(&mut out.t[row], off);
        if finished(t) {
            continue;
        }
        let dy = (y0 + row as u32) as f32 + 0.5 - my;
        let bq = nb * dy;
        let cq = nc * dy * dy + ln_o;
        let last: &mut [u32; W] = lanes_mut(&mut out.last[row], off);
        let [r, g, b] = &mut out.rgb;
        let (r, g, b, d) = (
            lanes_mut::<W, _>(&mut r[row], off),
            lanes_mut::<W, _>(&mut g[row], off),
            lanes_mut::<W, _>(&mut b[row], off),
            lanes_mut::<W, _>(&mut out.depth[row], off),
        );
        for l in 0..W {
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
}
