//! Gaussians that no training view shows, recoloured from the ones around them.
//!
//! A Gaussian hidden in every training view (in the armpit of a sitting dog, between a
//! folded haunch and the belly, inside the body) never receives a colour gradient, so
//! it keeps whatever colour initialisation or densification gave it. The views do not
//! care; a motion does: the husky's front leg lifts in `give_paw` and a patch of dark
//! speckle opens at the armpit. After Stage II, every Gaussian whose summed blending
//! weight over the training views is below [`SEEN_PIXELS`] takes the colour of its
//! nearest seen neighbours, and loses its view-dependent bands (nothing measured them).
//!
//! The blending weight comes from the rasterizer's own backward pass: with every SH
//! coefficient zero the colour is 0.5 everywhere (no clamp), and the gradient of the
//! image sum with respect to a Gaussian's band-0 coefficient is `SH_C0 · Σ_pixels α T`,
//! its visible coverage in pixels.

use glam::Vec3;
use kiddo::SquaredEuclidean;
use smalpets_raster::{ImageGrads, Rasterizer, RenderOptions};
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::SH_C0;

use crate::data::TrainData;

/// Visible coverage, in training-view pixels summed over every training view, below
/// which a Gaussian counts as unseen. On the SPAR3D husky (88 views at 128 px) a third
/// of the 63k Gaussians are below 0.3 pixels, under the coat or in folds; recolouring
/// them moves the held-out PSNR by −0.003 dB, and clears the armpit speckle of
/// `give_paw`. At 1 pixel it is half of them, −0.08 dB: those are still drawn.
pub const SEEN_PIXELS: f32 = 0.3;
/// Seen Gaussians an unseen one takes its colour from (see [`recolour_unseen`]).
const NEIGHBOURS: usize = 8;

/// What [`recolour_unseen`] did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UnseenReport {
    /// Gaussians below [`SEEN_PIXELS`] of coverage.
    pub unseen: usize,
    /// Of those, how many took a neighbour colour (all of them unless nothing was seen).
    pub recoloured: usize,
    pub seen_pixels: f32,
}

/// Each Gaussian's visible coverage in pixels, summed over the training views of
/// `data` (each view once).
pub fn coverage(g: &Gaussians, data: &TrainData, eps2d: f32) -> Result<Vec<f32>, crate::FitError> {
    let mut grey = g.clone();
    grey.sh.iter_mut().for_each(|c| *c = 0.0);
    let opts = RenderOptions {
        eps2d,
        sh_degree: Some(0),
        ..Default::default()
    };
    let stride = 3 * g.coeffs();
    let mut total = vec![0.0f32; g.len()];
    let mut raster = Rasterizer::default();
    let mut ones = Vec::new();
    for i in data.train_indices() {
        let cam = &data.views[i].camera;
        let out = raster.render_differentiable(&grey, cam, &opts)?;
        ones.resize(out.rgb.len(), 1.0);
        let grads = raster.backward(
            &grey,
            cam,
            &ImageGrads {
                v_rgb: &ones,
                v_alpha: None,
                v_depth: None,
            },
        )?;
        for (t, v) in total.iter_mut().zip(grads.v_sh.chunks_exact(stride)) {
            *t += (v[0] + v[1] + v[2]) / (3.0 * SH_C0);
        }
    }
    Ok(total)
}

/// Gives every Gaussian of `g` whose coverage over the training views is below
/// [`SEEN_PIXELS`] the coverage-weighted band-0 colour of its eight nearest seen
/// Gaussians, and zeroes its higher bands.
pub fn recolour_unseen(
    g: &mut Gaussians,
    data: &TrainData,
    eps2d: f32,
) -> Result<UnseenReport, crate::FitError> {
    let seen = coverage(g, data, eps2d)?;
    let unseen: Vec<usize> = (0..g.len()).filter(|&i| seen[i] < SEEN_PIXELS).collect();
    let mut report = UnseenReport {
        unseen: unseen.len(),
        recoloured: 0,
        seen_pixels: SEEN_PIXELS,
    };
    let mut tree: kiddo::KdTree<f32, 3> = kiddo::KdTree::with_capacity(g.len());
    for (i, m) in g.means.chunks_exact(3).enumerate() {
        if seen[i] >= SEEN_PIXELS {
            tree.add(&[m[0], m[1], m[2]], i as u64);
        }
    }
    if tree.size() == 0 {
        return Ok(report);
    }
    let stride = 3 * g.coeffs();
    for &i in &unseen {
        let p = Vec3::from_slice(&g.means[3 * i..3 * i + 3]);
        let (mut sum, mut wsum) = (Vec3::ZERO, 0.0f32);
        for nb in tree.nearest_n::<SquaredEuclidean>(&p.to_array(), NEIGHBOURS) {
            let k = nb.item as usize;
            // Nearer and better-seen neighbours count more; the cap keeps one
            // face-on Gaussian from outvoting the rest.
            let w = seen[k].min(16.0 * SEEN_PIXELS) / (nb.distance + 1e-12).sqrt();
            sum += w * Vec3::from_slice(&g.sh[k * stride..k * stride + 3]);
            wsum += w;
        }
        let row = &mut g.sh[i * stride..(i + 1) * stride];
        row.iter_mut().for_each(|c| *c = 0.0);
        row[..3].copy_from_slice(&(sum / wsum.max(1e-12)).to_array());
        report.recoloured += 1;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::View;
    use smalpets_core::camera::{Camera, Intrinsics};
    use smalpets_splat::gaussians::rgb_to_sh_dc;

    /// A red opaque wall of Gaussians in the x = 0 plane, seen from +x, with one green
    /// Gaussian hidden behind it and one blue Gaussian beside the wall in plain view.
    fn scene() -> (Gaussians, TrainData) {
        let mut g = Gaussians::new(1);
        let colour = |r: f32, gr: f32, b: f32| {
            let mut sh = vec![0.0; 12];
            sh[..3].copy_from_slice(&[rgb_to_sh_dc(r), rgb_to_sh_dc(gr), rgb_to_sh_dc(b)]);
            sh[3..].iter_mut().for_each(|c| *c = 0.1);
            sh
        };
        for y in -4..=4 {
            for z in -4..=4 {
                let p = [0.0, y as f32 * 0.05, z as f32 * 0.05];
                g.push(
                    p,
                    [-3.0; 3],
                    [1.0, 0.0, 0.0, 0.0],
                    6.0,
                    &colour(0.9, 0.1, 0.1),
                );
            }
        }
        g.push(
            [-0.1, 0.0, 0.0],
            [-3.5; 3],
            [1.0, 0.0, 0.0, 0.0],
            6.0,
            &colour(0.1, 0.9, 0.1),
        );
        g.push(
            [0.0, 0.5, 0.0],
            [-3.5; 3],
            [1.0, 0.0, 0.0, 0.0],
            6.0,
            &colour(0.1, 0.1, 0.9),
        );
        let camera = Camera::look_at(
            Intrinsics::from_fov_y(0.8, 48, 48),
            glam::Vec3::new(2.0, 0.0, 0.0),
            glam::Vec3::ZERO,
            glam::Vec3::Z,
        );
        let view = View {
            camera,
            rgb_premul: vec![0.0; 3 * 48 * 48],
            alpha: vec![0.0; 48 * 48],
        };
        let data = TrainData {
            views: vec![view],
            train: vec![0, 0],
            test: vec![],
        };
        (g, data)
    }

    #[test]
    fn a_hidden_gaussian_takes_the_colour_of_the_wall_in_front_of_it() {
        let (mut g, data) = scene();
        let before = g.clone();
        let n = g.len();
        let cover = coverage(&g, &data, 0.3).unwrap();
        assert!(cover[n - 2] < 0.01, "hidden: {}", cover[n - 2]);
        assert!(cover[n - 1] > 1.0, "in view: {}", cover[n - 1]);
        let report = recolour_unseen(&mut g, &data, 0.3).unwrap();
        let stride = 3 * g.coeffs();
        let hidden = &g.sh[(n - 2) * stride..(n - 1) * stride];
        let red = rgb_to_sh_dc(0.9);
        assert!((hidden[0] - red).abs() < 0.05 * red.abs(), "{hidden:?}");
        assert!(hidden[3..].iter().all(|&c| c == 0.0), "bands cleared");
        // Every Gaussian a view shows keeps its colour; the report counts the rest.
        let changed: Vec<usize> = (0..n)
            .filter(|&i| {
                g.sh[i * stride..(i + 1) * stride] != before.sh[i * stride..(i + 1) * stride]
            })
            .collect();
        assert!(changed.contains(&(n - 2)) && !changed.contains(&(n - 1)));
        assert!(changed.iter().all(|&i| cover[i] < SEEN_PIXELS));
        assert_eq!(report.recoloured, changed.len());
        assert_eq!(
            report.unseen,
            cover.iter().filter(|&&c| c < SEEN_PIXELS).count()
        );
    }
}
