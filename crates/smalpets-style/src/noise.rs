//! Smooth 3D value noise and its fractal sum: the turbulence that bends marble's veins.
//! Deterministic (an integer hash of the lattice point), so a style gives the same
//! avatar every time.

use glam::Vec3;

/// A value in [0, 1) for lattice point `(x, y, z)`.
fn lattice(x: i32, y: i32, z: i32) -> f32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// Value noise at `p`: the lattice values blended with a smoothstep, in [0, 1).
pub fn value(p: Vec3) -> f32 {
    let c = p.floor();
    let f = p - c;
    let s = f * f * (Vec3::splat(3.0) - 2.0 * f);
    let (x, y, z) = (c.x as i32, c.y as i32, c.z as i32);
    let mut acc = 0.0;
    for dz in 0..2 {
        for dy in 0..2 {
            for dx in 0..2 {
                let w = (if dx == 1 { s.x } else { 1.0 - s.x })
                    * (if dy == 1 { s.y } else { 1.0 - s.y })
                    * (if dz == 1 { s.z } else { 1.0 - s.z });
                acc += w * lattice(x + dx, y + dy, z + dz);
            }
        }
    }
    acc
}

/// Fractal sum of `octaves` of [`value`] noise, each twice the frequency and half the
/// weight of the last, scaled back to [0, 1).
pub fn fbm(p: Vec3, octaves: usize) -> f32 {
    let (mut sum, mut weight, mut total, mut q) = (0.0, 1.0, 0.0, p);
    for _ in 0..octaves {
        sum += weight * value(q);
        total += weight;
        weight *= 0.5;
        q = q * 2.0 + Vec3::new(17.3, -5.1, 9.7);
    }
    sum / total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_bounded_continuous_and_not_constant() {
        let mut lo: f32 = 1.0;
        let mut hi: f32 = 0.0;
        for i in 0..2000 {
            let p = Vec3::new(
                i as f32 * 0.137,
                (i % 37) as f32 * 0.21,
                (i % 11) as f32 * 0.3,
            );
            let v = fbm(p, 4);
            assert!((0.0..1.0).contains(&v));
            lo = lo.min(v);
            hi = hi.max(v);
            let near = fbm(p + Vec3::splat(1e-3), 4);
            assert!((near - v).abs() < 0.02, "a jump at {p}");
        }
        assert!(hi - lo > 0.4, "the noise barely varies: {lo}..{hi}");
    }
}
