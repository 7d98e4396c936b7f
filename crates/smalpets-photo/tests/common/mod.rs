//! The photos with masks drawn by people (shared/testdata/masked) and the IoU they are
//! scored with, for the segmentation tests.

#![allow(dead_code)] // each test crate uses its own part

use std::path::Path;

use image::{GrayImage, RgbaImage};
use smalpets_photo::segment::Rect;

/// One photo and its human mask (255 = animal); `ignore` marks the Oxford trimaps'
/// uncertain band, left out of the score.
pub struct Case {
    /// `oxford` or `davis` (the DAVIS single frames and the libby sequence); other
    /// references name their own.
    pub source: &'static str,
    pub name: String,
    pub photo: RgbaImage,
    pub truth: GrayImage,
    pub ignore: Option<GrayImage>,
}

pub fn gray(p: &Path) -> GrayImage {
    image::open(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .to_luma8()
}

/// Every photo of `masked` (the folder): its single photos and every frame of its sequences.
pub fn human_masked(masked: &Path) -> Vec<Case> {
    let mut out = Vec::new();
    let mut names: Vec<String> = std::fs::read_dir(masked)
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    names.sort();
    for file in &names {
        let Some(stem) = file
            .strip_prefix("image_")
            .and_then(|f| f.strip_suffix(".jpg"))
        else {
            continue;
        };
        let ignore = masked.join(format!("ignore_{stem}.png"));
        out.push(Case {
            source: if stem.starts_with("oxford") {
                "oxford"
            } else {
                "davis"
            },
            name: stem.to_string(),
            photo: image::open(masked.join(file)).unwrap().to_rgba8(),
            truth: gray(&masked.join(format!("mask_{stem}.png"))),
            ignore: ignore.exists().then(|| gray(&ignore)),
        });
    }
    for seq in names.iter().filter(|n| n.starts_with("seq_")) {
        let dir = masked.join(seq);
        let mut frames: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .filter_map(|e| e.file_name().into_string().ok())
            .filter(|n| n.starts_with("image_"))
            .collect();
        frames.sort();
        for f in frames {
            let stem = f.trim_start_matches("image_").trim_end_matches(".jpg");
            out.push(Case {
                source: "davis",
                name: format!("{seq}/{stem}"),
                photo: image::open(dir.join(&f)).unwrap().to_rgba8(),
                truth: gray(&dir.join(format!("mask_{stem}.png"))),
                ignore: None,
            });
        }
    }
    out
}

/// IoU of two binary masks over the pixels not marked in `ignore`.
pub fn iou(pred: &GrayImage, truth: &GrayImage, ignore: Option<&GrayImage>) -> f64 {
    let (mut inter, mut union) = (0u64, 0u64);
    for (i, (p, t)) in pred.pixels().zip(truth.pixels()).enumerate() {
        if ignore.is_some_and(|m| m.as_raw()[i] >= 128) {
            continue;
        }
        let (p, t) = (p[0] >= 128, t[0] >= 128);
        inter += u64::from(p && t);
        union += u64::from(p || t);
    }
    inter as f64 / union.max(1) as f64
}

/// The bounding box of `m`'s foreground, grown by 5 % of its size on each side.
pub fn grown_box(m: &GrayImage) -> Rect {
    let (w, h) = m.dimensions();
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for (x, y, p) in m.enumerate_pixels() {
        if p[0] >= 128 {
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
        }
    }
    let (mx, my) = ((x1 - x0) / 20, (y1 - y0) / 20);
    let (x0, y0) = (x0.saturating_sub(mx), y0.saturating_sub(my));
    let (x1, y1) = ((x1 + mx).min(w), (y1 + my).min(h));
    Rect {
        x: x0,
        y: y0,
        w: x1 - x0,
        h: y1 - y0,
    }
}
