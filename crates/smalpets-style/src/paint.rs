//! The colour of each style, from a Gaussian's own colour and where it sits on the body.

use glam::Vec3;

use crate::noise::fbm;

/// Rec. 709 luma.
pub fn luma(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// White marble with grey veins: the veins are level sets of a turbulent ramp across the
/// body's rest frame (`rest`, body lengths), so they run through the body like veins
/// through a block and stay on it in motion; the original's shading is kept faintly so
/// the form still reads.
pub fn marble(own: Vec3, rest: Vec3) -> Vec3 {
    let turbulence = fbm(rest * 3.0, 5);
    let ramp = (rest.x * 1.3 + rest.z * 0.8 + rest.y * 0.4) * 9.0 + turbulence * 7.0;
    let vein = (1.0 - ramp.sin().abs()).powf(6.0);
    let stone = Vec3::new(0.93, 0.92, 0.89) * (0.93 + 0.1 * fbm(rest * 11.0, 3));
    let shade = 0.82 + 0.18 * luma(own).clamp(0.0, 1.0).sqrt();
    stone.lerp(Vec3::new(0.42, 0.43, 0.46), vein * 0.85) * shade
}

/// Flat colour bands: brightness in `bands` steps, hue kept, a little more saturated.
pub fn toon(own: Vec3, bands: f32) -> Vec3 {
    let c = own.clamp(Vec3::ZERO, Vec3::ONE);
    let v = c.max_element();
    if v < 1e-4 {
        return Vec3::splat(0.05);
    }
    let stepped = ((v * bands).floor() + 0.5) / bands;
    let grey = Vec3::splat(v);
    let saturated = grey + (c - grey) * 1.25;
    (saturated / v * stepped).clamp(Vec3::ZERO, Vec3::ONE)
}

/// Manga: three inks (white paper, screentone grey, black) by brightness.
pub fn manga(own: Vec3) -> Vec3 {
    let l = luma(own);
    Vec3::splat(if l < 0.25 {
        0.07
    } else if l < 0.6 {
        0.55
    } else {
        0.97
    })
}

/// A metal's base colour: its tint, shaded by the original's brightness so markings read
/// as patina.
pub fn metal(own: Vec3, tint: Vec3) -> Vec3 {
    tint * (0.3 + 0.7 * luma(own).clamp(0.0, 1.0).powf(0.8))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_style_gives_its_look() {
        let brown = Vec3::new(0.55, 0.35, 0.2);
        // Marble is pale stone whatever the fur, with darker veins somewhere.
        let samples: Vec<Vec3> = (0..400)
            .map(|i| marble(brown, Vec3::new(i as f32 / 400.0 - 0.5, 0.1, 0.05)))
            .collect();
        let l: Vec<f32> = samples.iter().map(|c| luma(*c)).collect();
        let (lo, hi) = l
            .iter()
            .fold((1.0f32, 0.0f32), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(hi > 0.7 && lo < 0.55, "no veins: {lo}..{hi}");
        assert!(
            samples.iter().all(|c| (c.x - c.z).abs() < 0.1),
            "marble is not grey-white"
        );
        // Toon keeps the hue and takes one of few brightness levels.
        let t = toon(brown, 4.0);
        assert!(t.x > t.y && t.y > t.z);
        assert!((t.max_element() - 0.625).abs() < 1e-5);
        // Manga has three inks.
        for c in [brown, Vec3::splat(0.1), Vec3::splat(0.9)] {
            assert!([0.07, 0.55, 0.97].contains(&manga(c).x));
        }
        // Gold stays gold-coloured.
        let g = metal(brown, Vec3::new(1.0, 0.78, 0.34));
        assert!(g.x > g.y && g.y > g.z);
    }
}
