//! CIELab (D65) colours: differences there are close to perceived differences, so the
//! colour models and the contrast-sensitive edge weights of the graph cut see fur against
//! background as a person does, not as raw sRGB bytes.

use image::Rgba;

/// A CIELab colour: `L` in 0..=100, `a` and `b` roughly in −100..=100.
pub type Lab = [f32; 3];

fn linear(c: u8) -> f32 {
    let c = f32::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn lab_f(t: f32) -> f32 {
    const D: f32 = 6.0 / 29.0;
    if t > D * D * D {
        t.cbrt()
    } else {
        t / (3.0 * D * D) + 4.0 / 29.0
    }
}

/// The CIELab colours of sRGB pixels (alpha ignored).
pub fn lab_pixels<'a>(pixels: impl Iterator<Item = &'a Rgba<u8>>) -> Vec<Lab> {
    let lut: [f32; 256] = std::array::from_fn(|i| linear(i as u8));
    pixels
        .map(|p| lab_linear(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]))
        .collect()
}

fn lab_linear(r: f32, g: f32, b: f32) -> Lab {
    let x = (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83;
    let (fx, fy, fz) = (lab_f(x), lab_f(y), lab_f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// Squared Euclidean distance between two colours.
pub fn dist2(a: &Lab, b: &Lab) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lab(p: Rgba<u8>) -> Lab {
        lab_pixels(std::iter::once(&p))[0]
    }

    #[test]
    fn white_black_and_red_have_their_textbook_lab_values() {
        let w = lab(Rgba([255, 255, 255, 255]));
        assert!((w[0] - 100.0).abs() < 0.01 && w[1].abs() < 0.01 && w[2].abs() < 0.01);
        let k = lab(Rgba([0, 0, 0, 255]));
        assert!(k[0].abs() < 0.01);
        // sRGB red is L 53.24, a 80.09, b 67.20.
        let r = lab(Rgba([255, 0, 0, 255]));
        assert!(
            (r[0] - 53.24).abs() < 0.05 && (r[1] - 80.09).abs() < 0.1 && (r[2] - 67.20).abs() < 0.1
        );
    }
}
