//! Tiny row-major 3×3 helpers for the per-Gaussian projection and its backward.
//!
//! Row-major `[[f32; 3]; 3]` keeps the hand-derived gradients readable next to the
//! formulas (`m[i][j]` is row i, column j), unlike glam's column-major matrices.

/// A row-major 3×3 matrix.
pub type M3 = [[f32; 3]; 3];

#[inline]
pub fn mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

#[inline]
pub fn transpose(a: &M3) -> M3 {
    let mut t = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = a[j][i];
        }
    }
    t
}

/// `a · bᵀ`.
#[inline]
pub fn mul_t(a: &M3, b: &M3) -> M3 {
    mul(a, &transpose(b))
}

#[inline]
pub fn mat_vec(a: &M3, v: [f32; 3]) -> [f32; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// `aᵀ · v`.
#[inline]
pub fn mat_t_vec(a: &M3, v: [f32; 3]) -> [f32; 3] {
    mat_vec(&transpose(a), v)
}

/// Rotation matrix of a unit quaternion (w, x, y, z).
#[inline]
pub fn quat_to_rot([w, x, y, z]: [f32; 4]) -> M3 {
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Vector-Jacobian product of [`quat_to_rot`]: `∂L/∂q` from `∂L/∂R` (q unit, w x y z).
#[inline]
pub fn quat_to_rot_vjp([w, x, y, z]: [f32; 4], v: &M3) -> [f32; 4] {
    [
        2.0 * (-z * v[0][1] + y * v[0][2] + z * v[1][0] - x * v[1][2] - y * v[2][0] + x * v[2][1]),
        2.0 * (y * v[0][1] + z * v[0][2] + y * v[1][0] - 2.0 * x * v[1][1] - w * v[1][2]
            + z * v[2][0]
            + w * v[2][1]
            - 2.0 * x * v[2][2]),
        2.0 * (-2.0 * y * v[0][0] + x * v[0][1] + w * v[0][2] + x * v[1][0] + z * v[1][2]
            - w * v[2][0]
            + z * v[2][1]
            - 2.0 * y * v[2][2]),
        2.0 * (-2.0 * z * v[0][0] - w * v[0][1] + x * v[0][2] + w * v[1][0] - 2.0 * z * v[1][1]
            + y * v[1][2]
            + x * v[2][0]
            + y * v[2][1]),
    ]
}

/// Gradient through `u = v / |v|`: `∂L/∂v` from `∂L/∂u`, given `u` and `|v|`.
#[inline]
pub fn normalize_vjp<const K: usize>(u: [f32; K], norm: f32, v_u: [f32; K]) -> [f32; K] {
    let dot: f32 = (0..K).map(|i| u[i] * v_u[i]).sum();
    std::array::from_fn(|i| (v_u[i] - u[i] * dot) / norm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quat_vjp_matches_finite_differences() {
        let q = [0.5f32, -0.3, 0.7, 0.2];
        let v: M3 = [[0.3, -1.0, 0.2], [0.5, 0.1, -0.7], [0.9, 0.4, -0.2]];
        let loss = |q: [f32; 4]| -> f32 {
            let r = quat_to_rot(q);
            (0..3)
                .flat_map(|i| (0..3).map(move |j| (i, j)))
                .map(|(i, j)| r[i][j] * v[i][j])
                .sum()
        };
        let g = quat_to_rot_vjp(q, &v);
        for k in 0..4 {
            let (mut p, mut m) = (q, q);
            p[k] += 1e-3;
            m[k] -= 1e-3;
            let fd = (loss(p) - loss(m)) / 2e-3;
            assert!((fd - g[k]).abs() < 1e-3, "component {k}: {fd} vs {}", g[k]);
        }
    }
}
