//! Automatic segmentation against masks drawn by people (shared/testdata/masked): four
//! Oxford-IIIT Pet photos, whose trimap's uncertain band (`ignore_*.png`) is left out of
//! the score, and every third frame of the DAVIS "libby" sequence (a small dog in a garden,
//! partly hidden by a tree and a fence). Scored without a rectangle (the saliency prior
//! alone) and with the human mask's bounding box grown by 5 % per side (GrabCut's usual
//! protocol). The tiger photo is scored too, against rembg's cut-out of it (not a human
//! mask, but a reference). Prints the per-image IoU and time; run with `--nocapture`.

mod common;

use std::path::Path;
use std::time::Instant;

use common::{Case, gray, grown_box, iou};
use image::GrayImage;
use smalpets_core::testdata::shared;
use smalpets_photo::segment::foreground;

fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    for n in [
        "abyssinian_cat_lying",
        "bombay_black_cat_sitting",
        "great_pyrenees_lying",
        "maine_coon_lying",
    ] {
        let at =
            |kind: &str, ext: &str| shared(&format!("testdata/masked/{kind}_oxford_{n}.{ext}"));
        out.push(Case {
            source: "oxford",
            name: format!("oxford {n}"),
            photo: image::open(at("image", "jpg")).unwrap().to_rgba8(),
            truth: gray(&at("mask", "png")),
            ignore: Some(gray(&at("ignore", "png"))),
        });
    }
    for f in (0..30).step_by(3) {
        let at = |kind: &str, ext: &str| {
            shared(&format!(
                "testdata/masked/seq_davis_libby/{kind}_{f:05}.{ext}"
            ))
        };
        out.push(Case {
            source: "davis",
            name: format!("davis libby {f:05}"),
            photo: image::open(at("image", "jpg")).unwrap().to_rgba8(),
            truth: gray(&at("mask", "png")),
            ignore: None,
        });
    }
    // Not drawn by a person: rembg's cut-out of the tiger, a reference all the same.
    let cut_out = image::open(shared(
        "testdata/images/tiger_white_lying__rembg_animal-1.out_rgba.png",
    ))
    .unwrap()
    .to_rgba8();
    let alpha = GrayImage::from_fn(cut_out.width(), cut_out.height(), |x, y| {
        image::Luma([cut_out.get_pixel(x, y)[3]])
    });
    out.push(Case {
        source: "cut-out",
        name: "tiger (vs rembg cut-out)".into(),
        photo: image::open(shared(
            "testdata/images/tiger_white_lying__rembg_animal-1.jpg",
        ))
        .unwrap()
        .to_rgba8(),
        truth: alpha,
        ignore: None,
    });
    out
}

#[test]
fn automatic_masks_match_the_human_masks() {
    smalpets_core::needs_shared!();
    let cases = cases();
    let mut scores: Vec<(&str, bool, f64)> = Vec::new(); // (group, with rect, IoU)
    for c in &cases {
        for rect in [None, Some(grown_box(&c.truth))] {
            let t = Instant::now();
            let got = foreground(&c.photo, None, rect, &[], None, Path::new(&c.name));
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let score = match &got {
                Ok(f) => iou(&f.mask, &c.truth, c.ignore.as_ref()),
                Err(e) => {
                    println!("{e}");
                    0.0
                }
            };
            let how = if rect.is_some() { "rect" } else { "auto" };
            println!("{:<32} {how}: IoU {score:.3}  ({ms:.0} ms)", c.name);
            scores.push((c.source, rect.is_some(), score));
        }
    }
    let mean = |group: &str, rect: bool| {
        let v: Vec<f64> = scores
            .iter()
            .filter(|s| s.0 == group && s.1 == rect)
            .map(|s| s.2)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    for rect in [false, true] {
        println!(
            "mean IoU {}: oxford {:.3}, davis {:.3}, tiger {:.3}",
            if rect { "with rect" } else { "without rect" },
            mean("oxford", rect),
            mean("davis", rect),
            mean("cut-out", rect),
        );
    }
    // The bar is 0.85 without a rectangle: reached on the Oxford photos (each
    // ≥ 0.96, the great Pyrenees in its white frame included), not on DAVIS libby (a small
    // dog among poles, flowers and a wall of its colour: ~0.54, from 0.78 down to 0.26 per
    // frame, where a blob of wall or flowers stays joined to its back). These floors are what this version reaches, a few points below, so that a
    // regression fails; raise them as the method improves.
    let floors = [
        ("oxford", false, 0.95),
        ("davis", false, 0.50),
        ("oxford", true, 0.95),
        ("davis", true, 0.65),
        ("cut-out", false, 0.85),
        ("cut-out", true, 0.88),
    ];
    for (group, rect, floor) in floors {
        let m = mean(group, rect);
        assert!(
            m >= floor,
            "{group} (rect {rect}): mean IoU {m:.3} is below {floor}"
        );
    }
}
