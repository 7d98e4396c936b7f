//! Titles over the columns of the picture sheets the commands write (`preview.png`,
//! `photo_view.png`), so a sheet says what each column is without the README at hand.
//! The glyphs are font8x8's 8×8 bitmaps, scaled by whole pixels: no font file to ship.

use font8x8::legacy::BASIC_LEGACY;
use image::{Rgba, RgbaImage};

/// Columns narrower than this get the font at 1×; each further multiple adds a pixel of
/// scale (a 128 px column holds 16 characters, a 512 px one 16 at 4×).
const COLUMN_PER_SCALE: u32 = 128;

/// `sheet` under a white band holding `titles[i]` over the i-th of its equal-width
/// columns (cut to the characters that fit).
pub fn titled(sheet: &RgbaImage, titles: &[&str]) -> RgbaImage {
    let col_w = sheet.width() / titles.len().max(1) as u32;
    let scale = (col_w / COLUMN_PER_SCALE).max(1);
    let band = 12 * scale;
    let mut out = RgbaImage::from_pixel(sheet.width(), sheet.height() + band, Rgba([255; 4]));
    image::imageops::overlay(&mut out, sheet, 0, i64::from(band));
    for (i, title) in titles.iter().enumerate() {
        let fit = ((col_w / (8 * scale)) as usize).saturating_sub(1);
        let x0 = i as u32 * col_w + 4 * scale;
        for (k, ch) in title.chars().take(fit).enumerate() {
            draw_glyph(&mut out, ch, x0 + 8 * scale * k as u32, 2 * scale, scale);
        }
    }
    out
}

/// Draws `ch` (a `?` outside ASCII) in black with its top-left at `(x, y)`.
fn draw_glyph(img: &mut RgbaImage, ch: char, x: u32, y: u32, scale: u32) {
    let rows = BASIC_LEGACY[if ch.is_ascii() {
        ch as usize
    } else {
        '?' as usize
    }];
    for (r, bits) in rows.into_iter().enumerate() {
        for c in 0..8 {
            if bits & (1 << c) == 0 {
                continue;
            }
            for dy in 0..scale {
                for dx in 0..scale {
                    let (px, py) = (x + c * scale + dx, y + r as u32 * scale + dy);
                    if px < img.width() && py < img.height() {
                        img.put_pixel(px, py, Rgba([0, 0, 0, 255]));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn titles_go_in_a_band_above_their_columns_and_are_cut_to_fit() {
        let sheet = RgbaImage::from_pixel(256, 64, Rgba([200, 0, 0, 255]));
        let out = titled(&sheet, &["left", "a title far too long for its column"]);
        assert_eq!(out.dimensions(), (256, 64 + 12));
        assert_eq!(
            out.get_pixel(10, 12 + 5),
            &Rgba([200, 0, 0, 255]),
            "sheet kept"
        );
        let ink = |x0: u32, x1: u32| {
            (x0..x1)
                .flat_map(|x| (0..12).map(move |y| (x, y)))
                .filter(|&(x, y)| out.get_pixel(x, y)[0] == 0)
                .count()
        };
        assert!(ink(0, 40) > 0, "the first title is drawn");
        assert_eq!(ink(40, 128), 0, "only four letters");
        assert!(ink(128, 256) > 0, "the second title is drawn");
        assert_eq!(ink(252, 256), 0, "and cut before the sheet's edge");
    }
}
