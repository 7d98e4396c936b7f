//! Shape edits on a small avatar of the built-in dog: the Gaussians follow the body to
//! its new proportions (a puppy's head grows, its legs shorten, its snout is shorter),
//! the edited avatar reproduces itself in its fitted pose, and every library motion
//! passes the animation check on it as on the original.

use glam::Vec3;
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::{Driver, surface_avatar};
use smalpets_rig::quality::{check_library, failing};
use smalpets_smal::{BodyModel, BodyParams, Lbs, quadruped};
use smalpets_style::shape::{ShapePreset, preset_betas, reshape, set_beta};

fn dog() -> (&'static BodyModel, Avatar) {
    let m = quadruped::builtin();
    let mut p = BodyParams::zeros(m);
    let mean = &m.family("dog").unwrap().mean;
    p.betas[..mean.len()].copy_from_slice(mean);
    p.scale = 1.2;
    p.transl = [0.1, -0.05, 0.3];
    (m, surface_avatar(m, &p, 3000, 5).unwrap())
}

/// Gaussians whose nearest body vertex is skinned mostly to `joint` (or its children
/// named with the same prefix), as indices.
fn on_part(m: &BodyModel, av: &Avatar, prefix: &str) -> Vec<usize> {
    let joints: Vec<usize> = (0..m.num_joints())
        .filter(|&j| m.joint_names[j].starts_with(prefix))
        .collect();
    let v = |i: usize| Vec3::from_slice(&av.rest_verts[3 * i..3 * i + 3]);
    let mut part = vec![false; m.num_verts()];
    for (i, p) in part.iter_mut().enumerate() {
        let (lo, hi) = (
            m.weights.offsets[i] as usize,
            m.weights.offsets[i + 1] as usize,
        );
        let w: f32 = (lo..hi)
            .filter(|&k| joints.contains(&(m.weights.cols[k] as usize)))
            .map(|k| m.weights.values[k])
            .sum();
        *p = w > 0.9;
    }
    (0..av.gaussians.len())
        .filter(|&g| {
            let p = Vec3::from_slice(&av.gaussians.means[3 * g..3 * g + 3]);
            let near = (0..m.num_verts())
                .min_by(|&a, &b| (v(a) - p).length().total_cmp(&(v(b) - p).length()))
                .unwrap();
            part[near]
        })
        .collect()
}

/// Root-mean-square distance of the chosen Gaussians from their centroid.
fn spread(av: &Avatar, idx: &[usize]) -> f32 {
    let p = |g: usize| Vec3::from_slice(&av.gaussians.means[3 * g..3 * g + 3]);
    let c = idx.iter().map(|&g| p(g)).sum::<Vec3>() / idx.len() as f32;
    (idx.iter()
        .map(|&g| (p(g) - c).length_squared())
        .sum::<f32>()
        / idx.len() as f32)
        .sqrt()
}

/// Side-to-side extent of the chosen Gaussians.
fn width(av: &Avatar, idx: &[usize]) -> f32 {
    let y = idx.iter().map(|&g| av.gaussians.means[3 * g + 1]);
    y.clone().fold(f32::MIN, f32::max) - y.fold(f32::MAX, f32::min)
}

#[test]
fn a_puppy_has_a_bigger_head_and_shorter_legs_and_still_plays_every_motion() {
    let (m, av) = dog();
    let betas = preset_betas(m, &av.params.betas, ShapePreset::Puppy).unwrap();
    let pup = reshape(m, &av, &betas).unwrap();
    assert_eq!(pup.gaussians.len(), av.gaussians.len());

    // The skull is 1.3× as wide (head_size × 1.3; the shorter snout leaves the width).
    let head = on_part(m, &av, "Head");
    assert!(head.len() > 30, "only {} head Gaussians", head.len());
    let grow = width(&pup, &head) / width(&av, &head);
    println!("head width ×{grow:.3}");
    assert!((1.2..1.4).contains(&grow), "head grew ×{grow}");

    // Legs: the body stands lower (leg_length × 0.78), measured as the height of the
    // Gaussian cloud's top over its lowest point (paws on the ground).
    let height = |a: &Avatar| {
        let z: Vec<f32> = a.gaussians.means.chunks(3).map(|p| p[2]).collect();
        z.iter().copied().fold(f32::MIN, f32::max) - z.iter().copied().fold(f32::MAX, f32::min)
    };
    let legs = on_part(m, &av, "LLeg");
    let leg_len = |a: &Avatar| {
        let z: Vec<f32> = legs.iter().map(|&g| a.gaussians.means[3 * g + 2]).collect();
        z.iter().copied().fold(f32::MIN, f32::max) - z.iter().copied().fold(f32::MAX, f32::min)
    };
    println!(
        "height {:.3} -> {:.3}, left legs' span {:.3} -> {:.3}",
        height(&av),
        height(&pup),
        leg_len(&av),
        leg_len(&pup)
    );
    assert!(
        leg_len(&pup) < 0.9 * leg_len(&av),
        "the legs did not shorten"
    );
    assert!(height(&pup) < height(&av));

    // Every Gaussian stays on the new body: at most a little further from its
    // nearest vertex than it was from the old one's.
    let gap = |a: &Avatar| -> f32 {
        let v: Vec<Vec3> = a.rest_verts.chunks(3).map(Vec3::from_slice).collect();
        a.gaussians
            .means
            .chunks(3)
            .map(|p| {
                let p = Vec3::from_slice(p);
                v.iter().map(|q| (*q - p).length()).fold(f32::MAX, f32::min)
            })
            .fold(0.0, f32::max)
    };
    println!(
        "largest gap to the body {:.4} -> {:.4}",
        gap(&av),
        gap(&pup)
    );
    assert!(gap(&pup) < 1.5 * gap(&av) + 1e-3);

    // The edited avatar is a fitted avatar: its parameters reproduce it.
    let mut d = Driver::new(m, &pup).unwrap();
    let posed = d.pose(&pup.params).unwrap();
    let off = posed
        .means
        .iter()
        .zip(&pup.gaussians.means)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(off < 1e-4, "its own pose moves it by {off}");
    let body = Lbs::new().forward(m, &pup.params).unwrap().verts.clone();
    let mesh_off = body
        .iter()
        .zip(&pup.rest_verts)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(mesh_off < 1e-4, "its rest mesh is not its body: {mesh_off}");

    let check = check_library(m, &pup).unwrap();
    assert!(
        failing(&check).is_empty(),
        "{:#}",
        smalpets_rig::quality::check_report(&check)
    );
}

#[test]
fn chunky_and_slim_change_girth_and_a_named_direction_sets_one_proportion() {
    let (m, av) = dog();
    let torso = on_part(m, &av, "spine");
    assert!(torso.len() > 30, "only {} torso Gaussians", torso.len());
    let width = |a: &Avatar| width(a, &torso);
    let edit = |p| reshape(m, &av, &preset_betas(m, &av.params.betas, p).unwrap()).unwrap();
    let (chunky, slim) = (edit(ShapePreset::Chunky), edit(ShapePreset::Slim));
    println!(
        "torso width: slim {:.3}, original {:.3}, chunky {:.3}",
        width(&slim),
        width(&av),
        width(&chunky)
    );
    assert!(width(&chunky) > 1.15 * width(&av));
    assert!(width(&slim) < 0.9 * width(&av));
    for (name, a) in [("original", &av), ("chunky", &chunky), ("slim", &slim)] {
        let check = check_library(m, a).unwrap();
        assert!(
            failing(&check).is_empty(),
            "{name}: {:#}",
            smalpets_rig::quality::check_report(&check)
        );
    }
    // Long ears by name: only the ears' Gaussians move far.
    let ears = set_beta(m, &av.params.betas, "ear_size", 2.5).unwrap();
    let eared = reshape(m, &av, &ears).unwrap();
    let ear = on_part(m, &av, "LEar");
    assert!(spread(&eared, &ear) > 1.2 * spread(&av, &ear));
    let tail = on_part(m, &av, "Tail");
    assert!(ear.len() > 5 && tail.len() > 20);
    assert!((spread(&eared, &tail) / spread(&av, &tail) - 1.0).abs() < 0.02);
}
