//! A printed-style frame around the picture (a white or black passe-partout, a thin line)
//! is not part of the scene: taken as border it would teach the background model the
//! frame's colour, which is often the animal's too (a white dog in a white frame). Rows
//! and columns at the edges whose colour is uniform are therefore cut off before the
//! segmentation, and are background in the mask.

use super::color::dist2;
use super::grabcut::Grid;

/// Largest share of a side that may be taken as frame.
const MAX_FRAME: f32 = 0.12;
/// A line is uniform when its colours stay this close (RMS, Lab units) to their mean.
const UNIFORM_RMS: f32 = 3.0;

/// The picture inside any uniform frame: `(x0, y0, x1, y1)`, half-open.
pub fn interior(grid: &Grid) -> (usize, usize, usize, usize) {
    let (w, h) = (grid.w, grid.h);
    let uniform = |pixels: &mut dyn Iterator<Item = usize>| {
        let c: Vec<_> = pixels.map(|p| grid.lab[p]).collect();
        let n = c.len() as f32;
        let mean = std::array::from_fn(|r| c.iter().map(|v| v[r]).sum::<f32>() / n);
        (c.iter().map(|v| dist2(v, &mean)).sum::<f32>() / n).sqrt() < UNIFORM_RMS
    };
    let (mw, mh) = (
        (w as f32 * MAX_FRAME) as usize,
        (h as f32 * MAX_FRAME) as usize,
    );
    let (mut x0, mut y0, mut x1, mut y1) = (0, 0, w, h);
    // Peel one line at a time from each side until none is uniform: a frame's corner
    // lines only become uniform once the other sides' frame is gone.
    loop {
        let before = (x0, y0, x1, y1);
        if y0 < mh && uniform(&mut (x0..x1).map(|x| y0 * w + x)) {
            y0 += 1;
        }
        if h - y1 < mh && uniform(&mut (x0..x1).map(|x| (y1 - 1) * w + x)) {
            y1 -= 1;
        }
        if x0 < mw && uniform(&mut (y0..y1).map(|y| y * w + x0)) {
            x0 += 1;
        }
        if w - x1 < mw && uniform(&mut (y0..y1).map(|y| y * w + x1 - 1)) {
            x1 -= 1;
        }
        if (x0, y0, x1, y1) == before {
            break;
        }
    }
    (x0, y0, x1, y1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_white_frame_with_a_black_line_is_cut_off_and_a_textured_edge_is_not() {
        let (w, h) = (60, 40);
        let lab = (0..w * h)
            .map(|p| {
                let (x, y) = (p % w, p / w);
                let d = x.min(y).min(w - 1 - x).min(h - 1 - y);
                match d {
                    0..=2 => [100.0, 0.0, 0.0],
                    3 => [0.0, 0.0, 0.0],
                    _ => [50.0 + ((x * 7 + y * 3) % 13) as f32, 10.0, -5.0],
                }
            })
            .collect();
        assert_eq!(interior(&Grid { w, h, lab }), (4, 4, 56, 36));
        let lab = (0..w * h)
            .map(|p| [50.0 + ((p * 7) % 13) as f32, 0.0, 0.0])
            .collect();
        assert_eq!(interior(&Grid { w, h, lab }), (0, 0, 60, 40));
    }
}
