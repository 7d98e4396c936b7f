//! Without a rectangle no single start is safe: the boundary prior fails when the animal
//! shares the border's colours (a white dog by a white kerb), a centre prior when the
//! animal is off-centre. Several starts are cut, and the cut kept is the one that looks
//! most like an object: an outline on strong colour edges, and little of the photo's
//! border claimed (an inverted mask, scene taken for animal, runs along the border),
//! and one animal rather than several (scattered pieces of scene) of a size that can be
//! seen (a speck on a strong edge scores high contrast and is no animal).

use rayon::prelude::*;

use super::color::dist2;
use super::components::several_animals;
use super::grabcut::{Cut, Grid, Seeding, grabcut};
use super::prior;

/// Least share of the grid a candidate animal must cover.
const MIN_AREA: f32 = 0.01;
/// Centre boxes tried, as the share of each side left out: a large animal, a medium one, a
/// small one far off in a busy scene.
const CENTRE_MARGINS: [f32; 3] = [0.15, 0.3, 0.4];
/// The saliency start is the default; another replaces it only when its score is higher
/// by this factor (near ties are noise in the score, not evidence).
const SALIENCY_LEAD: f32 = 1.05;

/// GrabCut from the saliency start and from each centre box (in parallel), `rounds` each;
/// the cut with the highest [`objectness`] is kept.
pub fn best_cut(grid: &Grid, rounds: usize) -> Cut {
    let starts: Vec<(Seeding, f32)> = std::iter::once((prior::from_saliency(grid), SALIENCY_LEAD))
        .chain(
            CENTRE_MARGINS
                .iter()
                .map(|&m| (prior::from_centre(grid, m), 1.0)),
        )
        .collect();
    starts
        .into_par_iter()
        .map(|(start, lead)| {
            let cut = grabcut(grid, &start, rounds);
            let score = objectness(grid, &cut.fg) * lead;
            (cut, score)
        })
        .reduce_with(|a, b| if b.1 > a.1 { b } else { a })
        .map(|(cut, _)| cut)
        .expect("there is always a saliency start")
}

/// How much a labelling looks like one object in front of a background: the mean colour
/// step across its outline, relative to the grid's mean step between neighbours, times
/// the share of the grid's border left to the background to the fourth power (an animal
/// may touch a side, cut off by the framing; scene runs along much of the border); 0 when
/// it is a speck or looks like several animals.
fn objectness(grid: &Grid, fg: &[bool]) -> f32 {
    let (w, h) = (grid.w, grid.h);
    let area = fg.iter().filter(|&&f| f).count();
    if (area as f32) < MIN_AREA * (w * h) as f32 || several_animals(fg, w, h) {
        return 0.0;
    }
    let (mut all, mut n_all, mut edge, mut n_edge) = (0.0f64, 0usize, 0.0f64, 0usize);
    for p in 0..w * h {
        let (x, y) = (p % w, p / w);
        for q in [(x + 1 < w).then(|| p + 1), (y + 1 < h).then(|| p + w)]
            .into_iter()
            .flatten()
        {
            let d = f64::from(dist2(&grid.lab[p], &grid.lab[q]).sqrt());
            all += d;
            n_all += 1;
            if fg[p] != fg[q] {
                edge += d;
                n_edge += 1;
            }
        }
    }
    if n_edge == 0 || all == 0.0 {
        return 0.0;
    }
    let contrast = (edge / n_edge as f64) / (all / n_all as f64);
    let border: Vec<usize> = (0..w * h)
        .filter(|&p| {
            let (x, y) = (p % w, p / w);
            x == 0 || y == 0 || x == w - 1 || y == h - 1
        })
        .collect();
    let claimed = border.iter().filter(|&&p| fg[p]).count() as f64 / border.len() as f64;
    (contrast * (1.0 - claimed).powi(4)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_disc_on_its_edges_beats_its_inverse_a_shifted_disc_and_a_speck() {
        let (w, h) = (40, 30);
        let disc = |cx: f32, r: f32| -> Vec<bool> {
            (0..w * h)
                .map(|p| ((p % w) as f32 - cx).powi(2) + ((p / w) as f32 - 15.0).powi(2) < r * r)
                .collect()
        };
        let truth = disc(20.0, 8.0);
        let lab = truth
            .iter()
            .enumerate()
            .map(|(p, &f)| {
                let e = (p * 7 % 5) as f32;
                if f {
                    [80.0 + e, 0.0, 0.0]
                } else {
                    [30.0 + e, 5.0, 5.0]
                }
            })
            .collect();
        let grid = Grid { w, h, lab };
        let inverse: Vec<bool> = truth.iter().map(|f| !f).collect();
        let right = objectness(&grid, &truth);
        assert!(right > objectness(&grid, &inverse));
        assert!(right > objectness(&grid, &disc(24.0, 8.0)));
        assert_eq!(objectness(&grid, &disc(20.0, 1.0)), 0.0, "a speck");
    }
}
