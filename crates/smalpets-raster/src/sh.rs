//! Real spherical harmonics up to degree 3, in the 3DGS convention:
//! `colour_c = Σ_k sh[k][c] · Y_k(dir) + 0.5`, clamped at 0, with `dir` the unit vector from
//! the camera centre to the Gaussian's mean in world space. Constants and basis order are
//! those of the reference 3DGS / gsplat code, so PLY files from other tools look the same.
//! The basis gradient lives here too ([`basis_grad`]); `bwd::sh` chains it.

use smalpets_splat::gaussians::SH_C0 as C0;

const C1: f32 = 0.488_602_5;
const C2: [f32; 5] = [
    1.092_548_4,
    -1.092_548_4,
    0.315_391_57,
    -1.092_548_4,
    0.546_274_2,
];
const C3: [f32; 7] = [
    -0.590_043_6,
    2.890_611_4,
    -0.457_045_8,
    0.373_176_33,
    -0.457_045_8,
    1.445_305_7,
    -0.590_043_6,
];

/// The SH basis values `Y_k(dir)` for k < (degree+1)²; entries past that are zero.
/// `dir` must be a unit vector.
#[inline(always)]
pub fn basis(degree: usize, dir: [f32; 3]) -> [f32; 16] {
    let [x, y, z] = dir;
    let mut b = [0.0f32; 16];
    b[0] = C0;
    if degree == 0 {
        return b;
    }
    b[1] = -C1 * y;
    b[2] = C1 * z;
    b[3] = -C1 * x;
    if degree == 1 {
        return b;
    }
    let (xx, yy, zz) = (x * x, y * y, z * z);
    b[4] = C2[0] * x * y;
    b[5] = C2[1] * y * z;
    b[6] = C2[2] * (2.0 * zz - xx - yy);
    b[7] = C2[3] * x * z;
    b[8] = C2[4] * (xx - yy);
    if degree == 2 {
        return b;
    }
    b[9] = C3[0] * y * (3.0 * xx - yy);
    b[10] = C3[1] * x * y * z;
    b[11] = C3[2] * y * (4.0 * zz - xx - yy);
    b[12] = C3[3] * z * (2.0 * zz - 3.0 * xx - 3.0 * yy);
    b[13] = C3[4] * x * (4.0 * zz - xx - yy);
    b[14] = C3[5] * z * (xx - yy);
    b[15] = C3[6] * x * (xx - 3.0 * yy);
    b
}

/// Partial derivatives `∂Y_k/∂(x, y, z)` of the basis polynomials (treating x, y, z as
/// independent; the caller chains through the normalisation of the direction).
#[inline(always)]
pub fn basis_grad(degree: usize, dir: [f32; 3]) -> [[f32; 3]; 16] {
    let [x, y, z] = dir;
    let mut g = [[0.0f32; 3]; 16];
    if degree == 0 {
        return g;
    }
    g[1] = [0.0, -C1, 0.0];
    g[2] = [0.0, 0.0, C1];
    g[3] = [-C1, 0.0, 0.0];
    if degree == 1 {
        return g;
    }
    let (xx, yy, zz) = (x * x, y * y, z * z);
    g[4] = [C2[0] * y, C2[0] * x, 0.0];
    g[5] = [0.0, C2[1] * z, C2[1] * y];
    g[6] = [-2.0 * C2[2] * x, -2.0 * C2[2] * y, 4.0 * C2[2] * z];
    g[7] = [C2[3] * z, 0.0, C2[3] * x];
    g[8] = [2.0 * C2[4] * x, -2.0 * C2[4] * y, 0.0];
    if degree == 2 {
        return g;
    }
    g[9] = [6.0 * C3[0] * x * y, 3.0 * C3[0] * (xx - yy), 0.0];
    g[10] = [C3[1] * y * z, C3[1] * x * z, C3[1] * x * y];
    g[11] = [
        -2.0 * C3[2] * x * y,
        C3[2] * (4.0 * zz - xx - 3.0 * yy),
        8.0 * C3[2] * y * z,
    ];
    g[12] = [
        -6.0 * C3[3] * x * z,
        -6.0 * C3[3] * y * z,
        C3[3] * (6.0 * zz - 3.0 * xx - 3.0 * yy),
    ];
    g[13] = [
        C3[4] * (4.0 * zz - 3.0 * xx - yy),
        -2.0 * C3[4] * x * y,
        8.0 * C3[4] * x * z,
    ];
    g[14] = [2.0 * C3[5] * x * z, -2.0 * C3[5] * y * z, C3[5] * (xx - yy)];
    g[15] = [3.0 * C3[6] * (xx - yy), -6.0 * C3[6] * x * y, 0.0];
    g
}

/// Colour of one Gaussian before the clamp: `Σ_k sh[3k + c]·Y_k + 0.5` over the first
/// `(degree+1)²` coefficients of its `sh` block.
#[inline(always)]
pub fn colour(degree: usize, sh: &[f32], dir: [f32; 3]) -> [f32; 3] {
    let b = basis(degree, dir);
    let mut rgb = [0.5f32; 3];
    for k in 0..(degree + 1) * (degree + 1) {
        for c in 0..3 {
            rgb[c] += sh[3 * k + c] * b[k];
        }
    }
    rgb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_matches_finite_differences() {
        let dir = [0.3f32, -0.5, 0.81];
        let g = basis_grad(3, dir);
        for axis in 0..3 {
            let h = 1e-3f32;
            let (mut p, mut m) = (dir, dir);
            p[axis] += h;
            m[axis] -= h;
            let (bp, bm) = (basis(3, p), basis(3, m));
            for k in 0..16 {
                let fd = (bp[k] - bm[k]) / (2.0 * h);
                assert!((fd - g[k][axis]).abs() < 2e-3, "k {k} axis {axis}");
            }
        }
    }

    #[test]
    fn dc_only_colour_is_c0_times_dc_plus_half() {
        let sh = [1.0, 0.0, -1.0];
        let c = colour(0, &sh, [0.0, 0.0, 1.0]);
        assert!((c[0] - (0.5 + C0)).abs() < 1e-7 && (c[2] - (0.5 - C0)).abs() < 1e-7);
    }
}
