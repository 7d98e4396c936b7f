//! Where the animal probably is when nobody said so: a weight-free saliency map built
//! from the boundary prior of salient-object detection (the photo's border is mostly
//! background), following MB+ (Zhang et al., "Minimum Barrier Salient Object Detection at
//! 80 FPS", ICCV 2015):
//! - the minimum barrier distance to the border (a path from the border into the animal
//!   must climb over its outline, whatever the colours on either side);
//! - colour distinctness from each border side's Gaussian, summed over the sides minus
//!   the most distinct one, so one side the animal touches does not spoil the cue;
//! - a centre weighting, since photographers frame the subject.
//!
//! The map seeds GrabCut (probable foreground above Otsu's threshold) and stays in its
//! unary term as a soft spatial prior. A user's rectangle gets a prior too: without one,
//! GrabCut on a small animal in a busy scene can lose the whole animal to a background
//! model that explains its colours as well (a brown dog by a brown wall).

use super::color::Lab;
use super::gmm::{COV_FLOOR, invert3, quad_form};
use super::grabcut::{Grid, Seed, Seeding};

/// Weight of the saliency prior against the colour likelihoods.
const SALIENCY_WEIGHT: f32 = 5.0;
/// Steepness of the map from saliency to foreground probability around Otsu's threshold.
const SALIENCY_SLOPE: f32 = 10.0;
/// Weight of a rectangle's centre prior. Light: the rectangle is drawn around the animal
/// (by the user, or by the coarse cut), so its head and tail reach the ends, where the
/// prior is lowest; at 3 the DAVIS dog lost its head in every frame (mean IoU 0.64 against
/// 0.71 at 1).
const RECT_WEIGHT: f32 = 1.0;
/// Weight of a centre box's prior, which is a guess at the framing and stands for the
/// rectangle nobody drew: heavier, or a small animal in a busy scene is lost to the
/// background.
const CENTRE_WEIGHT: f32 = 3.0;
/// Foreground probability at the rectangle's centre and (at most) near its corners.
const RECT_CENTRE: f32 = 0.95;
const RECT_CORNER: f32 = 0.3;

/// Seeds from saliency: probable foreground above Otsu's threshold of the map.
pub fn from_saliency(grid: &Grid) -> Seeding {
    let sal = saliency(grid);
    let t = otsu(&sal);
    Seeding {
        seeds: sal
            .iter()
            .map(|&s| {
                if s > t {
                    Seed::ProbablyForeground
                } else {
                    Seed::ProbablyBackground
                }
            })
            .collect(),
        prior: sal
            .iter()
            .map(|&s| (1.0 / (1.0 + (-(s - t) * SALIENCY_SLOPE).exp())).clamp(0.05, 0.95))
            .collect(),
        weight: SALIENCY_WEIGHT,
        colour: 1.0,
        sure: 0.0,
    }
}

/// Seeds from a rectangle `(x0, y0, x1, y1)` in grid pixels: background outside, probable
/// foreground inside, with a prior falling from the centre towards the corners.
pub fn from_rect(grid: &Grid, rect: (f32, f32, f32, f32)) -> Seeding {
    boxed(grid, rect, Seed::Background, RECT_WEIGHT)
}

/// Seeds from the photographer's framing: probable foreground in a centre box leaving
/// `margin` of each side out, probable background around it, with the rectangle's prior
/// (nothing is certain here).
pub fn from_centre(grid: &Grid, margin: f32) -> Seeding {
    let (w, h) = (grid.w as f32, grid.h as f32);
    let (mx, my) = (w * margin, h * margin);
    boxed(
        grid,
        (mx, my, w - mx, h - my),
        Seed::ProbablyBackground,
        CENTRE_WEIGHT,
    )
}

fn boxed(
    grid: &Grid,
    (x0, y0, x1, y1): (f32, f32, f32, f32),
    outside: Seed,
    weight: f32,
) -> Seeding {
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (hw, hh) = (((x1 - x0) / 2.0).max(0.5), ((y1 - y0) / 2.0).max(0.5));
    let (seeds, prior) = (0..grid.w * grid.h)
        .map(|p| {
            let (x, y) = ((p % grid.w) as f32 + 0.5, (p / grid.w) as f32 + 0.5);
            let inside = x >= x0 && x <= x1 && y >= y0 && y <= y1;
            let r2 = ((x - cx) / hw).powi(2) + ((y - cy) / hh).powi(2);
            let prior =
                (RECT_CENTRE - (RECT_CENTRE - RECT_CORNER) * r2).clamp(RECT_CORNER, RECT_CENTRE);
            (
                if inside {
                    Seed::ProbablyForeground
                } else {
                    outside
                },
                prior,
            )
        })
        .unzip();
    Seeding {
        seeds,
        prior,
        weight,
        colour: 1.0,
        sure: 0.0,
    }
}

/// Raster-scan passes of the minimum barrier distance transform (MB+ uses 3).
const MBD_PASSES: usize = 3;
/// Border strip width for the side colour models, as a fraction of the short side.
const STRIP: f32 = 0.06;

/// A saliency value in 0..=1 per grid pixel.
fn saliency(grid: &Grid) -> Vec<f32> {
    let mut s = add(
        &normalised(barrier(grid)),
        &normalised(border_contrast(grid)),
    );
    let (w, h) = (grid.w as f32, grid.h as f32);
    for (p, v) in s.iter_mut().enumerate() {
        let dx = ((p % grid.w) as f32 + 0.5) / w - 0.5;
        let dy = ((p / grid.w) as f32 + 0.5) / h - 0.5;
        *v *= 1.0 - (dx * dx + dy * dy).sqrt();
    }
    normalised(s)
}

fn add(a: &[f32], b: &[f32]) -> Vec<f32> {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

fn normalised(mut v: Vec<f32>) -> Vec<f32> {
    let lo = v.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = v.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let span = (hi - lo).max(1e-6);
    for x in &mut v {
        *x = (*x - lo) / span;
    }
    v
}

/// Minimum barrier distance of each pixel to the border, summed over the Lab channels
/// (FastMBD: alternating forward/backward raster scans).
fn barrier(grid: &Grid) -> Vec<f32> {
    let (w, h) = (grid.w, grid.h);
    let mut total = vec![0.0f32; w * h];
    for ch in 0..3 {
        let img: Vec<f32> = grid.lab.iter().map(|c| c[ch]).collect();
        let mut d = vec![f32::INFINITY; w * h];
        let (mut hi, mut lo) = (img.clone(), img.clone());
        for y in 0..h {
            for x in 0..w {
                if x == 0 || y == 0 || x == w - 1 || y == h - 1 {
                    d[y * w + x] = 0.0;
                }
            }
        }
        for pass in 0..MBD_PASSES * 2 {
            let forward = pass % 2 == 0;
            for k in 0..w * h {
                let p = if forward { k } else { w * h - 1 - k };
                let (x, y) = (p % w, p / w);
                let neighbours = if forward {
                    [(x > 0).then(|| p - 1), (y > 0).then(|| p - w)]
                } else {
                    [(x + 1 < w).then(|| p + 1), (y + 1 < h).then(|| p + w)]
                };
                for q in neighbours.into_iter().flatten() {
                    let u = hi[q].max(img[p]);
                    let l = lo[q].min(img[p]);
                    if u - l < d[p] {
                        d[p] = u - l;
                        hi[p] = u;
                        lo[p] = l;
                    }
                }
            }
        }
        for (t, v) in total.iter_mut().zip(&d) {
            *t += v;
        }
    }
    total
}

/// Per pixel: Σ over the four border strips of the Mahalanobis distance to that strip's
/// colour Gaussian, minus the largest of the four.
fn border_contrast(grid: &Grid) -> Vec<f32> {
    let (w, h) = (grid.w, grid.h);
    let t = ((w.min(h) as f32 * STRIP).round() as usize).max(1);
    let sides: [Box<dyn Fn(usize, usize) -> bool>; 4] = [
        Box::new(move |_, y| y < t),
        Box::new(move |_, y| y >= h - t),
        Box::new(move |x, _| x < t),
        Box::new(move |x, _| x >= w - t),
    ];
    let maps: Vec<Vec<f32>> = sides
        .iter()
        .map(|inside| {
            let strip: Vec<Lab> = (0..w * h)
                .filter(|&p| inside(p % w, p / w))
                .map(|p| grid.lab[p])
                .collect();
            let (mean, inv) = gaussian(&strip);
            normalised(
                grid.lab
                    .iter()
                    .map(|c| mahalanobis(c, &mean, &inv))
                    .collect(),
            )
        })
        .collect();
    (0..w * h)
        .map(|p| {
            let v = maps.iter().map(|m| m[p]);
            v.clone().sum::<f32>() - v.fold(0.0, f32::max)
        })
        .collect()
}

/// Mean and inverse covariance (regularised) of a set of colours.
fn gaussian(s: &[Lab]) -> (Lab, [[f32; 3]; 3]) {
    let n = s.len() as f32;
    let mean: Lab = std::array::from_fn(|r| s.iter().map(|c| c[r]).sum::<f32>() / n);
    let mut cov = [[0.0f64; 3]; 3];
    for c in s {
        for r in 0..3 {
            for q in 0..3 {
                cov[r][q] += f64::from((c[r] - mean[r]) * (c[q] - mean[q]));
            }
        }
    }
    for r in 0..3 {
        for q in 0..3 {
            cov[r][q] /= f64::from(n);
        }
        cov[r][r] += f64::from(COV_FLOOR);
    }
    let (inv, _) = invert3(&cov);
    (mean, inv.map(|row| row.map(|v| v as f32)))
}

fn mahalanobis(c: &Lab, mean: &Lab, inv: &[[f32; 3]; 3]) -> f32 {
    quad_form(&[c[0] - mean[0], c[1] - mean[1], c[2] - mean[2]], inv)
        .max(0.0)
        .sqrt()
}

/// Otsu's threshold of values in 0..=1 (64 bins).
fn otsu(v: &[f32]) -> f32 {
    const BINS: usize = 64;
    let mut hist = [0usize; BINS];
    for &x in v {
        hist[((x * BINS as f32) as usize).min(BINS - 1)] += 1;
    }
    let total = v.len() as f64;
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let (mut w0, mut sum0, mut best, mut best_t) = (0.0f64, 0.0f64, -1.0f64, 0usize);
    for (t, &c) in hist.iter().enumerate() {
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1).powi(2);
        if between > best {
            best = between;
            best_t = t;
        }
    }
    (best_t + 1) as f32 / BINS as f32
}
