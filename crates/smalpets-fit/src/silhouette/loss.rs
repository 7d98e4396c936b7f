//! The silhouette loss: 1 − soft IoU between the blurred rendered coverage and the
//! blurred mask, L = 1 − Σ a·m / Σ (a + m − a·m) with a = B·alpha, m = B·mask.
//!
//! Why blur: the rendered coverage only changes at the body's outline, so without blur
//! the loss sees a body that misses the mask by more than a pixel as flat. A Gaussian
//! blur of σ pixels spreads both outlines, so an outline σ-ish away from the mask's
//! still feels it; the schedule shrinks σ to sharpen the fit. Why IoU and not L2: it
//! does not depend on how much of the photo the animal fills.
//!
//! The blur is separable with a symmetric kernel and zero padding (not renormalised at
//! the border), so it is its own adjoint and its backward pass is the same blur.

/// Separable Gaussian blur of a `w × h` image with standard deviation `sigma` pixels
/// (a copy when σ < 0.25). Writes into `out`; `tmp` is scratch.
pub fn blur(src: &[f32], w: usize, h: usize, sigma: f32, tmp: &mut Vec<f32>, out: &mut Vec<f32>) {
    out.clear();
    if sigma < 0.25 {
        out.extend_from_slice(src);
        return;
    }
    let r = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-r..=r)
        .map(|d| (-0.5 * (d as f32 / sigma).powi(2)).exp())
        .collect();
    let sum: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / sum).collect();
    tmp.clear();
    tmp.resize(w * h, 0.0);
    out.resize(w * h, 0.0);
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        for x in 0..w {
            let mut acc = 0.0;
            for (k, &kv) in kernel.iter().enumerate() {
                let xx = x as isize + k as isize - r;
                if (0..w as isize).contains(&xx) {
                    acc += kv * row[xx as usize];
                }
            }
            tmp[y * w + x] = acc;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (k, &kv) in kernel.iter().enumerate() {
                let yy = y as isize + k as isize - r;
                if (0..h as isize).contains(&yy) {
                    acc += kv * tmp[yy as usize * w + x];
                }
            }
            out[y * w + x] = acc;
        }
    }
}

/// 1 − soft IoU of `pred` against `target` (both in [0, 1]); writes ∂L/∂pred into `grad`.
pub fn soft_iou_loss(pred: &[f32], target: &[f32], grad: &mut Vec<f32>) -> f32 {
    let (mut inter, mut union) = (0.0f64, 0.0f64);
    for (&a, &m) in pred.iter().zip(target) {
        inter += (a * m) as f64;
        union += (a + m - a * m) as f64;
    }
    grad.clear();
    if union <= 1e-12 {
        grad.resize(pred.len(), 0.0);
        return 1.0;
    }
    // ∂(I/U)/∂a = (m·U − I·(1 − m)) / U².
    let u2 = union * union;
    grad.extend(
        target
            .iter()
            .map(|&m| (-(m as f64 * union - inter * (1.0 - m as f64)) / u2) as f32),
    );
    (1.0 - inter / union) as f32
}

/// IoU of two coverage images thresholded at ½.
pub fn hard_iou(a: &[f32], b: &[f32]) -> f32 {
    let (mut i, mut u) = (0u32, 0u32);
    for (&x, &y) in a.iter().zip(b) {
        let (x, y) = (x >= 0.5, y >= 0.5);
        i += (x && y) as u32;
        u += (x || y) as u32;
    }
    if u == 0 { 0.0 } else { i as f32 / u as f32 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::rng::{Rng, seeded};

    #[test]
    fn blur_is_its_own_adjoint_and_keeps_mass_inside() {
        let (w, h) = (13, 9);
        let mut r = seeded(3);
        let x: Vec<f32> = (0..w * h).map(|_| r.random()).collect();
        let y: Vec<f32> = (0..w * h).map(|_| r.random()).collect();
        let (mut t, mut bx, mut by) = (Vec::new(), Vec::new(), Vec::new());
        blur(&x, w, h, 1.5, &mut t, &mut bx);
        blur(&y, w, h, 1.5, &mut t, &mut by);
        let lhs: f32 = bx.iter().zip(&y).map(|(a, b)| a * b).sum();
        let rhs: f32 = x.iter().zip(&by).map(|(a, b)| a * b).sum();
        assert!((lhs - rhs).abs() < 1e-4 * lhs.abs(), "{lhs} vs {rhs}");
        let mut dot = vec![0.0; w * h];
        dot[4 * w + 6] = 1.0;
        blur(&dot, w, h, 1.0, &mut t, &mut bx);
        assert!((bx.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn soft_iou_gradient_matches_finite_differences() {
        let mut r = seeded(5);
        let p: Vec<f32> = (0..40).map(|_| r.random()).collect();
        let m: Vec<f32> = (0..40).map(|_| r.random::<f32>().round()).collect();
        let mut g = Vec::new();
        let l = soft_iou_loss(&p, &m, &mut g);
        assert!(l > 0.0 && l < 1.0);
        let mut scratch = Vec::new();
        for i in [0, 7, 19, 33] {
            let h = 1e-3;
            let (mut pp, mut pm) = (p.clone(), p.clone());
            pp[i] += h;
            pm[i] -= h;
            let fd = (soft_iou_loss(&pp, &m, &mut scratch) - soft_iou_loss(&pm, &m, &mut scratch))
                / (2.0 * h);
            assert!((fd - g[i]).abs() < 1e-3, "pixel {i}: fd {fd} vs {}", g[i]);
        }
        assert_eq!(soft_iou_loss(&m, &m, &mut g), 0.0);
        assert_eq!(hard_iou(&m, &m), 1.0);
    }
}
