//! The rigged GLB read back through the `gltf` crate: skeleton, skin and colours are
//! what we wrote, and skinning the GLB's bind mesh with its own joints, inverse bind
//! matrices, weights and animation reproduces our LBS vertices at every clip frame.

mod common;

use glam::{Mat4, Quat, Vec3};
use gltf::animation::util::ReadOutputs;
use smalpets_export::colour::srgb_to_linear;
use smalpets_export::glb::Y_UP;
use smalpets_export::rigged_glb;
use smalpets_smal::{Lbs, SMAL_JOINT_NAMES, SMAL_PARENTS};

/// Local TRS of every node, as the file sets them.
type Trs = (Vec3, Quat, Vec3);

struct Rig {
    doc: gltf::Document,
    buffers: Vec<gltf::buffer::Data>,
}

impl Rig {
    fn parents(&self) -> Vec<Option<usize>> {
        let mut p = vec![None; self.doc.nodes().len()];
        for n in self.doc.nodes() {
            for c in n.children() {
                assert!(p[c.index()].is_none(), "node {} has two parents", c.index());
                p[c.index()] = Some(n.index());
            }
        }
        p
    }

    fn rest_trs(&self) -> Vec<Trs> {
        self.doc
            .nodes()
            .map(|n| {
                let (t, r, s) = n.transform().decomposed();
                (Vec3::from(t), Quat::from_array(r), Vec3::from(s))
            })
            .collect()
    }

    /// Node TRS at keyframe `k` of animation `a`.
    fn trs_at(&self, a: usize, k: usize) -> Vec<Trs> {
        let mut trs = self.rest_trs();
        let anim = self.doc.animations().nth(a).unwrap();
        for ch in anim.channels() {
            let node = ch.target().node().index();
            let r = ch.reader(|b| Some(&self.buffers[b.index()]));
            match r.read_outputs().unwrap() {
                ReadOutputs::Translations(mut t) => trs[node].0 = Vec3::from(t.nth(k).unwrap()),
                ReadOutputs::Rotations(q) => {
                    trs[node].1 = Quat::from_array(q.into_f32().nth(k).unwrap())
                }
                ReadOutputs::Scales(mut s) => trs[node].2 = Vec3::from(s.nth(k).unwrap()),
                ReadOutputs::MorphTargetWeights(_) => panic!("no morph targets were written"),
            }
        }
        trs
    }

    fn globals(&self, trs: &[Trs]) -> Vec<Mat4> {
        let parents = self.parents();
        fn global(i: usize, trs: &[Trs], parents: &[Option<usize>]) -> Mat4 {
            let (t, r, s) = trs[i];
            let local = Mat4::from_scale_rotation_translation(s, r, t);
            match parents[i] {
                Some(p) => global(p, trs, parents) * local,
                None => local,
            }
        }
        (0..trs.len()).map(|i| global(i, trs, &parents)).collect()
    }

    /// The skinned mesh for node transforms `trs`, in glTF world space.
    fn skin(&self, trs: &[Trs]) -> Vec<Vec3> {
        let globals = self.globals(trs);
        let skin = self.doc.skins().next().unwrap();
        let sr = skin.reader(|b| Some(&self.buffers[b.index()]));
        let ibm: Vec<Mat4> = sr
            .read_inverse_bind_matrices()
            .unwrap()
            .map(|m| Mat4::from_cols_array_2d(&m))
            .collect();
        let joints: Vec<Mat4> = skin
            .joints()
            .zip(&ibm)
            .map(|(j, ibm)| globals[j.index()] * *ibm)
            .collect();
        let prim = self
            .doc
            .meshes()
            .next()
            .unwrap()
            .primitives()
            .next()
            .unwrap();
        let r = prim.reader(|b| Some(&self.buffers[b.index()]));
        let pos: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
        let js: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
        let ws: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
        pos.iter()
            .zip(js.iter().zip(&ws))
            .map(|(p, (j, w))| {
                let p = Vec3::from(*p);
                (0..4)
                    .map(|s| w[s] * joints[j[s] as usize].transform_point3(p))
                    .sum()
            })
            .collect()
    }
}

fn y_up() -> Quat {
    Quat::from_array(Y_UP)
}

fn max_distance(gltf: &[Vec3], smal: &[f32]) -> f32 {
    gltf.iter()
        .zip(smal.chunks_exact(3))
        .map(|(a, b)| (*a - y_up() * Vec3::from_slice(b)).length())
        .fold(0.0, f32::max)
}

#[test]
fn rigged_glb_round_trips_and_reproduces_lbs() {
    let model = common::model();
    let avatar = common::avatar(1);
    let clip = common::leg_swing(model, &avatar.params, 6);
    let mut still = clip.clone();
    still.name = "still".into();
    still.frames.truncate(1);
    let bytes = rigged_glb(model, &avatar, &[clip.clone(), still]).unwrap();
    let (doc, buffers, _) = gltf::import_slice(&bytes).unwrap();
    let rig = Rig { doc, buffers };

    // Skeleton: 35 joints named and parented as SMAL's.
    let skin = rig.doc.skins().next().unwrap();
    let joints: Vec<gltf::Node> = skin.joints().collect();
    assert_eq!(joints.len(), 35);
    let index_of: Vec<usize> = joints.iter().map(|j| j.index()).collect();
    let parents = rig.parents();
    for (j, node) in joints.iter().enumerate() {
        assert_eq!(node.name(), Some(SMAL_JOINT_NAMES[j]));
        let parent = parents[node.index()].unwrap();
        match SMAL_PARENTS[j] {
            -1 => assert_eq!(rig.doc.nodes().nth(parent).unwrap().name(), Some("avatar")),
            p => assert_eq!(
                parent, index_of[p as usize],
                "parent of {}",
                SMAL_JOINT_NAMES[j]
            ),
        }
    }

    // Weights: four per vertex, summing to 1; colours in range and close to the coat.
    let prim = rig
        .doc
        .meshes()
        .next()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    let r = prim.reader(|b| Some(&rig.buffers[b.index()]));
    let ws: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
    assert_eq!(ws.len(), model.num_verts());
    for w in &ws {
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6, "{w:?}");
        assert!(w.iter().all(|&x| x >= 0.0));
    }
    let colours: Vec<[f32; 4]> = r.read_colors(0).unwrap().into_rgba_f32().collect();
    let mut err = 0.0;
    for (c, v) in colours.iter().zip(avatar.rest_verts.chunks_exact(3)) {
        assert!(c.iter().all(|x| (0.0..=1.0).contains(x)), "{c:?}");
        let want = common::coat(Vec3::from_slice(v));
        err += (c[0] - srgb_to_linear(want.x)).abs() + (c[1] - srgb_to_linear(want.y)).abs();
    }
    let err = err / (2 * colours.len()) as f32;
    assert!(err < 0.02, "mean colour error {err}");

    // Without animation the file shows the avatar as fitted.
    let rest = rig.skin(&rig.rest_trs());
    let d = max_distance(&rest, &avatar.rest_verts);
    assert!(d < 1e-4, "rest pose off by {d}");

    // At every clip frame, the GLB's own skinning equals our LBS.
    assert_eq!(rig.doc.animations().count(), 2);
    let anim = rig.doc.animations().next().unwrap();
    assert_eq!(anim.name(), Some("leg swing"));
    let mut lbs = Lbs::new();
    let mut worst: f32 = 0.0;
    for (k, frame) in clip.frames.iter().enumerate() {
        let got = rig.skin(&rig.trs_at(0, k));
        let want = &lbs.forward(model, frame).unwrap().verts;
        worst = worst.max(max_distance(&got, want));
    }
    eprintln!(
        "GLB skinning vs LBS over {} frames: max {worst:.2e}",
        clip.frames.len()
    );
    assert!(worst < 1e-4, "GLB skinning is off LBS by {worst}");
    // The swing really moves the leg (the comparison above is not vacuous).
    let first = &lbs.forward(model, &clip.frames[0]).unwrap().verts.clone();
    let quarter = &lbs.forward(model, &clip.frames[1]).unwrap().verts;
    assert!(max_distance(&rig.skin(&rig.trs_at(0, 0)), quarter) > 0.05);
    assert!(max_distance(&rig.skin(&rig.trs_at(0, 1)), first) > 0.05);
}

#[test]
fn bad_clips_are_refused_with_their_name() {
    let model = common::model();
    let avatar = common::avatar(1);
    let mut clip = common::leg_swing(model, &avatar.params, 3);
    clip.frames[2].pose[4] = f32::NAN;
    let e = rigged_glb(model, &avatar, &[clip.clone()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("leg swing") && e.contains("frame 2"), "{e}");
    clip.frames.clear();
    let e = rigged_glb(model, &avatar, &[clip]).unwrap_err().to_string();
    assert!(e.contains("no frames"), "{e}");
    let mut wrong = avatar.clone();
    wrong.params.scale = -1.0;
    assert!(rigged_glb(model, &wrong, &[]).is_err());
}
