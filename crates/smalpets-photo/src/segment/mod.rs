//! The pet's foreground in a photo. In order of trust: the photo's own alpha channel, a
//! mask the user gives, else automatic segmentation. With a salient-object network
//! installed, its map is the graph cut's prior (`learned`), weighed by an object
//! detector's boxes when that is installed too (`cue`); without one, the weight-free
//! path:
//! GrabCut (`grabcut`, on a Boykov–Kolmogorov min cut in `maxflow`) at a reduced
//! resolution, inside any printed frame (`frame`). Where the animal is comes from the
//! user's rectangle or, without one, from several starts (a saliency map built on the
//! boundary prior, centre boxes: `prior`) of which the most object-like cut is kept
//! (`choose`); the animal's box is then cut again, zoomed (`auto`, on the grids of
//! `region`). One component is kept
//! and its holes filled (`components`), and the mask is brought back to full size with
//! its outline re-cut at full resolution (`refine`).
//!
//! Start from [`foreground`].

mod choose;
mod color;
mod components;
mod cue;
mod frame;
mod gmm;
mod grabcut;
mod learned;
mod maxflow;
mod prior;
mod refine;
mod region;

use std::path::Path;
use std::str::FromStr;

use image::{GrayImage, Luma, RgbaImage, imageops};
use smalpets_models::SaliencyNet;
use smalpets_models::detect::Detector;

use crate::PhotoError;
use crate::mask_box::bounding_box;
use grabcut::Grid;
use region::{area, grid_of, grown, in_grid, in_photo};

/// Photos with a side shorter than this are refused: too few pixels to see an animal in.
pub const MIN_SIDE: u32 = 32;
/// Long side of the working grid of the automatic segmentation.
const WORK_SIDE: u32 = 200;
/// GrabCut rounds (the labelling usually settles in 3 to 5).
const ROUNDS: usize = 8;

/// An axis-aligned rectangle in photo pixels, parsed from `x,y,w,h`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

impl Rect {
    /// The rectangle as a half-open box `(x0, y0, x1, y1)` in photo pixels.
    fn corners(self) -> region::PhotoBox {
        (
            self.x as f32,
            self.y as f32,
            (self.x + self.w) as f32,
            (self.y + self.h) as f32,
        )
    }
}

impl FromStr for Rect {
    type Err = PhotoError;

    fn from_str(s: &str) -> Result<Self, PhotoError> {
        let bad = || PhotoError::RectSyntax {
            text: s.to_string(),
        };
        let v: Vec<u32> = s
            .split(',')
            .map(|t| t.trim().parse::<u32>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        match v[..] {
            [x, y, w, h] if w > 0 && h > 0 => Ok(Rect { x, y, w, h }),
            _ => Err(bad()),
        }
    }
}

/// Where a foreground mask came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForegroundMethod {
    /// The photo's alpha channel.
    Alpha,
    /// The mask the user gave.
    GivenMask,
    /// Automatic segmentation, seeded by the user's rectangle (`rect`) or by automatic
    /// starts, with a salient-object network's map as its prior (`learned`) or without.
    Auto { rect: bool, learned: bool },
}

/// The animal's mask at the photo's size: 255 on the animal, 0 elsewhere.
#[derive(Clone, Debug)]
pub struct Foreground {
    pub mask: GrayImage,
    pub method: ForegroundMethod,
}

/// The foreground of `photo` (read from `source`, named in errors): its alpha channel when
/// it has a real one (some pixel more transparent than opaque: a merely translucent
/// photo would give an all-foreground mask), else `given_mask` (which must have the
/// photo's size), else automatic segmentation seeded by `rect` or by automatic starts,
/// fused with the saliency of the `nets` (an ensemble, surest first) when there are any,
/// and with the boxes of the `detector` (where the animal is, where people are) when
/// there is one as well.
/// Masks are binarised at 128.
pub fn foreground(
    photo: &RgbaImage,
    given_mask: Option<&GrayImage>,
    rect: Option<Rect>,
    nets: &[SaliencyNet],
    detector: Option<&Detector>,
    source: &Path,
) -> Result<Foreground, PhotoError> {
    let (w, h) = photo.dimensions();
    if w < MIN_SIDE || h < MIN_SIDE {
        return Err(PhotoError::TooSmall {
            path: source.to_path_buf(),
            w,
            h,
        });
    }
    let (mask, method) = if photo.pixels().any(|p| p[3] < 128) {
        let m = GrayImage::from_fn(w, h, |x, y| binary(photo.get_pixel(x, y)[3]));
        (m, ForegroundMethod::Alpha)
    } else if let Some(m) = given_mask {
        if m.dimensions() != (w, h) {
            return Err(PhotoError::MaskSize {
                path: source.to_path_buf(),
                mask: m.dimensions(),
                photo: (w, h),
            });
        }
        let m = GrayImage::from_fn(w, h, |x, y| binary(m.get_pixel(x, y)[0]));
        (m, ForegroundMethod::GivenMask)
    } else {
        check_rect(photo, rect, source)?;
        let mask = if nets.is_empty() {
            auto(photo, rect, source)?
        } else {
            learned::auto(photo, rect.map(Rect::corners), nets, detector, source)?
        };
        (
            mask,
            ForegroundMethod::Auto {
                rect: rect.is_some(),
                learned: !nets.is_empty(),
            },
        )
    };
    if mask.pixels().all(|p| p[0] == 0) {
        return Err(PhotoError::NoForeground {
            path: source.to_path_buf(),
            how: method.describe(),
        });
    }
    Ok(Foreground { mask, method })
}

impl ForegroundMethod {
    /// Where the mask came from, in words for the progress line and report.json.
    pub fn label(self) -> &'static str {
        match self {
            ForegroundMethod::Alpha => "the alpha channel",
            ForegroundMethod::GivenMask => "the given mask",
            ForegroundMethod::Auto {
                rect: true,
                learned: true,
            } => "automatic segmentation inside --rect (salient-object network and graph cut)",
            ForegroundMethod::Auto {
                rect: false,
                learned: true,
            } => "automatic segmentation (salient-object network and graph cut)",
            ForegroundMethod::Auto {
                rect: true,
                learned: false,
            } => "automatic segmentation inside --rect (graph cut)",
            ForegroundMethod::Auto {
                rect: false,
                learned: false,
            } => "automatic segmentation (graph cut)",
        }
    }

    /// Why a mask from this source is empty, as the end of an error sentence.
    fn describe(self) -> &'static str {
        match self {
            ForegroundMethod::Alpha => {
                "its alpha channel is fully transparent, so there is no foreground"
            }
            ForegroundMethod::GivenMask => {
                "the given mask is empty (no value reaches 128), so there is no foreground"
            }
            ForegroundMethod::Auto { rect: true, .. } => {
                "automatic segmentation found no foreground inside the rectangle; pass --mask"
            }
            ForegroundMethod::Auto { rect: false, .. } => {
                "automatic segmentation found no foreground; pass --rect around the animal, or --mask"
            }
        }
    }
}

/// A rectangle must lie inside the photo.
fn check_rect(photo: &RgbaImage, rect: Option<Rect>, source: &Path) -> Result<(), PhotoError> {
    let (w, h) = photo.dimensions();
    match rect {
        Some(r) if r.x.saturating_add(r.w) > w || r.y.saturating_add(r.h) > h => {
            Err(PhotoError::RectOutside {
                path: source.to_path_buf(),
                rect: r,
                w,
                h,
            })
        }
        _ => Ok(()),
    }
}

fn binary(v: u8) -> Luma<u8> {
    Luma([if v >= 128 { 255 } else { 0 }])
}

/// Share of the animal's box added on each side to make the zoomed region of the fine cut.
const ZOOM_MARGIN: f32 = 0.25;
/// Share of an automatically found animal's box added on each side before it is taken as
/// the fine cut's rectangle: the coarse cut loses thin legs and tails.
const AUTO_BOX_MARGIN: f32 = 0.1;
/// An automatic box is cut again, zoomed, only when that gains this factor in resolution.
const ZOOM_GAIN: f32 = 1.5;
/// Most fine passes of an automatic cut.
const AUTO_PASSES: usize = 3;
/// A fine pass is repeated while its box shrinks below this share of the last one's area
/// (the pass shed a blob of scene the coarse cut had joined to the animal). Not while it
/// grows: that brought back a DAVIS frame's lost legs (+0.016 on the mean) but let the
/// tabby cat's cut spread over the wall behind it, pass after pass, to the whole photo.
const SHED: f32 = 0.9;

/// Automatic segmentation, coarse to fine. The coarse pass looks at the whole photo
/// (inside any frame) for where the animal is: the user's rectangle, or the bounding box
/// of the most object-like automatic cut. The fine pass zooms on that box, so that a small
/// animal (a dog across a garden) is cut at the working resolution rather than as a few
/// dozen pixels, and runs GrabCut there from the box (an automatic box only when that
/// gains resolution: [`ZOOM_GAIN`]). An automatic box is re-taken from the
/// fine cut and cut again while it shrinks ([`SHED`]). The outline is then re-cut at the
/// photo's resolution.
fn auto(photo: &RgbaImage, rect: Option<Rect>, source: &Path) -> Result<GrayImage, PhotoError> {
    let (w, h) = photo.dimensions();
    let several = || PhotoError::SeveralAnimals {
        path: source.to_path_buf(),
    };
    let (grid, _, scale) = grid_of(photo, (0.0, 0.0, w as f32, h as f32));
    // Segment inside any uniform frame; the frame is background.
    let (fx0, fy0, fx1, fy1) = frame::interior(&grid);
    let inside = in_photo((fx0, fy0, fx1, fy1), (0.0, 0.0), scale);
    let mut animal = match rect {
        Some(r) => r.corners(),
        None => {
            let inner = Grid {
                w: fx1 - fx0,
                h: fy1 - fy0,
                lab: (fy0..fy1)
                    .flat_map(|y| grid.lab[y * grid.w + fx0..y * grid.w + fx1].iter().copied())
                    .collect(),
            };
            let cut = choose::best_cut(&inner, ROUNDS);
            if components::several_animals(&cut.fg, inner.w, inner.h) {
                return Err(several());
            }
            let fg = components::largest_filled(&cut.fg, inner.w, inner.h);
            let Some(b) = bounding_box(fg.iter().copied(), inner.w) else {
                return Ok(GrayImage::new(w, h));
            };
            let origin = (fx0 as f32 / scale, fy0 as f32 / scale);
            let animal = grown(in_photo(b, origin, scale), AUTO_BOX_MARGIN, inside);
            let zoomed = grown(animal, ZOOM_MARGIN, inside);
            let zoomed_scale =
                (WORK_SIDE as f32 / (zoomed.2 - zoomed.0).max(zoomed.3 - zoomed.1)).min(1.0);
            if zoomed_scale < ZOOM_GAIN * scale {
                // The animal fills the photo: a zoomed cut would see no more pixels, only
                // lose the saliency and centre priors (a tabby cat's cut then spread over
                // the wall behind it).
                let mut whole = vec![false; grid.w * grid.h];
                for (p, &f) in fg.iter().enumerate() {
                    whole[(fy0 + p / inner.w) * grid.w + fx0 + p % inner.w] = f;
                }
                let region = (0, 0, w, h);
                return Ok(finish(
                    photo,
                    &whole,
                    (grid.w, grid.h),
                    region,
                    scale,
                    cut.models.as_ref(),
                ));
            }
            animal
        }
    };
    let passes = if rect.is_some() { 1 } else { AUTO_PASSES };
    let mut pass = 0;
    loop {
        let (zoom, region, zscale) = grid_of(photo, grown(animal, ZOOM_MARGIN, inside));
        let origin = (region.0 as f32, region.1 as f32);
        let start = prior::from_rect(&zoom, in_grid(animal, origin, zscale));
        let cut = grabcut::grabcut(&zoom, &start, ROUNDS);
        if components::several_animals(&cut.fg, zoom.w, zoom.h) {
            return Err(several());
        }
        let fg = components::largest_filled(&cut.fg, zoom.w, zoom.h);
        pass += 1;
        let next = bounding_box(fg.iter().copied(), zoom.w)
            .map(|b| grown(in_photo(b, origin, zscale), AUTO_BOX_MARGIN, inside))
            .filter(|b| pass < passes && area(*b) < SHED * area(animal));
        match next {
            Some(b) => animal = b,
            None => {
                let dims = (zoom.w, zoom.h);
                return Ok(finish(
                    photo,
                    &fg,
                    dims,
                    region,
                    zscale,
                    cut.models.as_ref(),
                ));
            }
        }
    }
}

/// The photo-sized mask of a labelling `fg` of a `dims` grid over `region` (photo pixels
/// `(x, y, w, h)`) at `scale` grid pixels per photo pixel: upsampled into place, its
/// outline re-cut at the photo's resolution with the cut's colour `models`.
fn finish(
    photo: &RgbaImage,
    fg: &[bool],
    dims: (usize, usize),
    (ox, oy, rw, rh): (u32, u32, u32, u32),
    scale: f32,
    models: Option<&(gmm::Gmm, gmm::Gmm)>,
) -> GrayImage {
    let part = refine::upsample(fg, dims.0, dims.1, rw, rh);
    let mut mask = GrayImage::new(photo.width(), photo.height());
    imageops::replace(&mut mask, &part, i64::from(ox), i64::from(oy));
    if let Some(models) = models {
        let radius = (1.0 / scale).ceil() as usize + 1;
        refine::refine(
            &mut mask,
            &color::lab_pixels(photo.pixels()),
            models,
            radius,
        );
    }
    mask
}
