//! The outline at full resolution. The cut runs on a grid of ~200 px, so an upsampled
//! mask has steps a few photo pixels high; a second min cut, over only a narrow band of
//! full-resolution pixels around that outline and with the colour models the coarse cut
//! ended with, puts the outline back on the photo's edges. Pixels outside the band keep
//! their label and enter the cut as fixed neighbours, so the band graph stays small
//! (a few percent of the photo).

use image::{GrayImage, Luma};

use super::color::{Lab, dist2};
use super::components::largest_filled;
use super::gmm::Gmm;
use super::grabcut::{GAMMA, neighbours};
use super::maxflow::Graph;

/// Bilinear upsampling of a binary grid mask to `w`×`h`, thresholded at one half.
pub fn upsample(fg: &[bool], gw: usize, gh: usize, w: u32, h: u32) -> GrayImage {
    let at = |x: isize, y: isize| {
        let (x, y) = (
            x.clamp(0, gw as isize - 1) as usize,
            y.clamp(0, gh as isize - 1) as usize,
        );
        if fg[y * gw + x] { 1.0f32 } else { 0.0 }
    };
    let (sx, sy) = (gw as f32 / w as f32, gh as f32 / h as f32);
    GrayImage::from_fn(w, h, |x, y| {
        let (fx, fy) = ((x as f32 + 0.5) * sx - 0.5, (y as f32 + 0.5) * sy - 0.5);
        let (x0, y0) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - x0, fy - y0);
        let (x0, y0) = (x0 as isize, y0 as isize);
        let v = (1.0 - ty) * ((1.0 - tx) * at(x0, y0) + tx * at(x0 + 1, y0))
            + ty * ((1.0 - tx) * at(x0, y0 + 1) + tx * at(x0 + 1, y0 + 1));
        Luma([if v >= 0.5 { 255 } else { 0 }])
    })
}

/// Re-cuts `mask` (0/255, the photo's size) within `radius` px of its outline, keeping
/// one component without holes.
pub fn refine(mask: &mut GrayImage, lab: &[Lab], models: &(Gmm, Gmm), radius: usize) {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let fg: Vec<bool> = mask.pixels().map(|p| p[0] >= 128).collect();
    // Band: within `radius` (Chebyshev) of a pixel whose right or lower neighbour differs.
    let mut band = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let p = y * w + x;
            let edge = (x + 1 < w && fg[p + 1] != fg[p]) || (y + 1 < h && fg[p + w] != fg[p]);
            if edge {
                for by in y.saturating_sub(radius)..(y + radius + 1).min(h) {
                    band[by * w + x.saturating_sub(radius)..by * w + (x + radius + 1).min(w)]
                        .fill(true);
                }
            }
        }
    }
    let nodes: Vec<usize> = (0..w * h).filter(|&p| band[p]).collect();
    if nodes.is_empty() {
        return;
    }
    let mut id = vec![u32::MAX; w * h];
    for (i, &p) in nodes.iter().enumerate() {
        id[p] = i as u32;
    }
    // Every neighbour pair with at least one end in the band, each pair once.
    let mut links = Vec::new();
    for &p in &nodes {
        for (q, d) in neighbours(p, w, h) {
            if !band[q] || q > p {
                links.push((p, q, d));
            }
        }
    }
    let mean = links
        .iter()
        .map(|&(p, q, _)| f64::from(dist2(&lab[p], &lab[q])))
        .sum::<f64>()
        / links.len().max(1) as f64;
    let beta = if mean > 0.0 { (0.5 / mean) as f32 } else { 0.0 };
    let (f, b) = models;
    let mut g = Graph::new(nodes.len(), links.len());
    for (i, &p) in nodes.iter().enumerate() {
        let (cost_fg, cost_bg) = (f.neg_log_likelihood(&lab[p]), b.neg_log_likelihood(&lab[p]));
        let m = cost_fg.min(cost_bg);
        g.add_tweights(i, cost_bg - m, cost_fg - m);
    }
    for &(p, q, d) in &links {
        let c = GAMMA / d * (-beta * dist2(&lab[p], &lab[q])).exp();
        match (band[p], band[q]) {
            (true, true) => g.add_edge(id[p] as usize, id[q] as usize, c, c),
            // A fixed neighbour: disagreeing with it costs `c`.
            (true, false) if fg[q] => g.add_tweights(id[p] as usize, c, 0.0),
            (true, false) => g.add_tweights(id[p] as usize, 0.0, c),
            _ => unreachable!("links start in the band"),
        }
    }
    g.maxflow();
    let mut fg = fg;
    for (i, &p) in nodes.iter().enumerate() {
        fg[p] = g.is_source(i);
    }
    // The band may have grown islands or holes: one component again.
    for (m, f) in mask.pixels_mut().zip(largest_filled(&fg, w, h)) {
        m[0] = if f { 255 } else { 0 };
    }
}
