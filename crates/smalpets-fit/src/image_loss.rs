//! Image-space losses and metrics, forward and backward.
//!
//! Images are `h × w × c` row-major f32 slices (channels interleaved), the layout the
//! rasterizer writes. SSIM follows 3DGS exactly: an 11×11 Gaussian window with σ = 1.5
//! applied per channel with zero padding (a "same" convolution), C1 = 0.01², C2 = 0.03²,
//! and the mean of the SSIM map over pixels and channels. The window is separable, so
//! every convolution is two 1-D passes, and the backward pass reuses the same passes:
//! a zero-padded convolution with a symmetric kernel is its own transpose.

use rayon::prelude::*;

/// Window radius and width of the SSIM Gaussian (11 taps).
const RADIUS: usize = 5;
const SIGMA: f32 = 1.5;
const C1: f32 = 0.01 * 0.01;
const C2: f32 = 0.03 * 0.03;

/// The normalised 11-tap Gaussian of SSIM.
fn window() -> [f32; 2 * RADIUS + 1] {
    let mut k = [0.0; 2 * RADIUS + 1];
    for (i, v) in k.iter_mut().enumerate() {
        let d = i as f32 - RADIUS as f32;
        *v = (-(d * d) / (2.0 * SIGMA * SIGMA)).exp();
    }
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    k
}

/// Shape of an image buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageShape {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
}

impl ImageShape {
    pub fn len(&self) -> usize {
        self.width * self.height * self.channels
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Rows per parallel task of the blur: a 128-px row is a few thousand multiply-adds.
const BLUR_ROWS: usize = 8;

/// Zero-padded separable Gaussian blur of every channel, `src` → `dst`, using `tmp`.
/// Rows are blurred in parallel; each output value sums its taps in the same order
/// whatever the threading, so the result does not depend on it.
fn blur(shape: ImageShape, src: &[f32], tmp: &mut [f32], dst: &mut [f32]) {
    let k = window();
    let (w, h, c) = (shape.width, shape.height, shape.channels);
    let r = RADIUS as isize;
    let row_len = w * c;
    // Horizontal pass. Away from the borders every tap of an output is the row shifted
    // by a whole pixel, so the interior is 11 shifted multiply-adds over the flat row
    // (vectorised); the 2 × RADIUS border pixels sum their in-image taps one by one.
    let (inner, border) = if w >= 2 * RADIUS {
        (RADIUS..w - RADIUS, (0..RADIUS).chain(w - RADIUS..w))
    } else {
        (0..0, (0..w).chain(0..0))
    };
    let interior = inner.start * c..inner.end * c;
    tmp[..h * row_len]
        .par_chunks_mut(row_len)
        .zip(src[..h * row_len].par_chunks(row_len))
        .with_min_len(BLUR_ROWS)
        .for_each(|(out, row)| {
            if !inner.is_empty() {
                let mid = &mut out[interior.clone()];
                mid.iter_mut().for_each(|v| *v = 0.0);
                for (t, &kt) in k.iter().enumerate() {
                    for (o, v) in mid.iter_mut().zip(&row[t * c..]) {
                        *o += kt * v;
                    }
                }
            }
            for x in border.clone() {
                let lo = (x as isize - r).max(0) as usize;
                let hi = (x as isize + r).min(w as isize - 1) as usize;
                for ch in 0..c {
                    let mut acc = 0.0;
                    for xx in lo..=hi {
                        acc += k[(xx as isize - x as isize + r) as usize] * row[xx * c + ch];
                    }
                    out[x * c + ch] = acc;
                }
            }
        });
    // Vertical pass.
    let tmp = &*tmp;
    dst[..h * row_len]
        .par_chunks_mut(row_len)
        .enumerate()
        .with_min_len(BLUR_ROWS)
        .for_each(|(y, out)| {
            let lo = (y as isize - r).max(0) as usize;
            let hi = (y as isize + r).min(h as isize - 1) as usize;
            out.iter_mut().for_each(|v| *v = 0.0);
            for yy in lo..=hi {
                let kv = k[(yy as isize - y as isize + r) as usize];
                let row = &tmp[yy * row_len..(yy + 1) * row_len];
                for (o, v) in out.iter_mut().zip(row) {
                    *o += kv * v;
                }
            }
        });
}

/// Reusable buffers for SSIM so a training loop allocates once.
#[derive(Debug, Default)]
pub struct SsimScratch {
    bufs: [Vec<f32>; 8],
}

impl SsimScratch {
    fn ensure(&mut self, n: usize) {
        for b in &mut self.bufs {
            b.resize(n, 0.0);
        }
    }
}

/// Mean SSIM of `x` against `y`; when `grad` is given, also writes ∂SSIM/∂x into it.
pub fn ssim(
    shape: ImageShape,
    x: &[f32],
    y: &[f32],
    grad: Option<&mut [f32]>,
    scratch: &mut SsimScratch,
) -> f32 {
    let n = shape.len();
    assert!(
        x.len() == n && y.len() == n,
        "image sizes disagree with shape"
    );
    scratch.ensure(n);
    let [mx, my, exx, eyy, exy, tmp, prod, _] = &mut scratch.bufs;
    blur(shape, x, tmp, mx);
    blur(shape, y, tmp, my);
    for i in 0..n {
        prod[i] = x[i] * x[i];
    }
    blur(shape, prod, tmp, exx);
    for i in 0..n {
        prod[i] = y[i] * y[i];
    }
    blur(shape, prod, tmp, eyy);
    for i in 0..n {
        prod[i] = x[i] * y[i];
    }
    blur(shape, prod, tmp, exy);

    let mut total = 0.0f64;
    let want_grad = grad.is_some();
    // Reuse exx/eyy/exy as holders of ∂m/∂μx, ∂m/∂E[x²], ∂m/∂E[xy] once read.
    for i in 0..n {
        let (ux, uy) = (mx[i], my[i]);
        let sxx = exx[i] - ux * ux;
        let syy = eyy[i] - uy * uy;
        let sxy = exy[i] - ux * uy;
        let n1 = 2.0 * ux * uy + C1;
        let n2 = 2.0 * sxy + C2;
        let d1 = ux * ux + uy * uy + C1;
        let d2 = sxx + syy + C2;
        let m = n1 * n2 / (d1 * d2);
        total += m as f64;
        if want_grad {
            let f_ux = 2.0 * uy * n2 / (d1 * d2) - m * 2.0 * ux / d1;
            let f_sxx = -m / d2;
            let f_sxy = 2.0 * n1 / (d1 * d2);
            // Total derivative w.r.t. the blurred moments μx, E[x²], E[xy].
            mx[i] = f_ux - 2.0 * ux * f_sxx - uy * f_sxy;
            exx[i] = f_sxx;
            exy[i] = f_sxy;
        }
    }
    let inv_n = 1.0 / n as f32;
    if let Some(g) = grad {
        // Backward through the blurs (self-adjoint), then through x², x·y.
        blur(shape, mx, tmp, prod);
        g.copy_from_slice(prod);
        blur(shape, exx, tmp, prod);
        for i in 0..n {
            g[i] += 2.0 * x[i] * prod[i];
        }
        blur(shape, exy, tmp, prod);
        for i in 0..n {
            g[i] = (g[i] + y[i] * prod[i]) * inv_n;
        }
    }
    (total / n as f64) as f32
}

/// Mean absolute error; with `grad`, writes ∂L1/∂x (sign / n; 0 where equal).
pub fn l1(x: &[f32], y: &[f32], grad: Option<&mut [f32]>) -> f32 {
    let n = x.len() as f32;
    let mut total = 0.0f64;
    match grad {
        Some(g) => {
            for i in 0..x.len() {
                let d = x[i] - y[i];
                total += d.abs() as f64;
                g[i] = if d > 0.0 {
                    1.0 / n
                } else if d < 0.0 {
                    -1.0 / n
                } else {
                    0.0
                };
            }
        }
        None => {
            for i in 0..x.len() {
                total += (x[i] - y[i]).abs() as f64;
            }
        }
    }
    (total / n as f64) as f32
}

/// L_rgb = (1−λ)·L1 + λ·(1−SSIM) of paper eq. (1); with `grad`, writes ∂L/∂x.
pub fn photometric(
    shape: ImageShape,
    x: &[f32],
    y: &[f32],
    lambda_dssim: f32,
    grad: Option<&mut [f32]>,
    scratch: &mut SsimScratch,
) -> f32 {
    match grad {
        Some(g) => {
            let l = l1(x, y, Some(g));
            let mut gs = std::mem::take(&mut scratch.bufs[7]);
            gs.resize(x.len(), 0.0);
            let s = ssim(shape, x, y, Some(&mut gs), scratch);
            for (gi, si) in g.iter_mut().zip(&gs) {
                *gi = (1.0 - lambda_dssim) * *gi - lambda_dssim * si;
            }
            scratch.bufs[7] = gs;
            (1.0 - lambda_dssim) * l + lambda_dssim * (1.0 - s)
        }
        None => {
            let l = l1(x, y, None);
            let s = ssim(shape, x, y, None, scratch);
            (1.0 - lambda_dssim) * l + lambda_dssim * (1.0 - s)
        }
    }
}

/// Peak signal-to-noise ratio in dB for values in [0, 1].
pub fn psnr(x: &[f32], y: &[f32]) -> f32 {
    let mse: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| ((a - b) as f64).powi(2))
        .sum::<f64>()
        / x.len() as f64;
    (10.0 * (1.0 / mse.max(1e-20)).log10()) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::rng::{Rng, seeded};

    fn random_pair(shape: ImageShape, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut r = seeded(seed);
        let y: Vec<f32> = (0..shape.len()).map(|_| r.random::<f32>()).collect();
        let x: Vec<f32> = y
            .iter()
            .map(|v| (v + 0.3 * (r.random::<f32>() - 0.5)).clamp(0.0, 1.0))
            .collect();
        (x, y)
    }

    #[test]
    fn ssim_of_identical_images_is_one() {
        let shape = ImageShape {
            width: 20,
            height: 13,
            channels: 3,
        };
        let (_, y) = random_pair(shape, 1);
        let s = ssim(shape, &y, &y, None, &mut SsimScratch::default());
        assert!((s - 1.0).abs() < 1e-5, "{s}");
    }

    #[test]
    fn ssim_and_photometric_gradients_match_finite_differences() {
        // A small odd-sized image so the zero-padded borders matter for most pixels.
        let shape = ImageShape {
            width: 9,
            height: 7,
            channels: 2,
        };
        let (x, y) = random_pair(shape, 2);
        let mut scratch = SsimScratch::default();
        let mut g = vec![0.0; shape.len()];
        ssim(shape, &x, &y, Some(&mut g), &mut scratch);
        let mut gp = vec![0.0; shape.len()];
        photometric(shape, &x, &y, 0.2, Some(&mut gp), &mut scratch);
        // SSIM is smooth, so a wide step (h = 1e-2) keeps f32 round-off far below the
        // O(h²) truncation error. L1 has a kink at x = y: only entries at least 2h away
        // from a tie are compared for the combined loss.
        let h = 1e-2;
        let scale = g.iter().map(|v| v.abs()).fold(0.0, f32::max);
        let scale_p = gp.iter().map(|v| v.abs()).fold(0.0, f32::max);
        let (mut max_rel, mut compared) = (0.0f32, 0);
        for i in 0..shape.len() {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[i] += h;
            xm[i] -= h;
            let fd = (ssim(shape, &xp, &y, None, &mut scratch)
                - ssim(shape, &xm, &y, None, &mut scratch))
                / (2.0 * h);
            max_rel = max_rel.max((fd - g[i]).abs() / scale);
            if (x[i] - y[i]).abs() > 2.0 * h {
                let fdp = (photometric(shape, &xp, &y, 0.2, None, &mut scratch)
                    - photometric(shape, &xm, &y, 0.2, None, &mut scratch))
                    / (2.0 * h);
                max_rel = max_rel.max((fdp - gp[i]).abs() / scale_p);
                compared += 1;
            }
        }
        assert!(
            compared > shape.len() / 2,
            "too few entries away from L1 ties"
        );
        assert!(max_rel < 1e-3, "max relative gradient error {max_rel}");
    }

    #[test]
    fn blur_is_the_zero_padded_2d_convolution_at_every_width() {
        // Narrower than the window, exactly two radii, and wide: the interior and the
        // border paths of the horizontal pass.
        let k = window();
        for (width, height, channels) in [(3, 4, 1), (10, 6, 3), (11, 12, 2), (37, 9, 3)] {
            let shape = ImageShape {
                width,
                height,
                channels,
            };
            let (src, _) = random_pair(shape, width as u64);
            let (mut tmp, mut dst) = (vec![0.0; shape.len()], vec![0.0; shape.len()]);
            blur(shape, &src, &mut tmp, &mut dst);
            let r = RADIUS as isize;
            for y in 0..height as isize {
                for x in 0..width as isize {
                    for ch in 0..channels {
                        let mut want = 0.0f64;
                        for dy in -r..=r {
                            for dx in -r..=r {
                                let (xx, yy) = (x + dx, y + dy);
                                if xx < 0 || yy < 0 || xx >= width as isize || yy >= height as isize
                                {
                                    continue;
                                }
                                let v = src[(yy as usize * width + xx as usize) * channels + ch];
                                want += (k[(dx + r) as usize] * k[(dy + r) as usize] * v) as f64;
                            }
                        }
                        let got = dst[(y as usize * width + x as usize) * channels + ch];
                        assert!(
                            (got as f64 - want).abs() < 1e-5,
                            "{width}x{height}x{channels} at ({x}, {y}, {ch}): {got} vs {want}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn psnr_of_known_error() {
        let x = vec![0.5; 100];
        let y = vec![0.6; 100];
        assert!((psnr(&x, &y) - 20.0).abs() < 1e-3);
    }
}
