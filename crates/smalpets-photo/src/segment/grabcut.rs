//! GrabCut (Rother, Kolmogorov, Blake 2004) on the reduced-resolution grid: a colour GMM
//! per side, a min cut of unary (−log likelihood plus a spatial prior) and
//! contrast-sensitive 8-neighbour pairwise terms, repeated while the labelling changes.
//! The pairwise weights depend on the image only, so they are computed once.

use super::color::{Lab, dist2};
use super::gmm::Gmm;
use super::maxflow::Graph;

/// Components per colour model, as in the paper.
const COMPONENTS: usize = 5;
/// Smoothness weight γ of the paper (its value for 8-bit RGB carries over to Lab well).
pub(super) const GAMMA: f32 = 50.0;

/// A Lab image at working resolution, row-major.
pub struct Grid {
    pub w: usize,
    pub h: usize,
    pub lab: Vec<Lab>,
}

/// What is known of a pixel before the cut.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Seed {
    /// Certainly background (outside the rectangle): never relabelled.
    Background,
    /// Starts as background, the cut decides.
    ProbablyBackground,
    /// Starts as foreground, the cut decides.
    ProbablyForeground,
}

/// Where GrabCut starts: a seed per pixel and a spatial prior (a foreground probability
/// per pixel, added to the unary terms as `−weight · log prior`); the colour models'
/// −log likelihoods enter scaled by `colour` (1 in the paper). With `sure` above 0 the
/// first colour models learn only from the pixels the prior is sure of (foreground at
/// `1 − sure` or more, background at `sure` or less), not from every seed: a network's
/// unsure band (a flower by the dog's back, the dog's head past a post) is then judged
/// by colours the network vouched for. Later rounds learn from the labelling, as in the
/// paper.
pub struct Seeding {
    pub seeds: Vec<Seed>,
    pub prior: Vec<f32>,
    pub weight: f32,
    pub colour: f32,
    pub sure: f32,
}

/// The 8 neighbours `(q, edge length)` of pixel `p` on a `w`×`h` grid.
pub(super) fn neighbours(p: usize, w: usize, h: usize) -> impl Iterator<Item = (usize, f32)> {
    let (x, y) = ((p % w) as isize, (p / w) as isize);
    (-1..=1isize).flat_map(move |dy| {
        (-1..=1isize).filter_map(move |dx| {
            let (qx, qy) = (x + dx, y + dy);
            let inside = qx >= 0 && qy >= 0 && (qx as usize) < w && (qy as usize) < h;
            (inside && (dx, dy) != (0, 0)).then(|| {
                let d = if dx != 0 && dy != 0 {
                    std::f32::consts::SQRT_2
                } else {
                    1.0
                };
                (qy as usize * w + qx as usize, d)
            })
        })
    })
}

/// Every neighbour pair `(p, q, edge length)` of the grid, once.
fn pairs(w: usize, h: usize) -> impl Iterator<Item = (usize, usize, f32)> {
    (0..w * h).flat_map(move |p| {
        neighbours(p, w, h)
            .filter(move |&(q, _)| q > p)
            .map(move |(q, d)| (p, q, d))
    })
}

/// Contrast-sensitive weights γ/dist · exp(−β‖Δc‖²) with β = 1 / (2⟨‖Δc‖²⟩).
fn pairwise(grid: &Grid) -> Vec<(u32, u32, f32)> {
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for (p, q, _) in pairs(grid.w, grid.h) {
        sum += f64::from(dist2(&grid.lab[p], &grid.lab[q]));
        n += 1;
    }
    let beta = if sum > 0.0 {
        (n as f64 / (2.0 * sum)) as f32
    } else {
        0.0
    };
    pairs(grid.w, grid.h)
        .map(|(p, q, d)| {
            let c = GAMMA / d * (-beta * dist2(&grid.lab[p], &grid.lab[q])).exp();
            (p as u32, q as u32, c)
        })
        .collect()
}

/// The result of GrabCut: the labelling and the colour models (foreground, background)
/// it was cut with, `None` when one side had no pixels to learn from.
pub struct Cut {
    pub fg: Vec<bool>,
    pub models: Option<(Gmm, Gmm)>,
}

/// Runs up to `rounds` GrabCut rounds from `start`.
pub fn grabcut(grid: &Grid, start: &Seeding, rounds: usize) -> Cut {
    let seeds = &start.seeds;
    let n = grid.w * grid.h;
    let edges = pairwise(grid);
    // Enough to outweigh every pairwise term a pixel has, so a hard seed never flips.
    let hard = 1.0 + 8.0 * GAMMA;
    let mut fg: Vec<bool> = seeds
        .iter()
        .map(|&s| s == Seed::ProbablyForeground)
        .collect();
    let (mut gf, mut gb): (Option<Gmm>, Option<Gmm>) = (None, None);
    for round in 0..rounds {
        let sure = |p: f32, want: bool| {
            round > 0
                || if want {
                    p >= 1.0 - start.sure
                } else {
                    p <= start.sure
                }
        };
        // A side the prior is nowhere sure of learns from all its pixels.
        let split = |want: bool| -> Vec<Lab> {
            let side = |strict: bool| -> Vec<Lab> {
                grid.lab
                    .iter()
                    .zip(&fg)
                    .zip(&start.prior)
                    .filter(|((_, f), p)| **f == want && (!strict || sure(**p, want)))
                    .map(|((c, _), _)| *c)
                    .collect()
            };
            let strict = side(true);
            if strict.is_empty() {
                side(false)
            } else {
                strict
            }
        };
        let (Some(f), Some(b)) = (
            Gmm::fit(&split(true), COMPONENTS, gf.as_ref()),
            Gmm::fit(&split(false), COMPONENTS, gb.as_ref()),
        ) else {
            break;
        };
        let mut g = Graph::new(n, edges.len());
        for p in 0..n {
            if seeds[p] == Seed::Background {
                g.add_tweights(p, 0.0, hard);
                continue;
            }
            let c = &grid.lab[p];
            // Source = foreground: the source link is cut (paid) when p goes to the background.
            let (mut cost_fg, mut cost_bg) = (
                start.colour * f.neg_log_likelihood(c),
                start.colour * b.neg_log_likelihood(c),
            );
            cost_fg -= start.weight * start.prior[p].ln();
            cost_bg -= start.weight * (1.0 - start.prior[p]).ln();
            let m = cost_fg.min(cost_bg);
            g.add_tweights(p, cost_bg - m, cost_fg - m);
        }
        for &(p, q, c) in &edges {
            g.add_edge(p as usize, q as usize, c, c);
        }
        g.maxflow();
        let next: Vec<bool> = (0..n).map(|p| g.is_source(p)).collect();
        let changed = next.iter().zip(&fg).filter(|(a, b)| a != b).count();
        fg = next;
        (gf, gb) = (Some(f), Some(b));
        if changed * 1000 < n {
            break;
        }
    }
    Cut {
        fg,
        models: gf.zip(gb),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A noisy two-colour image: a disc on a background, with the disc's colour also on a
    /// patch outside the rectangle (which must stay background).
    #[test]
    fn separates_a_disc_from_its_background_inside_a_rectangle() {
        let (w, h) = (48, 40);
        let mut lab = Vec::new();
        let mut disc = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let inside = (x as f32 - 24.0).powi(2) + (y as f32 - 20.0).powi(2) < 100.0;
                let patch = x < 4 && y < 4;
                let e = ((x * 7 + y * 13) % 5) as f32 - 2.0;
                lab.push(if inside || patch {
                    [70.0 + e, 40.0, 10.0 - e]
                } else {
                    [30.0 - e, -10.0 + e, 20.0]
                });
                disc.push(inside);
            }
        }
        let grid = Grid { w, h, lab };
        let seeds: Vec<Seed> = (0..w * h)
            .map(|p| {
                let (x, y) = (p % w, p / w);
                if (8..40).contains(&x) && (4..36).contains(&y) {
                    Seed::ProbablyForeground
                } else {
                    Seed::Background
                }
            })
            .collect();
        let start = Seeding {
            prior: vec![0.5; seeds.len()],
            seeds,
            weight: 0.0,
            colour: 1.0,
            sure: 0.0,
        };
        let cut = grabcut(&grid, &start, 5);
        assert_eq!(cut.fg, disc);
    }
}
