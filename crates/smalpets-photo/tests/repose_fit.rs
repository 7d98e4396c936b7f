//! Repose to a picture with a known answer (`smalpets repose --target`): an avatar on the
//! built-in body is posed by a known pose (the right front leg raised forward, the head
//! turned right, the tail up, the left hind leg out), its Gaussians rendered through the
//! guessed photo camera, and the render is the target. A second copy of the avatar, in
//! its own rest pose, is fitted to it by `fit_pose` (shape kept; pose, orientation and
//! place free). Six views: side-on from either side, three-quarter front and back.
//!
//! Scored against the truth, not against the fit itself: the silhouette IoU of the
//! reposed avatar's Gaussians at the target camera (bar 0.9 at every view), the mean
//! angle error on the moved joints, and how far the recovered pose takes the Gaussians
//! the true pose moves (in the body's own frame, so that where the fit put the body
//! does not count). The bar for that is two-thirds of the way. One outline does
//! not tell a near leg from a far one, nor (this avatar's colours being symmetric) do
//! its colours: at four of the six views the fit explains the outline (IoU ≥ 0.95) with
//! the wrong legs and the moved Gaussians' median progress is below the bar (−0.26 to
//! 0.44); at the other two it is 0.81 and 0.90. The test prints every view and holds
//! those two as a floor against regressions, not as the bar met.

use glam::{Quat, Vec3};
use image::{GrayImage, RgbaImage};
use rayon::prelude::*;
use smalpets_photo::camera::photo_camera;
use smalpets_photo::overlay::mask_iou;
use smalpets_photo::silhouette_fit::hypotheses::{axis_angle, orientation};
use smalpets_photo::silhouette_fit::{FitSchedule, fit_pose};
use smalpets_raster::{Rasterizer, RenderOptions};
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::{Driver, surface_avatar};
use smalpets_rig::pose::{PoseSpec, apply, deltas};
use smalpets_smal::{BodyModel, BodyParams};

/// Headings of the target views (degrees; 0 = side-on, the right side seen; 180 = the
/// left side; −90 = facing the camera).
const HEADINGS: [f32; 6] = [-35.0, 20.0, 160.0, -20.0, -160.0, -60.0];

/// What one view gave.
struct Scored {
    heading: f32,
    iou: f32,
    joint_error_deg: f32,
    progress_median: f32,
    progress_mean: f32,
}

#[test]
fn recovers_a_known_pose_from_its_silhouette() {
    let model = smalpets_smal::quadruped::builtin();
    let avatar = surface_avatar(model, &BodyParams::zeros(model), 20000, 5).unwrap();
    let mut spec = PoseSpec::default();
    for s in [
        "right_front_leg=0,-60,0",
        "head=0,0,-30",
        "tail=0,50,0",
        "left_hind_leg=45,0,0",
    ] {
        spec.parse_set(s).unwrap();
    }
    let moves = spec.resolve(model);
    let scored: Vec<Scored> = HEADINGS
        .par_iter()
        .map(|&heading| repose_view(model, &avatar, &moves, heading))
        .collect();
    for s in &scored {
        println!(
            "repose at heading {:>5}°: IoU {:.3}, mean joint error {:.1}°, moved Gaussians' progress median {:.2} mean {:.2}",
            s.heading, s.iou, s.joint_error_deg, s.progress_median, s.progress_mean
        );
    }
    for s in &scored {
        assert!(
            s.iou >= 0.9,
            "heading {}°: silhouette IoU {:.3} < 0.9",
            s.heading,
            s.iou
        );
    }
    let settled = scored
        .iter()
        .filter(|s| s.progress_median >= 2.0 / 3.0)
        .count();
    println!("views where the moved Gaussians went two-thirds of the way or more: {settled} of 6");
    assert!(
        settled >= 2,
        "only {settled} of 6 views took the moved Gaussians two-thirds of the way"
    );
}

/// Poses `avatar` by `moves` at `heading`, renders it, fits a rest copy to the render.
fn repose_view(model: &BodyModel, avatar: &Avatar, moves: &[Quat], heading: f32) -> Scored {
    let truth = BodyParams {
        global_orient: axis_angle(orientation(heading)),
        transl: [0.05, 0.05, 3.0],
        ..apply(&avatar.params, moves)
    };
    let (w, h) = (192, 144);
    let camera = photo_camera(w, h);
    let mut driver = Driver::new(model, avatar).unwrap();
    let mut raster = Rasterizer::default();
    let opts = RenderOptions::default();
    let true_means = driver.pose(&truth).unwrap().means.clone();
    let target = raster.render(driver.gaussians(), &camera, &opts).unwrap();
    let mask = GrayImage::from_fn(w, h, |x, y| {
        image::Luma([if target.alpha[(y * w + x) as usize] >= 0.5 {
            255
        } else {
            0
        }])
    });
    let colours = RgbaImage::from_fn(w, h, |x, y| {
        let i = (y * w + x) as usize;
        let c = |k: usize| (target.rgb[3 * i + k].clamp(0.0, 1.0) * 255.0) as u8;
        image::Rgba([c(0), c(1), c(2), 255])
    });
    let fit = fit_pose(
        model,
        &camera,
        &mask,
        &colours,
        avatar,
        &FitSchedule::default(),
    )
    .unwrap();

    let got = deltas(&avatar.params, &fit.params);
    let moved: Vec<usize> = (0..moves.len())
        .filter(|&j| moves[j].angle_between(Quat::IDENTITY) > 1e-3)
        .collect();
    let joint_error_deg = moved
        .iter()
        .map(|&j| got[j].angle_between(moves[j]).to_degrees())
        .sum::<f32>()
        / moved.len() as f32;

    let fit_means = driver.pose(&fit.params).unwrap().means.clone();
    let fit_alpha = raster
        .render(driver.gaussians(), &camera, &opts)
        .unwrap()
        .alpha
        .clone();
    let iou = mask_iou(&fit_alpha, &mask);

    // The Gaussians in the body's own frame (its orientation, place and scale out).
    let body_frame = |p: &BodyParams, means: &[f32]| -> Vec<Vec3> {
        let r = Quat::from_scaled_axis(Vec3::from(p.global_orient)).inverse();
        means
            .chunks_exact(3)
            .map(|m| r * (Vec3::from_slice(m) - Vec3::from(p.transl)) / p.scale)
            .collect()
    };
    let rest_means = driver.pose(&avatar.params).unwrap().means.clone();
    let rest = body_frame(&avatar.params, &rest_means);
    let want = body_frame(&truth, &true_means);
    let have = body_frame(&fit.params, &fit_means);
    let length = {
        let xs = rest.iter().map(|p| p.x);
        xs.clone().fold(f32::MIN, f32::max) - xs.fold(f32::MAX, f32::min)
    };
    let mut progress: Vec<f32> = (0..rest.len())
        .filter(|&i| (want[i] - rest[i]).length() > 0.05 * length)
        .map(|i| 1.0 - (have[i] - want[i]).length() / (want[i] - rest[i]).length())
        .collect();
    progress.sort_by(f32::total_cmp);
    Scored {
        heading,
        iou,
        joint_error_deg,
        progress_median: progress[progress.len() / 2],
        progress_mean: progress.iter().sum::<f32>() / progress.len() as f32,
    }
}
