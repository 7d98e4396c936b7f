//! The pictures a person checks a photo fit by: `fit.png` (the photo, the fitted body
//! blended over it, and the mask's outline on top) and the photo-vs-avatar scores at
//! the input view.

use image::{GrayImage, Rgba, RgbaImage};

/// The photo with `body` (straight-alpha RGBA, photo-sized) blended over it at half
/// strength and the outline of `mask` drawn in red.
pub fn fit_overlay(photo: &RgbaImage, mask: &GrayImage, body: &RgbaImage) -> RgbaImage {
    let (w, h) = photo.dimensions();
    let fg = |x: u32, y: u32| mask.get_pixel(x, y)[0] >= 128;
    RgbaImage::from_fn(w, h, |x, y| {
        let p = photo.get_pixel(x, y);
        let b = body.get_pixel(x, y);
        let a = 0.6 * b[3] as f32 / 255.0;
        let edge = fg(x, y)
            && [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)]
                .iter()
                .any(|&(dx, dy)| {
                    let (xx, yy) = (x as i32 + dx, y as i32 + dy);
                    xx < 0
                        || yy < 0
                        || xx >= w as i32
                        || yy >= h as i32
                        || !fg(xx as u32, yy as u32)
                });
        if edge {
            return Rgba([255, 0, 0, 255]);
        }
        let mix = |c: usize| ((1.0 - a) * p[c] as f32 + a * b[c] as f32).round() as u8;
        Rgba([mix(0), mix(1), mix(2), 255])
    })
}

/// How well a render matches the photo at the input view.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ViewScore {
    /// IoU of rendered coverage ≥ ½ against the mask ≥ ½.
    pub iou: f32,
    /// PSNR (dB) of the rendered colour against the photo over the mask's pixels, both
    /// as display values in [0, 1].
    pub psnr_in_mask: f32,
}

/// IoU of coverage ≥ ½ (`alpha`, `h × w`) against `mask` ≥ 128 of the same size.
pub fn mask_iou(alpha: &[f32], mask: &GrayImage) -> f32 {
    let (mut inter, mut union) = (0u32, 0u32);
    for (&a, m) in alpha.iter().zip(mask.pixels()) {
        let (r, g) = (a >= 0.5, m[0] >= 128);
        inter += (r && g) as u32;
        union += (r || g) as u32;
    }
    if union == 0 {
        0.0
    } else {
        inter as f32 / union as f32
    }
}

/// Scores a render (`rgb` `h × w × 3` display values over black, premultiplied by
/// coverage; `alpha` `h × w`) against `photo` and `mask` of the same size.
pub fn score_view(rgb: &[f32], alpha: &[f32], photo: &RgbaImage, mask: &GrayImage) -> ViewScore {
    let (mut se, mut n) = (0.0f64, 0u32);
    for (i, (p, m)) in photo.pixels().zip(mask.pixels()).enumerate() {
        if m[0] >= 128 {
            for c in 0..3 {
                let d = rgb[3 * i + c].clamp(0.0, 1.0) as f64 - p[c] as f64 / 255.0;
                se += d * d;
            }
            n += 3;
        }
    }
    let mse = se / n.max(1) as f64;
    ViewScore {
        iou: mask_iou(alpha, mask),
        psnr_in_mask: (10.0 * (1.0 / mse.max(1e-10)).log10()) as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_perfect_render_scores_one_and_high_psnr() {
        let photo = RgbaImage::from_pixel(4, 4, Rgba([200, 100, 50, 255]));
        let mask = GrayImage::from_fn(4, 4, |x, _| image::Luma([if x < 2 { 255 } else { 0 }]));
        let alpha: Vec<f32> = (0..16).map(|i| if i % 4 < 2 { 1.0 } else { 0.0 }).collect();
        let rgb: Vec<f32> = (0..16)
            .flat_map(|_| [200.0 / 255.0, 100.0 / 255.0, 50.0 / 255.0])
            .collect();
        let s = score_view(&rgb, &alpha, &photo, &mask);
        assert_eq!(s.iou, 1.0);
        assert!(s.psnr_in_mask > 90.0);
        let o = fit_overlay(&photo, &mask, &RgbaImage::new(4, 4));
        assert_eq!(
            o.get_pixel(1, 1),
            &Rgba([255, 0, 0, 255]),
            "the outline is red"
        );
        assert_eq!(
            o.get_pixel(0, 1),
            &Rgba([255, 0, 0, 255]),
            "the image border closes it"
        );
        assert_eq!(o.get_pixel(3, 3), &Rgba([200, 100, 50, 255]));
    }
}
