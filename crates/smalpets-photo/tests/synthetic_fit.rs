//! The silhouette fit on a case with a known answer: the built-in body with a dog of
//! longer legs and a shorter body than the dog family's mean (one prior σ each), posed
//! at a known heading and place, rendered as a mask through the guessed photo camera.
//! The fit starts from the family mean and from four headings; it must find the
//! heading and orientation (within 12°), match the silhouette (IoU > 0.85 at 96 px,
//! where the legs are 2–3 px wide) and move β towards the truth.

use glam::{Mat3, Quat, Vec3};
use image::GrayImage;
use smalpets_photo::camera::photo_camera;
use smalpets_photo::silhouette_fit::hypotheses::{axis_angle, orientation};
use smalpets_photo::silhouette_fit::{FitSchedule, fit_body};
use smalpets_photo::texture::depth_buffer;
use smalpets_smal::{BodyParams, Lbs};

/// A side view turned 20° towards the camera.
const TRUTH_HEADING: f32 = 160.0;

#[test]
fn recovers_a_known_orientation_and_shape() {
    let model = smalpets_smal::quadruped::builtin();
    let dog = model.family("dog").expect("built-in dog family");
    let truth_rot = orientation(TRUTH_HEADING);
    let mut truth_betas = dog.mean.clone();
    truth_betas[0] += 1.0;
    truth_betas[1] -= 1.0;
    let truth = BodyParams {
        betas: truth_betas.clone(),
        global_orient: axis_angle(truth_rot),
        transl: [0.1, 0.05, 3.2],
        ..BodyParams::zeros(model)
    };
    let verts = Lbs::new().forward(model, &truth).unwrap().verts.clone();
    let (w, h) = (120, 90);
    let camera = photo_camera(w, h);
    let z = depth_buffer(&verts, &model.faces, &camera);
    let mask = GrayImage::from_fn(w, h, |x, y| {
        image::Luma([if z[(y * w + x) as usize].is_finite() {
            255
        } else {
            0
        }])
    });
    let schedule = FitSchedule {
        coarse_size: 64,
        fine_size: 96,
        coarse_iters: 40,
        fine_iters: 80,
        offset_iters: 0,
        headings_deg: vec![0.0, 180.0, 45.0, -90.0],
        poses: vec!["stand".into(), "sit".into()],
    };
    let fit = fit_body(model, &camera, &mask, Some("dog"), &[], &schedule).unwrap();
    assert_eq!(fit.heading_deg, 180.0, "scores: {:?}", fit.hypotheses);
    // Headings h and −h differ by a reflection in depth, which leaves the silhouette
    // unchanged up to perspective: either counts as recovered.
    let got = Mat3::from_quat(Quat::from_scaled_axis(Vec3::from(fit.params.global_orient)));
    let angle = |r: Mat3| {
        Quat::from_mat3(&(got * r.transpose()))
            .to_axis_angle()
            .1
            .to_degrees()
    };
    let err = angle(truth_rot).min(angle(orientation(-TRUTH_HEADING)));
    assert!(err < 12.0, "orientation off by {err:.1}°");
    assert!(fit.iou > 0.85, "IoU {}", fit.iou);
    let dist = |b: &[f32]| {
        b.iter()
            .zip(&truth_betas)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f32>()
            .sqrt()
    };
    assert!(
        dist(&fit.params.betas) < dist(&dog.mean),
        "β should move towards the truth: {} from it, the start was {}",
        dist(&fit.params.betas),
        dist(&dog.mean)
    );
}
