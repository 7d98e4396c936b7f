//! Boxes in photo pixels and the working grids cut from them: the coarse pass sees the
//! whole photo, the fine pass a region around the animal, each at most `WORK_SIDE` across,
//! and boxes travel between photo and grid pixels.

use image::{RgbaImage, imageops};

use super::WORK_SIDE;
use super::color;
use super::grabcut::Grid;

/// A box in photo pixels, `(x0, y0, x1, y1)`, half-open.
pub type PhotoBox = (f32, f32, f32, f32);

/// `b` grown by `share` of its size on each side, then clipped to `within`.
pub fn grown(b: PhotoBox, share: f32, within: PhotoBox) -> PhotoBox {
    let (mx, my) = ((b.2 - b.0) * share, (b.3 - b.1) * share);
    (
        (b.0 - mx).max(within.0),
        (b.1 - my).max(within.1),
        (b.2 + mx).min(within.2),
        (b.3 + my).min(within.3),
    )
}

/// `region` rounded out to whole photo pixels, at least one, inside the photo:
/// `(x0, y0, w, h)`.
pub fn whole_pixels(photo: &RgbaImage, region: PhotoBox) -> (u32, u32, u32, u32) {
    let (x0, y0) = (
        region.0.floor().max(0.0) as u32,
        region.1.floor().max(0.0) as u32,
    );
    let x1 = (region.2.ceil() as u32).clamp(x0 + 1, photo.width());
    let y1 = (region.3.ceil() as u32).clamp(y0 + 1, photo.height());
    (x0, y0, x1 - x0, y1 - y0)
}

/// The photo's pixels in `region` (rounded out to whole pixels) as a Lab grid of at most
/// [`WORK_SIDE`] on its long side, with the region's pixel origin and the grid's scale
/// (grid pixels per photo pixel).
pub fn grid_of(photo: &RgbaImage, region: PhotoBox) -> (Grid, (u32, u32, u32, u32), f32) {
    let (x0, y0, rw, rh) = whole_pixels(photo, region);
    let scale = (WORK_SIDE as f32 / rw.max(rh) as f32).min(1.0);
    let (gw, gh) = (
        ((rw as f32 * scale).round() as u32).max(1),
        ((rh as f32 * scale).round() as u32).max(1),
    );
    let crop = imageops::crop_imm(photo, x0, y0, rw, rh).to_image();
    let small = imageops::resize(&crop, gw, gh, imageops::FilterType::Triangle);
    let grid = Grid {
        w: gw as usize,
        h: gh as usize,
        lab: color::lab_pixels(small.pixels()),
    };
    (grid, (x0, y0, rw, rh), scale)
}

pub fn area(b: PhotoBox) -> f32 {
    (b.2 - b.0) * (b.3 - b.1)
}

/// A half-open grid box in photo pixels, for a grid whose origin is at `origin` (photo
/// pixels) and which has `scale` grid pixels per photo pixel.
pub fn in_photo(b: (usize, usize, usize, usize), origin: (f32, f32), scale: f32) -> PhotoBox {
    (
        origin.0 + b.0 as f32 / scale,
        origin.1 + b.1 as f32 / scale,
        origin.0 + b.2 as f32 / scale,
        origin.1 + b.3 as f32 / scale,
    )
}

/// The inverse of [`in_photo`], in fractional grid pixels.
pub fn in_grid(b: PhotoBox, origin: (f32, f32), scale: f32) -> PhotoBox {
    (
        (b.0 - origin.0) * scale,
        (b.1 - origin.1) * scale,
        (b.2 - origin.0) * scale,
        (b.3 - origin.1) * scale,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_go_to_the_grid_and_back() {
        let b = (10.0, 20.0, 30.0, 60.0);
        let (origin, scale) = ((4.0, 8.0), 0.5);
        let g = in_grid(b, origin, scale);
        assert_eq!(g, (3.0, 6.0, 13.0, 26.0));
        let back = in_photo((3, 6, 13, 26), origin, scale);
        assert_eq!(back, b);
        assert_eq!(area(b), 800.0);
        assert_eq!(
            grown(b, 0.5, (0.0, 0.0, 35.0, 100.0)),
            (0.0, 0.0, 35.0, 80.0)
        );
    }
}
