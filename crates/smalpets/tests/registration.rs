//! Registration finds the pose an animal is in: the built-in quadruped, posed sitting
//! and standing with known parameters and rendered from a sphere of cameras, must be
//! registered in the pose it was rendered in, with its body on the outlines.

use glam::Vec3;
use smalpets_fit::data::TrainData;
use smalpets_fit::options::Preset;
use smalpets_fit::register::{Registration, RegistrationOptions, StartPose, register};
use smalpets_rig::motion::{POSTURES, start_pose};
use smalpets_smal::{BodyParams, Lbs, quadruped};
use smalpets_views::cameras::{ViewSphere, holdout_indices};
use smalpets_views::{Lighting, Mesh, MeshRenderOptions, render_mesh};

/// The built-in body in `pose`, rendered lit from 24 cameras at 48², registered from
/// every asset start pose with the fast schedule.
fn register_posed(pose: Vec<f32>) -> Registration {
    let model = quadruped::builtin();
    let truth = BodyParams {
        pose,
        ..BodyParams::zeros(model)
    };
    let verts = Lbs::new().forward(model, &truth).unwrap().verts.clone();
    let points: Vec<Vec3> = verts.chunks(3).map(Vec3::from_slice).collect();
    let mesh = Mesh::from_triangles(points, model.faces.clone(), [0.8, 0.55, 0.3, 1.0]);
    let cams = ViewSphere {
        count: 24,
        size: 48,
        ..Default::default()
    }
    .cameras();
    let opts = MeshRenderOptions {
        lighting: Lighting::Lambert,
        ..Default::default()
    };
    let images: Vec<_> = cams.iter().map(|c| render_mesh(&mesh, c, &opts)).collect();
    let test = holdout_indices(cams.len(), 4);
    let train = (0..cams.len()).filter(|i| !test.contains(i)).collect();
    let data = TrainData::new(&cams, &images, train, test, 48);
    let starts: Vec<StartPose> = POSTURES
        .iter()
        .map(|&name| StartPose {
            name: name.into(),
            pose: start_pose(model, name).unwrap(),
        })
        .collect();
    let opts = RegistrationOptions::for_preset(Preset::Fast);
    let reg = register(model, &data, None, &starts, Some(Vec3::Z), &opts, 0).unwrap();
    for h in &reg.hypotheses {
        eprintln!(
            "  {:<8} {:?} screened {:.3} fitted {:?}",
            h.start_pose, h.orientation, h.iou, h.fitted_iou
        );
    }
    eprintln!(
        "registered from {} as {}, held-out IoU {:.3}",
        reg.start_pose, reg.pose, reg.iou
    );
    reg
}

#[test]
fn a_sitting_body_is_registered_sitting() {
    let model = quadruped::builtin();
    let reg = register_posed(start_pose(model, "sit").unwrap());
    assert_eq!(reg.pose, "sit");
    assert!(reg.iou > 0.85, "held-out IoU {}", reg.iou);
    assert!(reg.hypotheses.len() >= POSTURES.len());
}

#[test]
fn a_standing_body_is_not_registered_sitting_or_lying() {
    let model = quadruped::builtin();
    let reg = register_posed(BodyParams::zeros(model).pose);
    assert!(
        reg.pose == "stand" || reg.pose == "walk",
        "registered as {}",
        reg.pose
    );
    assert!(reg.iou > 0.85, "held-out IoU {}", reg.iou);
}
