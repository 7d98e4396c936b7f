//! Automatic segmentation with learned salient-object maps (U²-Net and U²-Net-p,
//! `smalpets-models`, averaged when both are installed) fused into the colour graph cut:
//! the networks' mean probability is GrabCut's spatial prior and its seeds, the colour
//! models (learnt first from what the networks are sure of, so that they judge their
//! unsure band) and the contrast-sensitive edges place the outline, and the frame and a
//! drawn rectangle work as in the weight-free path. The animal is then chosen among the
//! cut's components ([`components::animal`]): what the networks are surest of, with the
//! pieces an occluder cut off it. A network sees the photo squashed to 320×320, so a
//! small animal is a few dozen of its pixels: its box is looked at again zoomed, and the
//! looks are averaged (a zoomed crop alone sometimes loses what the whole view saw).
//! An object detector, when installed, weighs the looks by where it boxed the animal and
//! the people (`cue`).
//!
//! The outline is not re-cut at full resolution: on the DAVIS frames the colour-only
//! band cut moved it off the animal more often than onto it (mean IoU 0.770 without,
//! 0.763 with; the Oxford photos the same either way).

use image::{GrayImage, RgbaImage};
use rayon::prelude::*;
use smalpets_models::SaliencyNet;
use smalpets_models::detect::{Detector, box_iou};
use smalpets_models::saliency::SaliencyMap;

use super::components::Found;
use super::cue::Cue;
use super::grabcut::{Grid, Seed, Seeding, grabcut, neighbours};
use super::region::{PhotoBox, grid_of, grown, in_grid, in_photo, whole_pixels};
use super::{AUTO_BOX_MARGIN, ROUNDS, ZOOM_MARGIN, components, finish, frame};
use crate::PhotoError;
use crate::mask_box::bounding_box;

/// Weight of the network's prior in GrabCut's unary term. Against GrabCut's smoothing
/// (γ = 50 per edge) a weight of 4 cut thin legs and tails off; the mean IoU over the
/// human-masked photos rose from 0.749 (4) to 0.763 (20)
/// and no further at 50 or 100.
const NET_WEIGHT: f32 = 20.0;
/// Weight of the colour models' likelihoods, a quarter of the network's: learnt from
/// what the network is sure of ([`SURE`]), colour settles its unsure band. Over the
/// human-masked photos (mean IoU): 0.779 at 0.5 learnt from every seed, 0.784 at 1; with
/// [`SURE`] 0.790 at 1, 0.797 at 2, 0.801 at 5, and no further at 10 (nor at 10 with the
/// network's weight doubled, the same ratio).
const COLOUR_WEIGHT: f32 = 5.0;
/// The first colour models learn from pixels the looks give at least 1 − `SURE` (the
/// animal) or at most `SURE` (the scene); 0.08 and 0.25 measured within 0.002 of 0.15.
const SURE: f32 = 0.15;
/// The prior is kept off 0 and 1, so colour and edges can still move the outline.
const NET_FLOOR: f32 = 0.02;
/// A zoomed look pays when it shows the network the animal at this factor or more.
const NET_ZOOM_GAIN: f32 = 1.5;

/// The photo-sized mask of the one animal in `photo`, inside `rect` when given, seen by
/// the `nets` (an ensemble, surest first; at least one) and, without a rectangle, placed
/// by the `detector` when there is one.
///
/// The last network (the fastest) looks at the view and its cut frames the animal; the
/// others then look at the animal's box, zoomed when that shows it [`NET_ZOOM_GAIN`]
/// times larger, else at the same view, side by side. Alone, the one network takes that
/// zoomed look itself. Every look is averaged into the final cut's prior.
///
/// Measured over the human-masked photos (mean IoU; slowest photo, release build, 2
/// cores): u2netp alone 0.798 (2.1 s); with u2net's look added this way 0.806 (Oxford
/// 0.873 → 0.911; 2.9 s). Both networks on the view side by side, then u2netp zoomed,
/// scored 0.818 but took 3.5 s, past the 3 s a photo may take; framed by u2net, the
/// zoomed look went astray where u2net failed (0.796). A second zoomed look gained 0.003
/// for about 1.2 s more per DAVIS frame. The detector's cue (0.1 s) raised 0.806 to 0.818
/// (the dog among people 0.135 → 0.713; one DAVIS frame 0.676 → 0.614).
pub(super) fn auto(
    photo: &RgbaImage,
    rect: Option<PhotoBox>,
    nets: &[SaliencyNet],
    detector: Option<&Detector>,
    source: &std::path::Path,
) -> Result<GrayImage, PhotoError> {
    let (fastest, others) = nets
        .split_last()
        .expect("automatic segmentation with a network needs one");
    let (w, h) = photo.dimensions();
    let (whole, _, whole_scale) = grid_of(photo, (0.0, 0.0, w as f32, h as f32));
    let inside = in_photo(frame::interior(&whole), (0.0, 0.0), whole_scale);
    let several = || PhotoError::SeveralAnimals {
        path: source.to_path_buf(),
    };
    // Coarse: the networks on the frame's inside (or around the rectangle).
    let view = match rect {
        Some(r) => grown(r, ZOOM_MARGIN, inside),
        None => inside,
    };
    // The detector looks at the whole inside; a drawn rectangle already says where the
    // animal is.
    let cue = match (detector, rect) {
        (Some(d), None) => {
            let (x0, y0, rw, rh) = whole_pixels(photo, inside);
            let found =
                d.detect(photo, (x0, y0, x0 + rw, y0 + rh))
                    .map_err(|e| PhotoError::Model {
                        path: source.to_path_buf(),
                        source: e,
                    })?;
            Cue::new(&found, inside)
        }
        _ => Cue::default(),
    };
    let mut looks = vec![look(photo, view, fastest, source)?];
    let mut done = cut(photo, view, rect, &looks, &cue);
    let zoomed = match &done.found {
        Found::Several => return Err(several()),
        Found::Nothing => None,
        Found::One(fg) => {
            let reach = faint_reach(fg, &done.prior, done.grid.w, done.grid.h);
            bounding_box(reach, done.grid.w).and_then(|b| {
                let origin = (done.region.0 as f32, done.region.1 as f32);
                let animal = grown(in_photo(b, origin, done.scale), AUTO_BOX_MARGIN, inside);
                let zoomed = grown(animal, ZOOM_MARGIN, inside);
                let side = |b: PhotoBox| (b.2 - b.0).max(b.3 - b.1);
                (side(view) >= NET_ZOOM_GAIN * side(zoomed) && box_iou(zoomed, view) <= 0.9)
                    .then_some(zoomed)
            })
        }
    };
    let second = zoomed.unwrap_or(view);
    let jobs: Vec<_> = if others.is_empty() {
        zoomed.map(|z| (fastest, z)).into_iter().collect()
    } else {
        others.iter().map(|n| (n, second)).collect()
    };
    if !jobs.is_empty() {
        looks.extend(looks_at(photo, &jobs, source)?);
        let next = cut(photo, second, rect, &looks, &cue);
        match next.found {
            Found::Several => return Err(several()),
            Found::Nothing => {}
            Found::One(_) => done = next,
        }
    }
    let fg = match &done.found {
        Found::One(fg) => fg,
        Found::Several => return Err(several()),
        Found::Nothing => return Ok(GrayImage::new(w, h)),
    };
    Ok(finish(
        photo,
        fg,
        (done.grid.w, done.grid.h),
        done.region,
        done.scale,
        None,
    ))
}

/// One cut over a view: its grid, the grid's photo region and scale, the looks' prior
/// on the grid, and what it found.
struct ViewCut {
    grid: Grid,
    region: (u32, u32, u32, u32),
    scale: f32,
    prior: Vec<f32>,
    found: Found,
}

/// The looks' probability above which a grid pixel connected to the cut's animal counts
/// as part of it when the next look is framed.
const FAINT: f32 = 0.15;

/// The animal's pixels `fg` and every grid pixel the looks give at least [`FAINT`] that
/// connects to them (8-neighbour): the parts the network saw faintly and the cut left
/// out (a dark dog's head, legs and tail against a dark garden). The next look is
/// framed on these, so that it sees the whole animal: framed on the cut alone, it saw
/// the body again and the parts stayed lost (DAVIS libby, frame 25: the cut held the
/// trunk only, IoU 0.43).
fn faint_reach(fg: &[bool], prior: &[f32], w: usize, h: usize) -> Vec<bool> {
    let mut reach = fg.to_vec();
    let mut stack: Vec<usize> = (0..w * h).filter(|&p| fg[p]).collect();
    while let Some(p) = stack.pop() {
        for (q, _) in neighbours(p, w, h) {
            if !reach[q] && prior[q] >= FAINT {
                reach[q] = true;
                stack.push(q);
            }
        }
    }
    reach
}

/// The network's map of a region of the photo (pixels `(x0, y0, w, h)`).
struct Look {
    map: SaliencyMap,
    region: (u32, u32, u32, u32),
}

impl Look {
    /// The foreground probability at photo point `(x, y)`, if the look saw it.
    fn at(&self, x: f32, y: f32) -> Option<f32> {
        let (x0, y0, w, h) = self.region;
        let (u, v) = ((x - x0 as f32) / w as f32, (y - y0 as f32) / h as f32);
        ((0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)).then(|| self.map.at(u, v))
    }

    /// The mean probability of the `looks` that saw photo point `(x, y)` (0 if none did).
    fn mean(looks: &[Look], x: f32, y: f32) -> f32 {
        let (sum, n) = looks
            .iter()
            .filter_map(|l| l.at(x, y))
            .fold((0.0, 0), |(s, n), p| (s + p, n + 1));
        if n == 0 { 0.0 } else { sum / n as f32 }
    }
}

/// The looks of several networks, each at its view, side by side (each network alone
/// keeps only part of both cores busy).
fn looks_at(
    photo: &RgbaImage,
    jobs: &[(&SaliencyNet, PhotoBox)],
    source: &std::path::Path,
) -> Result<Vec<Look>, PhotoError> {
    jobs.par_iter()
        .map(|&(net, at)| look(photo, at, net, source))
        .collect()
}

/// The network's look at `view` (photo pixels, rounded out as the cut's grid is).
fn look(
    photo: &RgbaImage,
    view: PhotoBox,
    net: &SaliencyNet,
    source: &std::path::Path,
) -> Result<Look, PhotoError> {
    let region = whole_pixels(photo, view);
    let (x0, y0, rw, rh) = region;
    let map = net
        .predict(photo, (x0, y0, x0 + rw, y0 + rh))
        .map_err(|e| PhotoError::Model {
            path: source.to_path_buf(),
            source: e,
        })?;
    Ok(Look { map, region })
}

/// GrabCut over `view` (photo pixels) with the mean of the `looks`, weighted by the
/// detector's `cue`, as its prior; outside `rect`, when given, is certain background.
fn cut(
    photo: &RgbaImage,
    view: PhotoBox,
    rect: Option<PhotoBox>,
    looks: &[Look],
    cue: &Cue,
) -> ViewCut {
    let (grid, region, scale) = grid_of(photo, view);
    let (x0, y0, _, _) = region;
    let inner = rect.map(|r| in_grid(r, (x0 as f32, y0 as f32), scale));
    let start = seeding(&grid, (x0 as f32, y0 as f32), scale, looks, cue, inner);
    let cut = grabcut(&grid, &start, ROUNDS);
    let found = components::animal(&cut.fg, &start.prior, grid.w, grid.h, cue.one_animal());
    ViewCut {
        grid,
        region,
        scale,
        prior: start.prior,
        found,
    }
}

/// GrabCut's start from the looks over a grid at `origin` (photo pixels) with `scale`
/// grid pixels per photo pixel: probable foreground where the network (weighted by the
/// detector's `cue`) says more likely than not, that probability as the prior, certain
/// background outside `rect` (grid pixels) when there is one.
fn seeding(
    grid: &Grid,
    origin: (f32, f32),
    scale: f32,
    looks: &[Look],
    cue: &Cue,
    rect: Option<PhotoBox>,
) -> Seeding {
    let (seeds, prior) = (0..grid.w * grid.h)
        .map(|p| {
            let (x, y) = ((p % grid.w) as f32 + 0.5, (p / grid.w) as f32 + 0.5);
            let (px, py) = (origin.0 + x / scale, origin.1 + y / scale);
            let s =
                (Look::mean(looks, px, py) * cue.weight(px, py)).clamp(NET_FLOOR, 1.0 - NET_FLOOR);
            let outside = rect.is_some_and(|r| x < r.0 || y < r.1 || x > r.2 || y > r.3);
            let seed = if outside {
                Seed::Background
            } else if s > 0.5 {
                Seed::ProbablyForeground
            } else {
                Seed::ProbablyBackground
            };
            (seed, s)
        })
        .unzip();
    Seeding {
        seeds,
        prior,
        weight: NET_WEIGHT,
        colour: COLOUR_WEIGHT,
        sure: SURE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_faint_reach_follows_faint_evidence_joined_to_the_animal_only() {
        // A 9×5 grid: the cut's animal in column 1; a faint leg joined to it (columns
        // 2–4 of row 2), a faint patch apart from it (column 7), and a trace below the
        // threshold joining the leg to that patch (columns 5–6).
        let (w, h) = (9, 5);
        let mut prior = vec![0.0f32; w * h];
        let mut fg = vec![false; w * h];
        for y in 0..h {
            fg[y * w + 1] = true;
            prior[y * w + 1] = 0.9;
            prior[y * w + 7] = 0.3;
        }
        for x in 2..=4 {
            prior[2 * w + x] = 0.3;
        }
        for x in 5..=6 {
            prior[2 * w + x] = 0.5 * FAINT;
        }
        let reach = faint_reach(&fg, &prior, w, h);
        let want: Vec<bool> = (0..w * h)
            .map(|p| fg[p] || (p / w == 2 && (2..=4).contains(&(p % w))))
            .collect();
        assert_eq!(reach, want);
    }
}
