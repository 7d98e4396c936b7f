//! End-to-end fit on a synthetic dataset: the built-in quadruped, shaped and posed with
//! known parameters, rendered lit from cameras on a sphere. Small images and the `fast`
//! preset keep it to seconds; the assertions are what such a short fit must reach.

use glam::Vec3;
use smalpets_fit::body_fit::{BodyFitter, outlines};
use smalpets_fit::data::TrainData;
use smalpets_fit::fit::{CheckpointSpec, fit};
use smalpets_fit::options::{FitOptions, Preset};
use smalpets_fit::register::RegistrationOptions;
use smalpets_smal::{BodyParams, Lbs, quadruped};
use smalpets_views::cameras::{ViewSphere, holdout_indices};
use smalpets_views::{Lighting, Mesh, MeshRenderOptions, render_mesh};

/// The built-in dog with its left front leg bent, rendered lit from 24 cameras at
/// `size`²; returns the true posed vertices too.
fn synthetic_dataset(size: u32) -> (TrainData, Vec<f32>) {
    let model = quadruped::builtin();
    let mut truth = BodyParams::zeros(model);
    if let Some(f) = model.family("dog") {
        truth.betas[..f.mean.len()].copy_from_slice(&f.mean);
    }
    let lleg = model.joint_index("LLeg1").unwrap();
    truth.pose[3 * lleg + 1] = -0.5;
    let verts = Lbs::new().forward(model, &truth).unwrap().verts.clone();
    let points: Vec<Vec3> = verts.chunks(3).map(Vec3::from_slice).collect();
    let mesh = Mesh::from_triangles(points, model.faces.clone(), [0.8, 0.55, 0.3, 1.0]);
    let sphere = ViewSphere {
        count: 24,
        size,
        ..Default::default()
    };
    let cams = sphere.cameras();
    let opts = MeshRenderOptions {
        lighting: Lighting::Lambert,
        ..Default::default()
    };
    let images: Vec<_> = cams.iter().map(|c| render_mesh(&mesh, c, &opts)).collect();
    let test = holdout_indices(cams.len(), 4);
    let train = (0..cams.len()).filter(|i| !test.contains(i)).collect();
    (TrainData::new(&cams, &images, train, test, size), verts)
}

#[test]
fn fast_fit_recovers_a_known_body() {
    let model = quadruped::builtin();
    let (data, verts) = synthetic_dataset(64);
    let opts = FitOptions::preset(Preset::Fast);
    let out = fit(model, &data, &opts, Some("dog"), None, &mut |_| {
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    let r = &out.report;
    eprintln!(
        "registration iou {:.3} chamfer {:.4}->{:.4}; stage1 psnr {:.2} ssim {:.3}; stage2 psnr {:.2} ssim {:.3} n={}; final iou {:.3}; {:.1}s + {:.1}s",
        r.registration.iou,
        r.registration.chamfer_search,
        r.registration.chamfer_refined,
        r.stage1.heldout.psnr,
        r.stage1.heldout.ssim,
        r.stage2.heldout.psnr,
        r.stage2.heldout.ssim,
        r.stage2.gaussians,
        r.final_body_iou,
        r.stage1.seconds,
        r.stage2.seconds
    );
    assert_eq!(
        r.registration.orientation,
        [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    );
    // The visual hull of 20 views is fuller than the body (concavities stay filled), so
    // a chamfer fit to it sits slightly outside: ~0.8 IoU at 64² is what it reaches.
    assert!(
        r.registration.iou > 0.75,
        "registration IoU {}",
        r.registration.iou
    );
    assert!(
        r.final_body_iou > 0.7,
        "final body IoU {}",
        r.final_body_iou
    );
    let err: f32 = out
        .verts
        .chunks(3)
        .zip(verts.chunks(3))
        .map(|(a, b)| (Vec3::from_slice(a) - Vec3::from_slice(b)).length())
        .sum::<f32>()
        / model.num_verts() as f32;
    eprintln!("mean vertex error {err:.4}");
    assert!(err < 0.05, "mean vertex error {err}");
    assert!(
        r.stage2.heldout.psnr > 20.0,
        "stage 2 PSNR {}",
        r.stage2.heldout.psnr
    );
}

/// A short schedule that still densifies (the step that draws random numbers) and moves
/// the body, at 32², so a run takes seconds.
fn short_schedule() -> FitOptions {
    let mut opts = FitOptions::preset(Preset::Fast);
    opts.stage1_iters = 20;
    opts.stage2_iters = 60;
    opts.densify_until = 60;
    opts.densify_every = 20;
    opts.image_size = 32;
    opts
}

#[test]
fn the_same_seed_gives_a_bit_identical_fit() {
    let model = quadruped::builtin();
    let (data, _) = synthetic_dataset(32);
    let mut opts = short_schedule();
    opts.seed = 7;
    let a = fit(model, &data, &opts, Some("dog"), None, &mut |_| {
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    let b = fit(model, &data, &opts, Some("dog"), None, &mut |_| {
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    assert!(
        a.stage2.len() != a.stage1.len(),
        "the schedule must densify or prune"
    );
    assert_eq!(
        a.stage2, b.stage2,
        "Gaussians differ between identical runs"
    );
    assert_eq!(
        a.params, b.params,
        "body parameters differ between identical runs"
    );
    assert_eq!(a.verts, b.verts);
    opts.seed = 8;
    let c = fit(model, &data, &opts, Some("dog"), None, &mut |_| {
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    assert_ne!(a.stage2, c.stage2, "the seed must matter");
}

#[test]
fn resuming_from_a_checkpoint_gives_the_uninterrupted_result() {
    // Checkpoints every 10 iterations; one taken in Stage I is copied aside while the
    // fit runs, and the last one (in Stage II) stays. Resuming from either must end
    // bit-identical to the uninterrupted run.
    let model = quadruped::builtin();
    let (data, _) = synthetic_dataset(32);
    let mut opts = short_schedule();
    let dir = tempfile::tempdir().unwrap();
    let spec = CheckpointSpec {
        path: dir.path().join("ckpt"),
        every: 10,
        resume: false,
    };
    let early = dir.path().join("stage1.ckpt");
    let full = fit(model, &data, &opts, None, Some(&spec), &mut |p| {
        if p.stage == "stage1" && p.iter == 11 {
            std::fs::copy(&spec.path, &early).unwrap();
        }
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    assert!(early.exists(), "a Stage I checkpoint was taken");
    let resume = |path: &std::path::Path| {
        let spec = CheckpointSpec {
            path: path.to_path_buf(),
            every: 0,
            resume: true,
        };
        fit(model, &data, &opts, None, Some(&spec), &mut |_| {
            std::ops::ControlFlow::Continue(())
        })
        .unwrap()
    };
    for path in [&spec.path, &early] {
        let r = resume(path);
        assert_eq!(r.stage2, full.stage2, "resumed from {}", path.display());
        assert_eq!(r.params, full.params);
        assert_eq!(r.report.stage1.heldout, full.report.stage1.heldout);
    }
    // Other options: refused with a sentence naming the file.
    opts.stage2_iters = 61;
    let spec = CheckpointSpec {
        path: early.clone(),
        every: 0,
        resume: true,
    };
    let e = fit(model, &data, &opts, None, Some(&spec), &mut |_| {
        std::ops::ControlFlow::Continue(())
    })
    .err()
    .expect("options differ");
    assert!(
        e.to_string().contains("stage1.ckpt") && e.to_string().contains("other fit options"),
        "{e}"
    );
}

#[test]
fn the_body_fit_pulls_a_misplaced_straight_legged_body_onto_the_outlines() {
    // The truth has its left front leg bent; the start has it straight, 15 % too big
    // and shifted by a tenth of the body's size. The fit must land on the outlines and
    // bend the leg towards the truth.
    let model = quadruped::builtin();
    let (data, truth_verts) = synthetic_dataset(48);
    let mut start = BodyParams::zeros(model);
    if let Some(f) = model.family("dog") {
        start.betas[..f.mean.len()].copy_from_slice(&f.mean);
    }
    let size = smalpets_smal::mesh_distance::body_length(&truth_verts);
    start.scale = 1.15;
    start.transl = [0.1 * size, -0.05 * size, 0.0];
    let opts = RegistrationOptions::for_preset(Preset::Default).body_fit;
    let masks = outlines(&data, opts.size);
    let train = data.train_indices();
    let mut fitter = BodyFitter::new(model, start, Some("dog"), size, &opts).unwrap();
    let before = fitter.iou(&masks, &train).unwrap();

    fitter.fit(&masks, &masks, &train, 0).unwrap();
    let after = fitter.iou(&masks, &train).unwrap();
    let lleg = model.joint_index("LLeg1").unwrap();
    let bend = fitter.params.pose[3 * lleg + 1];
    eprintln!("IoU {before:.3} -> {after:.3}; left leg {bend:.3} (truth -0.5)");
    assert!(after > 0.9, "IoU after the fit {after}");
    assert!(after > before + 0.15, "IoU {before} -> {after}");
    assert!(bend < -0.2, "the left leg bends towards the truth: {bend}");
}

#[test]
fn the_leg_search_swings_each_leg_into_its_own_outline() {
    // The truth swings its left front leg forward and its right hind leg back by 0.5 rad;
    // the start stands straight-legged where the truth is. No gradient reaches a leg
    // outline the body does not touch; the search over swings must find both, and move
    // the other two legs little.
    let model = quadruped::builtin();
    let mut truth = BodyParams::zeros(model);
    if let Some(f) = model.family("dog") {
        truth.betas[..f.mean.len()].copy_from_slice(&f.mean);
    }
    let start = truth.clone();
    let (lfront, rhind) = (
        model.joint_index("LLeg1").unwrap(),
        model.joint_index("RLegBack1").unwrap(),
    );
    truth.pose[3 * lfront + 1] = -0.5;
    truth.pose[3 * rhind + 1] = 0.5;
    let verts = Lbs::new().forward(model, &truth).unwrap().verts.clone();
    let points: Vec<Vec3> = verts.chunks(3).map(Vec3::from_slice).collect();
    let mesh = Mesh::from_triangles(points, model.faces.clone(), [0.8, 0.55, 0.3, 1.0]);
    let sphere = ViewSphere {
        count: 16,
        size: 64,
        ..Default::default()
    };
    let cams = sphere.cameras();
    let images: Vec<_> = cams
        .iter()
        .map(|c| render_mesh(&mesh, c, &MeshRenderOptions::default()))
        .collect();
    let all: Vec<usize> = (0..cams.len()).collect();
    let data = TrainData::new(&cams, &images, all.clone(), vec![], 64);
    let size = smalpets_smal::mesh_distance::body_length(&verts);
    let opts = RegistrationOptions::for_preset(Preset::Default).body_fit;
    let masks = outlines(&data, 64);
    let mut fitter = BodyFitter::new(model, start, Some("dog"), size, &opts).unwrap();
    let before = fitter.iou(&masks, &all).unwrap();
    let moves = fitter.swing_legs(&masks, &all).unwrap();
    let after = fitter.iou(&masks, &all).unwrap();
    let swing = |j: usize| {
        let r = &fitter.params.pose[3 * j..3 * j + 3];
        glam::Quat::from_scaled_axis(Vec3::from_slice(r))
            .to_euler(glam::EulerRot::YXZ)
            .0
    };
    let others = ["RLeg1", "LLegBack1"].map(|n| swing(model.joint_index(n).unwrap()));
    eprintln!(
        "IoU {before:.3} -> {after:.3} in {moves} moves; swings: left front {:.2} (truth -0.5), right hind {:.2} (truth 0.5), others {others:.2?}",
        swing(lfront),
        swing(rhind)
    );
    assert!(
        (swing(lfront) + 0.5).abs() < 0.2,
        "left front {}",
        swing(lfront)
    );
    assert!(
        (swing(rhind) - 0.5).abs() < 0.2,
        "right hind {}",
        swing(rhind)
    );
    assert!(others.iter().all(|s| s.abs() < 0.25), "others {others:?}");
    assert!(after > before + 0.03, "IoU {before} -> {after}");
}
