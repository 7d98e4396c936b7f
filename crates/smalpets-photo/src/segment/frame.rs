//! A printed-style frame around the picture (a white or black passe-partout, a drop
//! shadow) is not part of the scene: taken as border it would teach the background model
//! the frame's colour, which is often the animal's too (a white dog in a white frame).
//! A frame shows as a band of lines along a side that are smooth along their length (one
//! colour, or a shadow's slow gradient), ending at the first textured line with a sharp
//! change of colour across it. The band is cut off before the segmentation and is
//! background in the mask. A smooth run with no sharp end (a plain backdrop, a dark
//! room) is scene, not frame, and stays.

use super::color::{Lab, dist2};
use super::grabcut::Grid;

/// Largest share of a side that may be taken as frame.
const MAX_FRAME: f32 = 0.12;
/// A line is smooth when neighbours along it differ by less than this on average (Lab).
const SMOOTH: f32 = 1.5;
/// Least change of mean colour (Lab) across a frame's inner edge.
const EDGE_STEP: f32 = 10.0;

/// The picture inside any frame: `(x0, y0, x1, y1)`, half-open.
pub fn interior(grid: &Grid) -> (usize, usize, usize, usize) {
    let (w, h) = (grid.w, grid.h);
    let row = |y: usize| -> Vec<Lab> { (0..w).map(|x| grid.lab[y * w + x]).collect() };
    let col = |x: usize| -> Vec<Lab> { (0..h).map(|y| grid.lab[y * w + x]).collect() };
    let top = depth(&mut (0..h).map(row), h);
    let bottom = depth(&mut (0..h).rev().map(row), h);
    let left = depth(&mut (0..w).map(col), w);
    let right = depth(&mut (0..w).rev().map(col), w);
    (left, top, w - right, h - bottom)
}

/// How many of the `n` lines (outermost first) form a frame on one side.
fn depth(lines: &mut dyn Iterator<Item = Vec<Lab>>, n: usize) -> usize {
    let max = (n as f32 * MAX_FRAME) as usize;
    let lines: Vec<Vec<Lab>> = lines.take(max + 2).collect();
    let rough = |l: &[Lab]| {
        l.windows(2)
            .map(|p| dist2(&p[0], &p[1]).sqrt())
            .sum::<f32>()
            / (l.len() - 1).max(1) as f32
    };
    let mean = |l: &[Lab]| -> Lab {
        std::array::from_fn(|c| l.iter().map(|v| v[c]).sum::<f32>() / l.len() as f32)
    };
    let Some(d) = (0..max).find(|&d| rough(&lines[d]) >= SMOOTH) else {
        return 0;
    };
    let sharp = d > 0 && dist2(&mean(&lines[d - 1]), &mean(&lines[d + 1])).sqrt() >= EDGE_STEP;
    if sharp { d } else { 0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn textured(x: usize, y: usize) -> Lab {
        [50.0 + ((x * 7 + y * 3) % 13) as f32, 10.0, -5.0]
    }

    #[test]
    fn a_white_frame_with_a_shadow_is_cut_off() {
        let (w, h) = (80, 50);
        let lab = (0..w * h)
            .map(|p| {
                let (x, y) = (p % w, p / w);
                let d = x.min(y).min(w - 1 - x).min(h - 1 - y);
                match d {
                    0..=2 => [100.0, 0.0, 0.0],
                    // A shadow darkening towards the picture.
                    3 => [70.0, 0.0, 0.0],
                    _ => textured(x, y),
                }
            })
            .collect();
        assert_eq!(interior(&Grid { w, h, lab }), (4, 4, 76, 46));
    }

    #[test]
    fn a_textured_edge_and_a_plain_backdrop_are_no_frame() {
        let (w, h) = (60, 40);
        let lab = (0..w * h).map(|p| textured(p % w, p / w)).collect();
        assert_eq!(interior(&Grid { w, h, lab }), (0, 0, 60, 40));
        // Plain backdrop down to a textured subject of nearly the same colour.
        let lab = (0..w * h)
            .map(|p| {
                let (x, y) = (p % w, p / w);
                if y < 3 {
                    [52.0, 10.0, -5.0]
                } else {
                    textured(x, y)
                }
            })
            .collect();
        assert_eq!(interior(&Grid { w, h, lab }), (0, 0, 60, 40));
    }
}
