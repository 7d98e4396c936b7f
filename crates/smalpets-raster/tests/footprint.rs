//! Rendering finer than training: with the low-pass filter scaled to the training
//! pixel ([`eps2d_for`]), Gaussians smaller than a training pixel keep the footprint
//! training saw instead of showing as specks.

use glam::{Affine3A, Vec3};
use smalpets_core::camera::{Camera, Intrinsics};
use smalpets_raster::{EPS2D, Rasterizer, RenderOptions, eps2d_for};
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::rgb_to_sh_dc;

/// A wall of Gaussians a fifth of a training pixel wide, two to a training pixel each
/// way, black and white in a checkerboard: at the training size a smooth grey.
fn coat(train_pixel: f32, z: f32) -> Gaussians {
    let mut g = Gaussians::new(0);
    let step = 0.5 * train_pixel;
    for i in -40..40 {
        for j in -40..40 {
            let c = rgb_to_sh_dc(if (i + j) % 2 == 0 { 0.0 } else { 1.0 });
            g.push(
                [i as f32 * step, j as f32 * step, z],
                [(0.2 * train_pixel).ln(); 3],
                [1.0, 0.0, 0.0, 0.0],
                3.0,
                &[c; 3],
            );
        }
    }
    g
}

/// Mean and standard deviation of the green channel over the central `half`-wide square.
fn stats(rgb: &[f32], size: u32, half: u32) -> (f32, f32) {
    let c = size / 2;
    let v: Vec<f32> = (c - half..c + half)
        .flat_map(|y| (c - half..c + half).map(move |x| rgb[3 * (y * size + x) as usize + 1]))
        .collect();
    let mean = v.iter().sum::<f32>() / v.len() as f32;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / v.len() as f32;
    (mean, var.sqrt())
}

#[test]
fn renders_finer_than_training_keep_the_trained_footprint() {
    let z = 3.0;
    let camera =
        |size: u32| Camera::new(Intrinsics::from_fov_y(0.9, size, size), Affine3A::IDENTITY);
    let (train, fine) = (camera(32), camera(128));
    let at = Vec3::new(0.0, 0.0, z);
    let train_pixel = train.pixel_size_at(at).unwrap();
    let g = coat(train_pixel, z);
    let mut r = Rasterizer::default();
    let render = |r: &mut Rasterizer, cam: &Camera, eps2d: f32| {
        let opts = RenderOptions {
            eps2d,
            ..Default::default()
        };
        r.render(&g, cam, &opts).unwrap().rgb.clone()
    };
    let (trained_mean, trained_std) = stats(&render(&mut r, &train, EPS2D), 32, 8);
    let eps = eps2d_for(train_pixel, fine.pixel_size_at(at).unwrap());
    assert!((eps - 16.0 * EPS2D).abs() < 1e-3, "4x finer: {eps}");
    let (plain_mean, plain_std) = stats(&render(&mut r, &fine, EPS2D), 128, 32);
    let (kept_mean, kept_std) = stats(&render(&mut r, &fine, eps), 128, 32);
    // Training saw grey; the plain fine render is specks on the backdrop, the filtered
    // one the same grey.
    assert!(trained_std < 0.05, "trained {trained_mean} ± {trained_std}");
    assert!(plain_std > 0.1, "plain {plain_mean} ± {plain_std}");
    assert!(kept_std < 0.05, "kept {kept_mean} ± {kept_std}");
    assert!(
        (kept_mean - trained_mean).abs() < 0.05,
        "{kept_mean} vs {trained_mean}"
    );
    // Coarser than training, the filter is the usual one.
    assert_eq!(eps2d_for(train_pixel, 2.0 * train_pixel), EPS2D);
}
