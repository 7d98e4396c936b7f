//! A colour that depends on the viewing direction, written into a Gaussian's SH: the
//! projection of the function onto the renderer's basis (`smalpets-raster::sh`), by
//! quadrature over evenly spread directions. What no diffusion edit can do here, SH can:
//! a rim that darkens where the surface turns away (toon's outline), a highlight where it
//! faces the camera (metal).

use glam::Vec3;
use smalpets_raster::sh::basis;
use smalpets_splat::gaussians::sh_coeffs;

/// Directions of the quadrature (a Fibonacci sphere).
const DIRECTIONS: usize = 600;

/// The quadrature's directions, spread evenly over the sphere.
pub fn directions() -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..DIRECTIONS)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / DIRECTIONS as f32;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f32;
            Vec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// The SH coefficients (`3 × (degree+1)²`, one coefficient's RGB together, as
/// `Gaussians::sh` holds them) whose colour best matches `colour(d)` for the viewing
/// direction `d` (camera to Gaussian), in the least-squares sense over the sphere.
pub fn project(degree: usize, dirs: &[Vec3], colour: impl Fn(Vec3) -> Vec3) -> Vec<f32> {
    let n = sh_coeffs(degree);
    let mut out = vec![0.0; 3 * n];
    let w = 4.0 * std::f32::consts::PI / dirs.len() as f32;
    for &d in dirs {
        let c = colour(d) - Vec3::splat(0.5);
        let b = basis(degree, d.to_array());
        for k in 0..n {
            for ch in 0..3 {
                out[3 * k + ch] += w * b[k] * c[ch];
            }
        }
    }
    out
}

/// The colour `sh` (as [`project`] writes it) gives seen along `d`, unclamped.
pub fn colour(degree: usize, sh: &[f32], d: Vec3) -> Vec3 {
    let b = basis(degree, d.to_array());
    let mut c = Vec3::splat(0.5);
    for k in 0..sh_coeffs(degree) {
        c += b[k] * Vec3::new(sh[3 * k], sh[3 * k + 1], sh[3 * k + 2]);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_projected_rim_is_bright_facing_and_dark_edge_on() {
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let dirs = directions();
        let base = Vec3::new(0.8, 0.5, 0.3);
        let rim = |d: Vec3| base * (-d.dot(n)).clamp(0.0, 1.0).powf(0.5);
        let sh = project(3, &dirs, rim);
        let facing = colour(3, &sh, -n);
        let edge = colour(3, &sh, n.any_orthonormal_vector());
        assert!((facing - base).length() < 0.15, "facing {facing}");
        assert!(edge.length() < 0.6 * base.length(), "edge-on {edge}");
        // A constant colour projects onto the DC term alone.
        let flat = project(3, &dirs, |_| base);
        assert!((colour(3, &flat, Vec3::X) - base).length() < 1e-3);
        assert!(flat[3..].iter().all(|x| x.abs() < 1e-3));
    }
}
