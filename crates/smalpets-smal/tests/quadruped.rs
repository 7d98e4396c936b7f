//! The built-in quadruped (issue 2, item 6): a closed manifold of 2–8k vertices with
//! SMAL's joints, every part attached to its parent part, a symmetric template, named
//! shape directions, cat/dog/horse presets, and local bending like any built model.

mod common;

use smalpets_smal::builder::JointSource;
use smalpets_smal::quadruped::{self, SHAPE_PARAMS};
use smalpets_smal::{BodyParams, Lbs, SMAL_JOINT_NAMES};

#[test]
fn builtin_quadruped_is_a_valid_symmetric_smal_style_model() {
    let t = std::time::Instant::now();
    let (model, report) = quadruped::generate();
    println!("generated in {:.2?}", t.elapsed());
    model
        .validate(std::path::Path::new("<built-in>"))
        .expect("valid model");
    let (nv, nf) = (model.num_verts(), model.num_faces());
    println!("{nv} vertices, {nf} faces");
    assert!((2000..=8000).contains(&nv));
    // Closed genus-0 surface: Euler characteristic 2, every edge shared by two faces.
    let mut edges = std::collections::HashMap::new();
    for f in &model.faces {
        for e in 0..3 {
            let (a, b) = (f[e], f[(e + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    assert!(edges.values().all(|&n| n == 2));
    assert_eq!(nv as i64 - edges.len() as i64 + nf as i64, 2);

    assert_eq!(
        model.joint_names,
        SMAL_JOINT_NAMES.map(String::from).to_vec()
    );
    let fallback: Vec<&str> = report
        .joint_sources
        .iter()
        .zip(&model.joint_names)
        .filter(|(s, _)| **s != JointSource::Boundary)
        .map(|(_, n)| n.as_str())
        .collect();
    assert!(
        fallback.is_empty(),
        "parts not touching their parent part: {fallback:?}"
    );
    let sym = report
        .symmetry
        .as_ref()
        .expect("the template is mirror-symmetric");
    println!("mirror error {:.2e}", sym.max_error);
    assert_eq!(model.num_betas(), SHAPE_PARAMS.len());
    for f in ["cat", "dog", "horse"] {
        assert!(model.family(f).is_some());
    }

    // Feet on the ground, head at +x, tail at −x, L parts at +y.
    let v = &model.v_template;
    let zmin = v.chunks(3).map(|p| p[2]).fold(f32::INFINITY, f32::min);
    assert!(zmin.abs() < 0.03, "lowest point z = {zmin}");
    let mut lbs = Lbs::new();
    let rest = lbs.forward(&model, &BodyParams::zeros(&model)).unwrap();
    let joint = |name: &str| {
        let j = model.joint_index(name).unwrap();
        glam::Vec3::from_slice(&rest.joints[3 * j..3 * j + 3])
    };
    assert!(joint("Head").x > joint("Neck").x && joint("Neck").x > joint("pelvis").x);
    assert!(joint("Tail7").x < joint("pelvis").x);
    assert!(joint("LLeg1").y > 0.0 && joint("RLeg1").y < 0.0);
    assert!(joint("LFoot").z < joint("LLeg1").z);

    common::assert_left_front_leg_bends_alone(&model);
    let size = report.body_size;
    let e = common::mirrored_pose_error(&model, &[], 3);
    println!(
        "mirrored pose vs mirrored mesh: max error {e:.2e} = {:.1e} × body size",
        e / size
    );
    assert!(e < 1e-4 * size);
    let horse = model.family("horse").unwrap().mean.clone();
    assert!(common::mirrored_pose_error(&model, &horse, 4) < 1e-4 * size);
}

#[test]
fn leg_length_direction_lengthens_the_legs_and_presets_differ() {
    let model = quadruped::builtin();
    let height = |beta: &[f32]| {
        let mut p = BodyParams::zeros(model);
        p.betas[..beta.len()].copy_from_slice(beta);
        let posed = Lbs::new().forward(model, &p).unwrap().verts.clone();
        let z = posed.chunks(3).map(|q| q[2]);
        z.clone().fold(f32::MIN, f32::max) - z.fold(f32::MAX, f32::min)
    };
    let k = SHAPE_PARAMS
        .iter()
        .position(|p| p.name == "leg_length")
        .unwrap();
    let mut beta = vec![0.0; k + 1];
    let h0 = height(&beta);
    beta[k] = 2.0;
    assert!(height(&beta) > h0 * 1.15);
    let cat = height(&model.family("cat").unwrap().mean);
    let horse = height(&model.family("horse").unwrap().mean);
    println!("heights: cat {cat:.3}, dog {h0:.3}, horse {horse:.3}");
    assert!(horse > 1.5 * cat);
}

/// Opposite swings of the two front legs (a gallop's stride) must not tear the skin
/// between them: no vertex under the chest or at the groin touches two sibling parts
/// (before, 52 did, and one edge joined a vertex following the left leg to one
/// following the right), and with the front legs swung 90° each way, further apart
/// than any library motion takes them, the skinning stretch √(L/L₀) of the worst face
/// stays within the animation guard's 3.5 (`smalpets_rig::quality::MAX_STRETCH`;
/// before: 3.53, after: 2.27).
#[test]
fn sibling_limbs_never_touch_and_opposite_swings_do_not_tear_the_chest() {
    let model = quadruped::builtin();
    let parts = model.face_parts.as_ref().expect("part labels");
    let mut touching = vec![Vec::new(); model.num_verts()];
    for (f, &p) in model.faces.iter().zip(parts) {
        for &v in f {
            if !touching[v as usize].contains(&p) {
                touching[v as usize].push(p);
            }
        }
    }
    let siblings = touching
        .iter()
        .filter(|ps| {
            ps.iter().enumerate().any(|(i, &a)| {
                ps[i + 1..].iter().any(|&b| {
                    model.parents[a as usize] >= 0
                        && model.parents[a as usize] == model.parents[b as usize]
                })
            })
        })
        .count();

    let mut p = BodyParams::zeros(model);
    let swing = 90f32.to_radians();
    for (leg, sign) in [("LLeg1", 1.0), ("RLeg1", -1.0)] {
        let j = model.joint_index(leg).unwrap();
        p.pose[3 * j + 1] = sign * swing;
    }
    let mut lbs = Lbs::new();
    let rest = lbs
        .forward(model, &BodyParams::zeros(model))
        .unwrap()
        .verts
        .clone();
    let posed = lbs.forward(model, &p).unwrap().verts.clone();
    let edge_sum = |v: &[f32], f: &[u32; 3]| {
        let q = |k: u32| glam::Vec3::from_slice(&v[3 * k as usize..3 * k as usize + 3]);
        (0..3)
            .map(|e| (q(f[e]) - q(f[(e + 1) % 3])).length())
            .sum::<f32>()
    };
    let worst = model
        .faces
        .iter()
        .map(|f| edge_sum(&posed, f) / edge_sum(&rest, f))
        .fold(0.0f32, f32::max);
    let stretch = worst.sqrt();
    println!("worst face stretch under opposite 90° front-leg swings: {stretch:.2}");
    assert_eq!(siblings, 0, "vertices touching two sibling parts");
    assert!(stretch <= 3.5, "a face stretched {stretch:.2}×");
}
