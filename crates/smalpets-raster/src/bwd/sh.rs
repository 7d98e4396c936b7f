//! Gradient of the SH colour: w.r.t. every coefficient and w.r.t. the view direction.

use crate::sh::{basis, basis_grad};

/// Given `v_colour` on the pre-clamp colour of one Gaussian, writes `∂L/∂sh` into `v_sh`
/// (that Gaussian's block, first `(degree+1)²` coefficients) and returns `∂L/∂dir`
/// (for the unnormalised basis polynomials; zero at degree 0).
#[inline(always)]
pub(crate) fn colour_vjp(
    degree: usize,
    sh: &[f32],
    dir: [f32; 3],
    v_colour: [f32; 3],
    v_sh: &mut [f32],
) -> [f32; 3] {
    let b = basis(degree, dir);
    let n = (degree + 1) * (degree + 1);
    for k in 0..n {
        for c in 0..3 {
            v_sh[3 * k + c] = b[k] * v_colour[c];
        }
    }
    if degree == 0 {
        return [0.0; 3];
    }
    let g = basis_grad(degree, dir);
    let mut v_dir = [0.0f32; 3];
    for k in 1..n {
        let w: f32 = (0..3).map(|c| v_colour[c] * sh[3 * k + c]).sum();
        for a in 0..3 {
            v_dir[a] += w * g[k][a];
        }
    }
    v_dir
}
