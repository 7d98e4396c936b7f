//! The foreground's sources in their order of trust (alpha, then a given mask, then
//! automatic segmentation) and its refusals: a mask of another size, a photo too small,
//! a photo with nothing in it, two animals, rectangles that do not parse or leave the photo.

use std::path::Path;

use image::{GrayImage, Luma, Rgba, RgbaImage};
use smalpets_core::testdata::shared;
use smalpets_photo::PhotoError;
use smalpets_photo::segment::{ForegroundMethod, Rect, foreground};

fn rgba(rel: &str) -> RgbaImage {
    image::open(shared(rel)).unwrap().to_rgba8()
}

/// A photo-like synthetic scene: a noisy green-grey ground with brown discs on it.
fn discs(w: u32, h: u32, centres: &[(f32, f32)], r: f32) -> (RgbaImage, GrayImage) {
    let inside = |x: u32, y: u32| {
        centres
            .iter()
            .any(|&(cx, cy)| (x as f32 - cx).powi(2) + (y as f32 - cy).powi(2) < r * r)
    };
    let photo = RgbaImage::from_fn(w, h, |x, y| {
        let n = ((x * 31 + y * 17) % 11) as u8;
        if inside(x, y) {
            Rgba([140 + n, 90 + n, 50, 255])
        } else {
            Rgba([90 + n, 110 + n, 95, 255])
        }
    });
    let truth = GrayImage::from_fn(w, h, |x, y| Luma([if inside(x, y) { 255 } else { 0 }]));
    (photo, truth)
}

fn agreement(a: &GrayImage, b: &GrayImage) -> f64 {
    let same = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| p[0] == q[0])
        .count();
    same as f64 / a.len() as f64
}

#[test]
fn a_real_alpha_channel_is_the_mask() {
    smalpets_core::needs_shared!();
    for rel in [
        "testdata/images/dog_cartoon_cg__threestudio_dog1_rgba.png",
        "testdata/images/tiger_white_lying__rembg_animal-1.out_rgba.png",
    ] {
        let photo = rgba(rel);
        let f = foreground(&photo, None, None, &[], None, Path::new(rel)).unwrap();
        assert_eq!(f.method, ForegroundMethod::Alpha);
        for (m, p) in f.mask.pixels().zip(photo.pixels()) {
            assert_eq!(m[0], if p[3] >= 128 { 255 } else { 0 }, "{rel}");
        }
        let fg = f.mask.pixels().filter(|p| p[0] == 255).count() as f64 / f.mask.len() as f64;
        assert!(
            (0.05..0.95).contains(&fg),
            "{rel}: foreground fraction {fg}"
        );
    }
}

#[test]
fn a_given_mask_is_used_when_the_photo_is_opaque_and_alpha_wins_over_it() {
    let (photo, truth) = discs(96, 64, &[(48.0, 32.0)], 16.0);
    // A grey mask (values 1..=254) is binarised at one half.
    let soft = GrayImage::from_fn(96, 64, |x, y| {
        Luma([if truth.get_pixel(x, y)[0] > 0 {
            200
        } else {
            30
        }])
    });
    let f = foreground(&photo, Some(&soft), None, &[], None, Path::new("discs.png")).unwrap();
    assert_eq!(f.method, ForegroundMethod::GivenMask);
    assert_eq!(f.mask, truth);

    let mut cut_out = photo.clone();
    for (x, _, p) in cut_out.enumerate_pixels_mut() {
        p[3] = if x < 48 { 255 } else { 0 };
    }
    let f = foreground(
        &cut_out,
        Some(&soft),
        None,
        &[],
        None,
        Path::new("cut_out.png"),
    )
    .unwrap();
    assert_eq!(f.method, ForegroundMethod::Alpha);
    assert!(
        f.mask
            .enumerate_pixels()
            .all(|(x, _, p)| (p[0] == 255) == (x < 48))
    );

    // Translucent everywhere (alpha ≥ 128) is no cut-out: the given mask is used.
    let mut veiled = photo.clone();
    veiled.pixels_mut().for_each(|p| p[3] = 200);
    let f = foreground(
        &veiled,
        Some(&soft),
        None,
        &[],
        None,
        Path::new("veiled.png"),
    )
    .unwrap();
    assert_eq!(f.method, ForegroundMethod::GivenMask);
    // Fully transparent: an alpha channel with nothing in it.
    veiled.pixels_mut().for_each(|p| p[3] = 0);
    let e = foreground(
        &veiled,
        Some(&soft),
        None,
        &[],
        None,
        Path::new("ghost.png"),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("ghost.png: its alpha channel is fully transparent"),
        "{e}"
    );
}

#[test]
fn automatic_segmentation_finds_one_disc_with_and_without_a_rectangle() {
    let (photo, truth) = discs(160, 120, &[(85.0, 55.0)], 30.0);
    for rect in [
        None,
        Some(Rect {
            x: 45,
            y: 15,
            w: 80,
            h: 80,
        }),
    ] {
        let f = foreground(&photo, None, rect, &[], None, Path::new("disc.png")).unwrap();
        assert_eq!(
            f.method,
            ForegroundMethod::Auto {
                rect: rect.is_some(),
                learned: false,
            }
        );
        let a = agreement(&f.mask, &truth);
        assert!(a > 0.99, "rect {rect:?}: {a}");
    }
}

#[test]
fn two_separate_animals_are_refused() {
    let (photo, _) = discs(200, 100, &[(50.0, 50.0), (150.0, 50.0)], 22.0);
    let e = foreground(&photo, None, None, &[], None, Path::new("two.png")).unwrap_err();
    assert!(matches!(e, PhotoError::SeveralAnimals { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.starts_with("two.png: ") && msg.contains("more than one animal"),
        "{msg}"
    );
}

#[test]
fn bad_input_gets_a_sentence_naming_the_photo() {
    let (photo, _) = discs(96, 64, &[(48.0, 32.0)], 16.0);
    let other = GrayImage::new(64, 96);
    let e = foreground(&photo, Some(&other), None, &[], None, Path::new("cat.jpg")).unwrap_err();
    assert!(matches!(e, PhotoError::MaskSize { .. }));
    assert_eq!(
        e.to_string(),
        "cat.jpg: the given mask is 64×96 px but the photo is 96×64 px; the mask must have the photo's size"
    );

    let tiny = RgbaImage::from_pixel(20, 64, Rgba([9, 9, 9, 255]));
    let e = foreground(&tiny, None, None, &[], None, Path::new("tiny.png")).unwrap_err();
    assert!(
        matches!(e, PhotoError::TooSmall { w: 20, h: 64, .. }),
        "{e}"
    );

    let uniform = RgbaImage::from_pixel(64, 48, Rgba([120, 130, 140, 255]));
    let e = foreground(&uniform, None, None, &[], None, Path::new("wall.png")).unwrap_err();
    assert!(matches!(e, PhotoError::NoForeground { .. }), "{e}");
    assert!(
        e.to_string()
            .starts_with("wall.png: automatic segmentation found no foreground")
    );

    let empty = GrayImage::new(96, 64);
    let e = foreground(&photo, Some(&empty), None, &[], None, Path::new("cat.jpg")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("cat.jpg: the given mask is empty"),
        "{e}"
    );

    let e = foreground(
        &photo,
        None,
        Some(Rect {
            x: 50,
            y: 0,
            w: 50,
            h: 10,
        }),
        &[],
        None,
        Path::new("cat.jpg"),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "cat.jpg: the rectangle 50,0,50,10 reaches outside the 96×64 px photo"
    );
}

#[test]
fn rectangles_parse_from_x_y_w_h() {
    assert_eq!(
        "10, 20,30,40".parse::<Rect>().unwrap(),
        Rect {
            x: 10,
            y: 20,
            w: 30,
            h: 40
        }
    );
    for bad in ["1,2,3", "1,2,3,4,5", "a,b,c,d", "0,0,0,5", "-1,0,4,4", ""] {
        let e = bad.parse::<Rect>().unwrap_err();
        assert!(e.to_string().contains("is not a rectangle"), "{bad}: {e}");
    }
}
