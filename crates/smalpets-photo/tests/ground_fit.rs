//! The body fitted to a real photo stands on the ground: the great Pyrenees of the Oxford
//! set, lying, seen from the front and above. Its outline shows the head, chest and front
//! paws; the hind half is hidden behind them and, without the ground term, rose or sank
//! there freely (the front feet ended 0.2–0.3 body lengths above the hind ones, the tail
//! hanging below both, and the avatar's turntable showed a leaping dog). Fitted from the
//! human mask with a short schedule, the four feet must be level to within 5 % of the
//! body's length along the scene's up, and no joint may be more than 5 % below them
//! (measured: 3.0 % and 3.0 %; with the term's weight at 0: 11.5 % and 10.6 %).

use glam::Vec3;
use smalpets_core::testdata::shared;
use smalpets_photo::camera::photo_camera;
use smalpets_photo::silhouette_fit::hypotheses::scene_up;
use smalpets_photo::silhouette_fit::{FitSchedule, fit_body};
use smalpets_smal::Lbs;

#[test]
fn a_lying_dog_seen_from_the_front_has_its_feet_on_the_ground() {
    smalpets_core::needs_shared!();
    let model = smalpets_smal::quadruped::builtin();
    let mask = image::open(shared(
        "testdata/masked/mask_oxford_great_pyrenees_lying.png",
    ))
    .unwrap()
    .to_luma8();
    let camera = photo_camera(mask.width(), mask.height());
    let schedule = FitSchedule {
        coarse_size: 48,
        fine_size: 96,
        coarse_iters: 30,
        fine_iters: 100,
        offset_iters: 0,
        headings_deg: vec![-45.0, 0.0, 45.0],
        poses: vec!["lie_down".into(), "sit".into()],
    };
    let fit = fit_body(model, &camera, &mask, Some("dog"), &[], &schedule).unwrap();
    assert!(fit.iou > 0.85, "IoU {}", fit.iou);
    let posed = Lbs::new().forward(model, &fit.params).unwrap().clone();
    let up = scene_up();
    let height = |j: usize| up.dot(Vec3::from_slice(&posed.joints[3 * j..3 * j + 3]));
    let feet: Vec<usize> = ["LFoot", "RFoot", "LFootBack", "RFootBack"]
        .iter()
        .map(|n| model.joint_index(n).unwrap())
        .collect();
    let ground = feet.iter().map(|&j| height(j)).sum::<f32>() / 4.0;
    // The body's length, mouth to tail root at rest, so the bars do not depend on the
    // model's units.
    let rest = &posed.rest_joints;
    let at = |n: &str| {
        let j = model.joint_index(n).unwrap();
        Vec3::from_slice(&rest[3 * j..3 * j + 3])
    };
    let length = at("Mouth").distance(at("Tail1"));
    let lowest = (0..model.num_joints())
        .map(|j| ground - height(j))
        .fold(f32::MIN, f32::max);
    println!(
        "length {length:.3}; feet off level {:?}; deepest joint below the feet {:.3}",
        feet.iter()
            .map(|&j| (height(j) - ground) / length)
            .collect::<Vec<_>>(),
        lowest / length
    );
    for &j in &feet {
        let off = (height(j) - ground).abs() / length;
        assert!(
            off < 0.05,
            "{} is {off:.3} body lengths off the feet's level",
            model.joint_names[j]
        );
    }
    for j in 0..model.num_joints() {
        let below = (ground - height(j)) / length;
        assert!(
            below < 0.05,
            "{} is {below:.3} body lengths below the feet",
            model.joint_names[j]
        );
    }
}
