//! The motion library on the built-in quadruped: every motion plays with finite values,
//! loops close smoothly, the Gaussians stay on the body (quality guard), and a mesh
//! sequence of the LBS meshes drives the Gaussians exactly as the parameters do.

use smalpets_rig::drive::{Driver, surface_avatar};
use smalpets_rig::motion::ground::{Ground, paw_slide};
use smalpets_rig::motion::{self, Posture, library};
use smalpets_rig::quality::{MAX_OFFSET, MAX_STRETCH, MAX_STRETCH_P99, measure};
use smalpets_rig::sequence::MeshSequence;
use smalpets_smal::{BodyParams, Lbs, quadruped};

fn dog() -> BodyParams {
    let m = quadruped::builtin();
    let mut p = BodyParams::zeros(m);
    let mean = &m.family("dog").unwrap().mean;
    p.betas[..mean.len()].copy_from_slice(mean);
    // A fitted avatar sits anywhere, turned and scaled: motions must follow its axes.
    p.global_orient = [0.0, 0.0, 0.7];
    p.transl = [0.3, -0.2, 0.1];
    p.scale = 1.4;
    p
}

/// Largest turn of any joint between consecutive frames (radians): the angle between
/// its rotations, not the change of its axis-angle values, which jump by 2π where a
/// roll over passes half a turn.
fn pose_step(a: &BodyParams, b: &BodyParams) -> f32 {
    let q = |v: &[f32]| glam::Quat::from_scaled_axis(glam::Vec3::from_slice(v));
    a.pose
        .chunks_exact(3)
        .zip(b.pose.chunks_exact(3))
        .map(|(x, y)| q(x).angle_between(q(y)))
        .fold(0.0, f32::max)
}

#[test]
fn every_library_motion_plays_finite_loops_smoothly_and_passes_the_guard() {
    let m = quadruped::builtin();
    let base = dog();
    let avatar = surface_avatar(m, &base, 3000, 7).unwrap();
    let mut driver = Driver::new(m, &avatar).unwrap();
    let lib = library();
    assert_eq!(lib.len(), 15);
    let mut guard = Vec::new();
    for mo in &lib {
        assert!(!mo.description().is_empty(), "{}", mo.name());
        let fps = 24.0;
        let frames = mo.frames(m, &base, &Posture::stand(m), fps);
        assert_eq!(frames.len(), mo.frame_count(fps));
        for (i, f) in frames.iter().enumerate() {
            f.check(m)
                .unwrap_or_else(|e| panic!("{} frame {i}: {e}", mo.name()));
            let g = driver.pose(f).unwrap();
            assert!(
                g.means
                    .iter()
                    .chain(&g.quats)
                    .chain(&g.log_scales)
                    .all(|x| x.is_finite()),
                "{} frame {i} is not finite",
                mo.name()
            );
        }
        let steps: Vec<f32> = frames.windows(2).map(|w| pose_step(&w[0], &w[1])).collect();
        let typical = steps.iter().copied().fold(0.0, f32::max);
        if mo.looping() {
            // The step from the last frame back to the first is no bigger than the
            // clip's own steps (plus float slack): no jump where it repeats.
            let wrap = pose_step(frames.last().unwrap(), &frames[0]);
            assert!(
                wrap <= typical * 1.2 + 1e-4,
                "{}: loop jumps by {wrap} (steps up to {typical})",
                mo.name()
            );
        }
        // No spike: a swinging paw may turn ~20° in a frame at 24 fps, a flip would be far
        // more than 0.5 rad (29°).
        assert!(
            typical < 0.5,
            "{}: a joint turns {typical} rad in one frame",
            mo.name()
        );
        let q = measure(&mut driver, mo, fps, 16, 1500).unwrap();
        eprintln!("{q:?}");
        guard.push(q);
    }
    for q in guard {
        assert!(
            q.passes(),
            "{}: drift {} (bound {MAX_OFFSET}), stretch {} (bound {MAX_STRETCH}), p99 {} (bound {MAX_STRETCH_P99})",
            q.motion,
            q.worst_offset,
            q.worst_stretch,
            q.stretch_p99
        );
    }
}

#[test]
fn motions_move_along_the_avatars_own_axes() {
    let m = quadruped::builtin();
    let base = dog();
    let walk = motion::resolve("walk").unwrap();
    let frames = walk.frames(m, &base, &Posture::stand(m), 24.0);
    let d =
        glam::Vec3::from_array(frames.last().unwrap().transl) - glam::Vec3::from_array(base.transl);
    let fwd =
        glam::Quat::from_scaled_axis(glam::Vec3::from_array(base.global_orient)) * glam::Vec3::X;
    assert!(
        d.dot(fwd) > 0.9 * d.length() && d.length() > 0.05,
        "walked {d} (forward is {fwd})"
    );
}

#[test]
fn mesh_sequence_of_the_lbs_meshes_drives_like_the_parameters() {
    let m = quadruped::builtin();
    let base = dog();
    let avatar = surface_avatar(m, &base, 800, 3).unwrap();
    let frames = motion::resolve("trot")
        .unwrap()
        .frames_n(m, &base, &Posture::stand(m), 12.0, 4);
    let dir = tempfile::tempdir().unwrap();
    let mut lbs = Lbs::new();
    for (i, f) in frames.iter().enumerate() {
        let v = lbs.forward(m, f).unwrap().verts.clone();
        let mut text = String::new();
        for p in v.chunks(3) {
            text.push_str(&format!("v {:.9} {:.9} {:.9}\n", p[0], p[1], p[2]));
        }
        for t in &m.faces {
            text.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        std::fs::write(dir.path().join(format!("frame_{i:03}.obj")), text).unwrap();
    }
    let seq = MeshSequence::read_dir(dir.path(), m.num_verts(), &m.faces).unwrap();
    assert_eq!(seq.frames.len(), 4);
    let mut by_params = Driver::new(m, &avatar).unwrap();
    let mut by_mesh = Driver::new(m, &avatar).unwrap();
    for (f, v) in frames.iter().zip(&seq.frames) {
        let a = by_params.pose(f).unwrap().clone();
        let b = by_mesh.mesh(v).unwrap();
        let diff = a
            .means
            .iter()
            .zip(&b.means)
            .chain(a.log_scales.iter().zip(&b.log_scales))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max);
        assert!(diff < 1e-5, "mesh drive differs by {diff}");
    }
    // A mesh with other topology is refused with the file named.
    std::fs::write(
        dir.path().join("zz.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let e = MeshSequence::read_dir(dir.path(), m.num_verts(), &m.faces)
        .unwrap_err()
        .to_string();
    assert!(e.contains("zz.obj") && e.contains("topology"), "{e}");
}

#[test]
fn unknown_motions_and_bad_motion_files_say_why() {
    let e = motion::resolve("moonwalk").unwrap_err().to_string();
    assert!(
        e.contains("moonwalk") && e.contains("walk") && e.contains("gallop"),
        "{e}"
    );
    let dir = tempfile::tempdir().unwrap();
    let bad = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let e = motion::resolve(p.to_str().unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains(name) && !e.contains('\n'), "{e}");
        e
    };
    assert!(
        bad(
            "w.toml",
            "[[key]]\ntime = 0\npose = { wings = [0, 0, 1] }\n"
        )
        .contains("wings")
    );
    assert!(bad("g.toml", "[gait]\ncycle = 0\nduty = 0.5\nstride = 10\nfold = 10\nphase = { left_hind = 0, left_front = 0, right_hind = 0, right_front = 0 }\n").contains("cycle"));
    bad("e.toml", "description = \"nothing\"\n");
    bad("x.json", "{\"poses\": 3}");
    let ok = dir.path().join("nod.toml");
    std::fs::write(&ok, "loop = true\nduration = 1\n[[key]]\ntime = 0\n[[key]]\ntime = 0.5\npose = { head = [0, 20, 0] }\n").unwrap();
    let mo = motion::resolve(ok.to_str().unwrap()).unwrap();
    assert_eq!((mo.name(), mo.frame_count(10.0)), ("nod", 10));
}

/// Rotation angle (radians) between joint `j` of two poses.
fn joint_angle(a: &BodyParams, b: &BodyParams, j: usize) -> f32 {
    let q = |p: &BodyParams| {
        glam::Quat::from_scaled_axis(glam::Vec3::from_slice(&p.pose[3 * j..3 * j + 3]))
    };
    q(a).angle_between(q(b))
}

#[test]
fn clips_keyed_from_standing_play_from_the_avatars_posture() {
    let m = quadruped::builtin();
    let sit = Posture::named(m, "sit").unwrap();
    let sitting = BodyParams {
        pose: sit.pose(),
        ..dog()
    };
    let knee = m.joint_index("LLegBack2").unwrap();
    let paw = m.joint_index("LLeg1").unwrap();
    let play = |name: &str, posture: &Posture| {
        motion::named(name)
            .unwrap()
            .frames(m, &sitting, posture, 24.0)
    };
    // A sitting avatar's `sit` holds its body still (only the head nods, by the 4° the
    // clip's keys differ in); taken as standing, it would sit twice.
    let head = m.joint_index("Head").unwrap();
    for f in play("sit", &sit) {
        for j in (0..m.num_joints()).filter(|&j| j != head) {
            assert!(joint_angle(&f, &sitting, j) < 1e-3, "sit moved joint {j}");
        }
        let moved = glam::Vec3::from(f.transl) - glam::Vec3::from(sitting.transl);
        assert!(moved.length() < 1e-5, "sit moved the root by {moved}");
    }
    let twice = play("sit", &Posture::stand(m));
    assert!(joint_angle(twice.last().unwrap(), &sitting, knee) > 1.0);
    // `give_paw` on a sitting avatar lifts the paw and leaves the hind legs folded.
    let paw_up = play("give_paw", &sit);
    let lifted = paw_up
        .iter()
        .map(|f| joint_angle(f, &sitting, paw))
        .fold(0.0, f32::max);
    assert!(lifted > 1.0, "the paw rose {lifted} rad");
    assert!(paw_up.iter().all(|f| joint_angle(f, &sitting, knee) < 1e-3));
    // `lie_down` from sitting ends in the lying posture, wherever it started.
    let lie = Posture::named(m, "lie_down").unwrap().pose();
    let end = play("lie_down", &sit).pop().unwrap();
    let lying = BodyParams { pose: lie, ..dog() };
    for j in 0..m.num_joints() {
        assert!(joint_angle(&end, &lying, j) < 1e-3, "joint {j}");
    }
}

#[test]
fn a_known_glide_and_drop_are_measured_and_playback_undoes_both() {
    let m = quadruped::builtin();
    let base = dog();
    let avatar = surface_avatar(m, &base, 1500, 3).unwrap();
    // The whole body glides forward by 0.05 and drops by 0.03 (root offsets, in
    // skeleton lengths, scaled by the avatar's scale), every paw planted throughout.
    let text = "duration = 1.0\n[[key]]\ntime = 0.0\n[[key]]\ntime = 1.0\nease = \"linear\"\nroot = [0.05, 0, -0.03]\n";
    let glide =
        motion::Motion::from_toml("glide", text, std::path::Path::new("glide.toml")).unwrap();
    let joints = smalpets_smal::lbs::rest_joints(m, &base.betas).unwrap();
    let xs = joints.chunks_exact(3).map(|j| j[0]);
    let unit = (xs.clone().fold(f32::MIN, f32::max) - xs.fold(f32::MAX, f32::min)) * base.scale;
    let length = smalpets_smal::mesh_distance::body_length(&avatar.rest_verts);
    // As keyed: the measures see the whole glide and the whole drop, in body lengths.
    let ground = Ground::new(m, &avatar.rest_verts, glam::Vec3::from(avatar.up));
    let keyed = glide.frames(m, &base, &Posture::stand(m), 24.0);
    let mut lbs = Lbs::new();
    let paws: Vec<_> = keyed
        .iter()
        .map(|f| ground.paws(&lbs.forward(m, f).unwrap().verts))
        .collect();
    let slide = paw_slide(&ground, &paws);
    let depth = ground.penetration(&lbs.forward(m, keyed.last().unwrap()).unwrap().verts);
    let (want_slide, want_depth) = (0.05 * unit / length, 0.03 * unit / length);
    assert!(
        (slide - want_slide).abs() < 0.05 * want_slide,
        "slide {slide}, want {want_slide}"
    );
    assert!(
        (depth - want_depth).abs() < 0.05 * want_depth,
        "depth {depth}, want {want_depth}"
    );
    // Played on the ground: planted paws hold the body where it stood, the floor holds
    // it up, so the glide and the drop are both undone.
    let played = glide.frames_on(m, &avatar, 24.0, None).unwrap();
    let moved = glam::Vec3::from(played.last().unwrap().transl) - glam::Vec3::from(base.transl);
    assert!(moved.length() < 1e-3 * unit, "the body moved {moved}");
    let mut driver = Driver::new(m, &avatar).unwrap();
    let q = measure(&mut driver, &glide, 24.0, 48, 500).unwrap();
    assert!(
        q.paw_slide < 1e-3 && q.floor_penetration < 1e-4 && q.grounded(),
        "{q:?}"
    );
    // Nodding the head moves no paw and lowers nothing.
    let q = measure(
        &mut driver,
        &motion::named("head_tilt").unwrap(),
        24.0,
        48,
        500,
    )
    .unwrap();
    assert_eq!((q.paw_slide, q.floor_penetration), (0.0, 0.0), "{q:?}");
}

#[test]
fn a_leg_fitted_raised_is_held_as_fitted_while_the_others_walk() {
    let m = quadruped::builtin();
    let mut base = dog();
    // The right fore held up as a pawing horse holds it: the upper arm swung back, the
    // forearm folded.
    let joint = |n: &str| m.joint_index(n).unwrap();
    let raised = ["RLeg1", "RLeg2", "RLeg3", "RFoot"].map(joint);
    base.pose[3 * raised[0] + 1] = 1.6;
    base.pose[3 * raised[1] + 1] = 0.7;
    let avatar = surface_avatar(m, &base, 1500, 3).unwrap();
    let ground = Ground::new(m, &avatar.rest_verts, glam::Vec3::from(avatar.up));
    let above_lowest = |verts: &[f32]| {
        let h: Vec<f32> = ground.paws(verts).iter().map(|p| p.0).collect();
        let low = h.iter().copied().fold(f32::MAX, f32::min);
        h.iter().map(|x| x - low).collect::<Vec<f32>>()
    };
    let rest = above_lowest(&avatar.rest_verts);
    let top = rest.iter().copied().fold(0.0, f32::max);
    assert!(top > motion::ground::HELD_HIGH, "the paw is up: {rest:?}");
    let held = ground
        .held_up(m, &avatar.params, &Posture::stand(m), true)
        .unwrap();
    assert_eq!(held.stride, 1.0, "three legs walk on");
    for (j, &w) in held.joints.iter().enumerate() {
        assert_eq!(w, if raised.contains(&j) { 1.0 } else { 0.0 }, "joint {j}");
    }
    let angle = |p: &BodyParams, q: &BodyParams, j: usize| {
        let r = |b: &BodyParams| {
            glam::Quat::from_scaled_axis(glam::Vec3::from_slice(&b.pose[3 * j..3 * j + 3]))
        };
        r(p).angle_between(r(q))
    };
    let mut lbs = Lbs::new();
    let highest = |f: &BodyParams, lbs: &mut Lbs| {
        let h = above_lowest(&lbs.forward(m, f).unwrap().verts);
        h.iter().copied().fold(0.0, f32::max)
    };
    // Swung about its fitted pose as the other legs are, the raised paw goes higher still.
    let walk = motion::named("walk").unwrap();
    let unheld = walk.frames(m, &base, &Posture::stand(m), 24.0);
    let rise = unheld
        .iter()
        .map(|f| highest(f, &mut lbs))
        .fold(0.0, f32::max)
        - top;
    assert!(rise > 0.1, "unheld the paw rises by {rise}");
    let mut swung = 0.0f32;
    for f in walk.frames_on(m, &avatar, 24.0, None).unwrap() {
        for &j in &raised {
            assert!(
                angle(&f, &base, j) < 1e-4,
                "the raised leg moved at joint {j}"
            );
        }
        swung = swung.max(angle(&f, &base, joint("LLeg1")));
        // The body still carries it: a hip swung 21° off vertical stands lower by
        // 1 − cos 21° of the leg, and the spine sways.
        let h = highest(&f, &mut lbs);
        assert!(h < top + 0.05, "the paw rose to {h} from {top}");
    }
    assert!(swung > 0.3, "the other legs walk: {swung}");
}

#[test]
fn a_sitting_avatar_steps_with_its_front_legs_and_keeps_its_haunches_folded() {
    let m = quadruped::builtin();
    let sitting = BodyParams {
        pose: Posture::named(m, "sit").unwrap().pose(),
        ..dog()
    };
    let mut avatar = surface_avatar(m, &sitting, 1500, 3).unwrap();
    avatar.posture = "sit".into();
    let hind = [
        "LLegBack1",
        "LLegBack2",
        "LLegBack3",
        "RLegBack1",
        "RLegBack2",
        "RLegBack3",
    ]
    .map(|n| m.joint_index(n).unwrap());
    let elbow = m.joint_index("LLeg2").unwrap();
    let walk = motion::named("walk").unwrap();
    // Played as on a standing body, the stride folds the hind knees past the sitting fold.
    let unheld = walk.frames(m, &sitting, &Posture::named(m, "sit").unwrap(), 24.0);
    let knee = m.joint_index("LLegBack2").unwrap();
    assert!(unheld.iter().any(|f| joint_angle(f, &sitting, knee) > 0.3));
    let frames = walk.frames_on(m, &avatar, 24.0, None).unwrap();
    let mut swung = 0.0f32;
    for f in &frames {
        for &j in &hind {
            assert!(joint_angle(f, &sitting, j) < 1e-3, "joint {j} moved");
        }
        swung = swung.max(joint_angle(f, &sitting, elbow));
        // Without hind legs that step, the body stays where it sat (it bobs).
        let moved = glam::Vec3::from(f.transl) - glam::Vec3::from(sitting.transl);
        assert!(
            moved.truncate().length() < 0.01 * sitting.scale,
            "the body moved by {moved}"
        );
    }
    // The front legs step on the spot: they lift and fold, and sweep no stance
    // through which their paws would slide.
    assert!(swung > 0.3, "the front legs step: {swung}");
    let mut driver = Driver::new(m, &avatar).unwrap();
    for name in ["walk", "trot", "gallop"] {
        let q = measure(&mut driver, &motion::named(name).unwrap(), 24.0, 48, 500).unwrap();
        assert!(q.paw_slide < 0.005, "{name}: {q:?}");
    }
}

#[test]
fn a_planted_paw_the_motion_swings_in_one_frame_is_locked_back_on_its_spot() {
    let m = quadruped::builtin();
    let base = dog();
    let avatar = surface_avatar(m, &base, 1500, 3).unwrap();
    let mut driver = Driver::new(m, &avatar).unwrap();
    // The left front leg swings 10° forward (or back) within one frame at 24 fps and
    // stays there, its paw on the floor: the leg's lock takes the step up. Its
    // linearised rounds run until the paw is back (measured: at most 2.6e-5 body
    // lengths of slide; 1.4e-4 to 3.9e-4 with the 2 fixed rounds it had before).
    for deg in [-10, 10] {
        let key = format!("pose = {{ left_front_leg = [0, {deg}, 0] }}");
        let text = format!(
            "duration = 0.5\n[[key]]\ntime = 0.0\n[[key]]\ntime = 0.04\nease = \"linear\"\n{key}\n[[key]]\ntime = 0.5\n{key}\n"
        );
        let swing =
            motion::Motion::from_toml("swing", &text, std::path::Path::new("swing.toml")).unwrap();
        let q = measure(&mut driver, &swing, 24.0, 48, 500).unwrap();
        assert!(q.paw_slide < 1e-4, "{deg}°: {q:?}");
    }
}
