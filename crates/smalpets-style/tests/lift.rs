//! Lifting edited views onto an avatar, scored against an edit made in 3D: the truth is
//! the avatar with its colours changed on the body (a hue shift, and a red patch on
//! the left flank), rendered into the views a user would edit. Lifted from those
//! views, the avatar must match the truth from views that were never edited; edits
//! that disagree between views must average, the same from every side.

use glam::Vec3;
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::surface_avatar;
use smalpets_smal::{BodyParams, quadruped};
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::{SH_C0, rgb_to_sh_dc};
use smalpets_style::lift::{LiftOptions, lift, write_views};
use smalpets_views::ViewSphere;
use smalpets_views::read_dataset;
use smalpets_views::splat_render::transformed;

fn dog() -> Avatar {
    let m = quadruped::builtin();
    let mut p = BodyParams::zeros(m);
    let mean = &m.family("dog").unwrap().mean;
    p.betas[..mean.len()].copy_from_slice(mean);
    let mut av = surface_avatar(m, &p, 5000, 11).unwrap();
    // Degree 1, as fitted avatars have: the view-dependent bands exist (and are zero).
    let g = &mut av.gaussians;
    g.sh =
        g.sh.chunks(3)
            .flat_map(|dc| dc.iter().copied().chain([0.0; 9]))
            .collect();
    g.sh_degree = 1;
    av
}

fn colour(g: &Gaussians, i: usize) -> Vec3 {
    let c = g.coeffs();
    Vec3::from_slice(&g.sh[3 * c * i..3 * c * i + 3]) * SH_C0 + Vec3::splat(0.5)
}

/// `av` with every Gaussian's colour replaced by `paint(position, colour)`.
fn painted(av: &Avatar, paint: impl Fn(Vec3, Vec3) -> Vec3) -> Avatar {
    let mut out = av.clone();
    let c = out.gaussians.coeffs();
    for i in 0..out.gaussians.len() {
        let p = Vec3::from_slice(&av.gaussians.means[3 * i..3 * i + 3]);
        let rgb = paint(p, colour(&av.gaussians, i));
        for k in 0..3 {
            out.gaussians.sh[3 * c * i + k] = rgb_to_sh_dc(rgb[k]);
        }
    }
    out
}

/// An image editor's hue shift: HSV hue turned by `deg`, saturation and value kept.
/// Not linear in RGB, so it does not commute with the blending of Gaussians; it does
/// commute with scaling, so premultiplied colour may be shifted as it is.
fn hue_shift(rgb: [f32; 3], deg: f32) -> [f32; 3] {
    let [r, g, b] = rgb.map(|v| v.clamp(0.0, 1.0));
    let (max, min) = (r.max(g).max(b), r.min(g).min(b));
    let d = max - min;
    if d <= 0.0 {
        return [r, g, b];
    }
    let h = if max == r {
        ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        (b - r) / d + 2.0
    } else {
        (r - g) / d + 4.0
    };
    let h = (h + deg / 60.0).rem_euclid(6.0);
    let x = d * (1.0 - ((h % 2.0) - 1.0).abs());
    let (r1, g1, b1) = match h as u32 {
        0 => (d, x, 0.0),
        1 => (x, d, 0.0),
        2 => (0.0, d, x),
        3 => (0.0, x, d),
        4 => (x, 0.0, d),
        _ => (d, 0.0, x),
    };
    [r1 + min, g1 + min, b1 + min]
}

const HUE: f32 = 60.0;

/// Mean PSNR of `a` against `b` (both in the views' frame) from `cams`, `b`'s render
/// passed through `edit` first.
fn psnr(
    a: &Gaussians,
    b: &Gaussians,
    cams: &[smalpets_core::camera::Camera],
    edit: impl Fn([f32; 3]) -> [f32; 3],
) -> f32 {
    let mut r = smalpets_raster::Rasterizer::default();
    let opts = smalpets_raster::RenderOptions::default();
    let mut total = 0.0;
    for cam in cams {
        let x = r.render(a, cam, &opts).unwrap().rgb.clone();
        let y: Vec<f32> = r
            .render(b, cam, &opts)
            .unwrap()
            .rgb
            .chunks(3)
            .flat_map(|p| edit([p[0], p[1], p[2]]))
            .collect();
        let mse = x
            .iter()
            .zip(&y)
            .map(|(p, q)| (p.clamp(0.0, 1.0) - q.clamp(0.0, 1.0)).powi(2) as f64)
            .sum::<f64>()
            / x.len() as f64;
        total += -10.0 * mse.log10() as f32;
    }
    total / cams.len() as f32
}

fn opts() -> LiftOptions {
    LiftOptions {
        iterations: 400,
        size: 96,
        ..LiftOptions::default()
    }
}

#[test]
fn a_hue_shift_and_a_painted_patch_lift_onto_views_never_edited() {
    // The patch is painted on the body (seen in several views, as a user paints it
    // view by view); the hue shift is made on the images, as an editor makes it.
    let av = dog();
    // The flank's patch: a sphere on the left side (+y) of the torso.
    let (lo, hi) = av.gaussians.means.chunks(3).fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(l, h), p| (l.min(Vec3::from_slice(p)), h.max(Vec3::from_slice(p))),
    );
    let centre = Vec3::new(0.5 * (lo.x + hi.x), hi.y, 0.5 * (lo.z + hi.z) + 0.05);
    let radius = 0.12 * (hi - lo).max_element();
    let truth = painted(&av, |p, rgb| {
        if p.distance(centre) < radius {
            Vec3::new(0.9, 0.1, 0.1)
        } else {
            rgb
        }
    });
    let tmp = tempfile::tempdir().unwrap();
    let edited = tmp.path().join("edited");
    write_views(&truth, "truth".as_ref(), 12, 0, 96, &edited, &|| {}).unwrap();
    for i in 0..12 {
        let path = edited.join(format!("images/r_{i:04}.png"));
        let mut img = image::open(&path).unwrap().to_rgba8();
        for p in img.pixels_mut() {
            let s = hue_shift([p[0], p[1], p[2]].map(|v| v as f32 / 255.0), HUE);
            for c in 0..3 {
                p[c] = (s[c] * 255.0 + 0.5) as u8;
            }
        }
        img.save(&path).unwrap();
    }
    let (lifted, report) = lift(&av, &edited, &opts(), &|_, _| {}).unwrap();
    println!("{report:?}");
    assert_eq!(report.edited.len(), 12);
    assert!(report.psnr_after > report.psnr_before + 5.0);
    assert_eq!(lifted.means, av.gaussians.means, "geometry moved");

    // Views never edited: another band of directions, through the same frame.
    let m = read_dataset(&edited)
        .unwrap()
        .normalized_from_asset
        .unwrap();
    let held = ViewSphere {
        count: 7,
        size: 96,
        elevation_deg: (-5.0, 50.0),
        ..ViewSphere::default()
    }
    .cameras();
    let t = |g: &Gaussians| transformed(g, m);
    let shift = |p| hue_shift(p, HUE);
    let (before, after) = (
        psnr(&t(&av.gaussians), &t(&truth.gaussians), &held, shift),
        psnr(&t(&lifted), &t(&truth.gaussians), &held, shift),
    );
    println!(
        "held-out PSNR against the edited truth: {before:.2} dB unedited, {after:.2} dB lifted"
    );
    assert!(after > 30.0, "held-out PSNR {after:.2} dB");
    assert!(after > before + 8.0);
    // The patch is on the body: its Gaussians take the patch's edited colour, those
    // away from it their own colour edited.
    let want = |rgb: Vec3| Vec3::from(hue_shift(rgb.to_array(), HUE));
    let (mut inside, mut far) = (Vec::new(), Vec::new());
    for i in 0..lifted.len() {
        let p = Vec3::from_slice(&lifted.means[3 * i..3 * i + 3]);
        let got = colour(&lifted, i);
        if p.distance(centre) < 0.7 * radius {
            inside.push(got.distance(want(Vec3::new(0.9, 0.1, 0.1))));
        } else if p.distance(centre) > 1.5 * radius {
            far.push(got.distance(want(colour(&av.gaussians, i))));
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    println!(
        "colour error: on the patch {:.3} ({} Gaussians), away from it {:.3}",
        mean(&inside),
        inside.len(),
        mean(&far)
    );
    assert!(inside.len() > 20 && mean(&inside) < 0.15 && mean(&far) < 0.1);
}

#[test]
fn edits_that_disagree_are_averaged_not_baked_as_view_dependent_streaks() {
    let av = dog();
    let red = painted(&av, |_, _| Vec3::new(0.9, 0.1, 0.1));
    let blue = painted(&av, |_, _| Vec3::new(0.1, 0.1, 0.9));
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    write_views(&red, "red".as_ref(), 10, 0, 96, &a, &|| {}).unwrap();
    write_views(&blue, "blue".as_ref(), 10, 0, 96, &b, &|| {}).unwrap();
    // Every other view was painted blue instead of red.
    for i in (1..10).step_by(2) {
        let name = format!("images/r_{i:04}.png");
        std::fs::copy(b.join(&name), a.join(&name)).unwrap();
    }
    let (lifted, _) = lift(&av, &a, &opts(), &|_, _| {}).unwrap();
    assert_eq!(lifted.sh_degree, av.gaussians.sh_degree);
    assert!(
        lifted
            .sh
            .chunks(3 * lifted.coeffs())
            .all(|s| s[3..].iter().all(|x| *x == 0.0)),
        "view-dependent bands were given colour"
    );
    // Over the Gaussians the views reached (the others keep their own colour).
    let (mut r, mut g, mut bl, mut n) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..lifted.len() {
        let c = colour(&lifted, i);
        if c.distance(colour(&av.gaussians, i)) > 0.1 {
            (r, g, bl, n) = (r + c.x, g + c.y, bl + c.z, n + 1.0);
        }
    }
    println!("{n} of {} Gaussians recoloured", lifted.len());
    assert!(n > 0.6 * lifted.len() as f32);
    let (r, g, bl) = (r / n, g / n, bl / n);
    println!("mean colour {r:.3} {g:.3} {bl:.3}");
    assert!(
        (r - bl).abs() < 0.08,
        "not averaged: red {r:.3}, blue {bl:.3}"
    );
    assert!((0.35..0.65).contains(&r) && g < 0.25);
}
