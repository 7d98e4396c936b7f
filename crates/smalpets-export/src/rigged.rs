//! The rigged body as glTF 2.0: the fitted mesh, the SMAL skeleton, its skin and the
//! chosen motions as animation clips, so Blender and three.js can play the avatar
//! without knowing anything about SMAL.
//!
//! Layout (the numbers stay in the SMAL frame; see [`crate::glb`]):
//! - node 0 `smalpets_y_up`: the [`Y_UP`] rotation, parent of
//! - node 1 `avatar`: the avatar's global similarity (translation, rotation, uniform
//!   scale), parent of the root joint;
//! - nodes 2.. : one per joint, named as in the model (SMAL's names), parented as in
//!   the model, each translated by its bone (rest joint minus the parent's) and rotated
//!   by the avatar's fitted pose θ_j, so the file shows the animal as fitted;
//! - the last node `body`: the mesh and its skin, at the scene root with no transform
//!   (glTF ignores a skinned mesh's own transform).
//!
//! The bind pose is the shaped template plus the fitted offsets at zero pose; inverse
//! bind matrices are translations by −J_j, so the glTF joint matrix
//! `global(j) · IBM_j` is exactly the LBS skinning transform
//! `[R_j^world | q_j − R_j^world J_j]` under the root transform. Skin weights are each
//! vertex's four strongest influences, renormalised; pose blend shapes (a SMAL model's
//! `posedirs`) have no glTF counterpart and are left out. Animations: per clip, a
//! rotation channel per joint (θ as unit quaternions, kept in one hemisphere from frame
//! to frame so slerp takes the short way) and the avatar node's translation and
//! rotation (the clip's root motion), plus its scale when the clip changes it.

use glam::{Quat, Vec3};
use serde_json::{Value, json};
use smalpets_rig::avatar::Avatar;
use smalpets_smal::{BodyModel, BodyParams, Lbs};

use crate::clip::Clip;
use crate::colour::bake_vertex_colours;
use crate::error::ExportError;
use crate::glb::{Component, GlbBuilder, VERTEX, Y_UP, asset, vertex_normals, xyzw};

/// Skinning influences a glTF vertex keeps (one JOINTS_0/WEIGHTS_0 pair).
pub const INFLUENCES: usize = 4;
/// Index of the first joint node.
pub const FIRST_JOINT_NODE: usize = 2;

/// Node index of the avatar's global transform.
pub const AVATAR_NODE: usize = 1;

/// The rotation of an axis-angle vector.
fn axis_angle(w: &[f32]) -> Quat {
    Quat::from_scaled_axis(Vec3::from_slice(w)).normalize()
}

/// Per vertex, the `INFLUENCES` strongest (joint, weight) pairs of `model`'s skinning
/// weights, renormalised to sum to 1; unused slots hold joint 0 with weight 0.
pub fn top_weights(model: &BodyModel) -> (Vec<u32>, Vec<f32>) {
    let nv = model.num_verts();
    let mut joints = Vec::with_capacity(INFLUENCES * nv);
    let mut weights = Vec::with_capacity(INFLUENCES * nv);
    for i in 0..nv {
        let mut row: Vec<(usize, f32)> = model.weights.row(i).filter(|&(_, w)| w > 0.0).collect();
        row.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        row.truncate(INFLUENCES);
        let total: f32 = row.iter().map(|r| r.1).sum();
        if total <= 0.0 {
            // A vertex no joint moves would be invalid glTF; bind it to the root.
            row = vec![(0, 1.0)];
        } else {
            row.iter_mut().for_each(|r| r.1 /= total);
        }
        // Put any rounding left over on the strongest influence, so the stored sum is 1.
        let rest: f32 = row[1..].iter().map(|r| r.1).sum();
        row[0].1 = 1.0 - rest;
        for s in 0..INFLUENCES {
            let (j, w) = row.get(s).copied().unwrap_or((0, 0.0));
            joints.push(j as u32);
            weights.push(w);
        }
    }
    (joints, weights)
}

/// Writes the rigged body of `avatar` (fitted on `model`) with one animation per clip.
pub fn rigged_glb(
    model: &BodyModel,
    avatar: &Avatar,
    clips: &[Clip],
) -> Result<Vec<u8>, ExportError> {
    // The driver's constructor is the one check that the avatar fits the model.
    smalpets_rig::drive::Driver::new(model, avatar)?;
    avatar
        .params
        .check(model)
        .map_err(ExportError::AvatarParams)?;
    for c in clips {
        c.check(model)?;
    }
    let p = &avatar.params;
    let bind_params = BodyParams {
        betas: p.betas.clone(),
        offsets: p.offsets.clone(),
        ..BodyParams::zeros(model)
    };
    let mut lbs = Lbs::new();
    let bind = lbs
        .forward(model, &bind_params)
        .map_err(ExportError::AvatarParams)?;
    let nv = model.num_verts();
    let nj = model.num_joints();
    let rest = |j: usize| Vec3::from_slice(&bind.rest_joints[3 * j..3 * j + 3]);

    let mut b = GlbBuilder::new();
    let pos = b.f32s(&bind.verts, "VEC3", Some(VERTEX), true);
    let normals: Vec<f32> = vertex_normals(&bind.verts, &model.faces)
        .iter()
        .flat_map(|n| n.to_array())
        .collect();
    let nrm = b.f32s(&normals, "VEC3", Some(VERTEX), false);
    let colours: Vec<f32> =
        bake_vertex_colours(&avatar.rest_verts, &avatar.faces, &avatar.gaussians)
            .into_iter()
            .flatten()
            .collect();
    let col = b.f32s(&colours, "VEC4", Some(VERTEX), false);
    let (joint_ids, weights) = top_weights(model);
    let joint_component = if nj <= 256 {
        Component::U8
    } else {
        Component::U16
    };
    let jts = b.ints(&joint_ids, joint_component, "VEC4", Some(VERTEX), false);
    let wts = b.f32s(&weights, "VEC4", Some(VERTEX), false);
    let idx = b.indices(&model.faces, nv);
    let ibm: Vec<f32> = (0..nj)
        .flat_map(|j| glam::Mat4::from_translation(-rest(j)).to_cols_array())
        .collect();
    let ibm = b.f32s(&ibm, "MAT4", None, false);

    let children = |parent: i32| -> Vec<usize> {
        (0..nj)
            .filter(|&j| model.parents[j] == parent)
            .map(|j| FIRST_JOINT_NODE + j)
            .collect()
    };
    let body_node = FIRST_JOINT_NODE + nj;
    let scale = [p.scale; 3];
    let skin_joints: Vec<usize> = (0..nj).map(|j| FIRST_JOINT_NODE + j).collect();
    let mut nodes = vec![
        json!({ "name": "smalpets_y_up", "rotation": Y_UP, "children": [AVATAR_NODE] }),
        json!({
            "name": "avatar",
            "translation": p.transl,
            "rotation": xyzw(axis_angle(&p.global_orient)),
            "scale": scale,
            "children": children(-1),
        }),
    ];
    for j in 0..nj {
        let parent = model.parents[j];
        let bone = if parent < 0 {
            rest(j)
        } else {
            rest(j) - rest(parent as usize)
        };
        let mut n = json!({
            "name": model.joint_names[j],
            "translation": bone.to_array(),
            "rotation": xyzw(axis_angle(&p.pose[3 * j..3 * j + 3])),
        });
        let kids = children(j as i32);
        if !kids.is_empty() {
            n["children"] = json!(kids);
        }
        nodes.push(n);
    }
    nodes.push(json!({ "name": "body", "mesh": 0, "skin": 0 }));

    let animations: Vec<Value> = clips
        .iter()
        .map(|c| animation(&mut b, c, avatar.params.scale))
        .collect();
    let mut doc = json!({
        "asset": asset(),
        "scene": 0,
        "scenes": [{ "name": "avatar", "nodes": [0, body_node] }],
        "nodes": nodes,
        "skins": [{
            "name": "smal",
            "inverseBindMatrices": ibm,
            "joints": skin_joints,
            "skeleton": FIRST_JOINT_NODE,
        }],
        "materials": [{
            "name": "coat",
            "pbrMetallicRoughness": {
                "baseColorFactor": [1.0, 1.0, 1.0, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 0.9,
            },
        }],
        "meshes": [{ "name": "body", "primitives": [{
            "attributes": {
                "POSITION": pos, "NORMAL": nrm, "COLOR_0": col, "JOINTS_0": jts, "WEIGHTS_0": wts,
            },
            "indices": idx,
            "material": 0,
            "mode": 4,
        }] }],
    });
    if !animations.is_empty() {
        doc["animations"] = Value::Array(animations);
    }
    Ok(b.finish(doc))
}

/// Unit quaternions of a sequence of axis-angle vectors, each in the hemisphere of the
/// one before, flattened as glTF's (x, y, z, w).
fn continuous_quats<'a>(rotations: impl Iterator<Item = &'a [f32]>) -> Vec<f32> {
    let mut prev: Option<Quat> = None;
    rotations
        .flat_map(|w| {
            let mut q = axis_angle(w);
            if prev.is_some_and(|p| p.dot(q) < 0.0) {
                q = -q;
            }
            prev = Some(q);
            xyzw(q)
        })
        .collect()
}

/// One glTF animation for `clip`: samplers and channels whose accessors are added to `b`.
fn animation(b: &mut GlbBuilder, clip: &Clip, avatar_scale: f32) -> Value {
    let input = b.f32s(&clip.times(), "SCALAR", None, true);
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let mut add = |output: usize, node: usize, path: &str| {
        channels
            .push(json!({ "sampler": samplers.len(), "target": { "node": node, "path": path } }));
        samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
    };
    let nj = clip.frames[0].pose.len() / 3;
    for j in 0..nj {
        let q = continuous_quats(clip.frames.iter().map(|f| &f.pose[3 * j..3 * j + 3]));
        add(
            b.f32s(&q, "VEC4", None, false),
            FIRST_JOINT_NODE + j,
            "rotation",
        );
    }
    let t: Vec<f32> = clip.frames.iter().flat_map(|f| f.transl).collect();
    add(b.f32s(&t, "VEC3", None, false), AVATAR_NODE, "translation");
    let r = continuous_quats(clip.frames.iter().map(|f| &f.global_orient[..]));
    add(b.f32s(&r, "VEC4", None, false), AVATAR_NODE, "rotation");
    if clip.frames.iter().any(|f| f.scale != avatar_scale) {
        let s: Vec<f32> = clip.frames.iter().flat_map(|f| [f.scale; 3]).collect();
        add(b.f32s(&s, "VEC3", None, false), AVATAR_NODE, "scale");
    }
    json!({ "name": clip.name, "samplers": samplers, "channels": channels })
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_smal::synthetic::{SyntheticSpec, synthetic_model};

    #[test]
    fn top_weights_keep_the_four_strongest_and_sum_to_one() {
        let spec = SyntheticSpec {
            verts: 40,
            betas: 1,
            influences: 6,
            posedirs: false,
            seed: 1,
        };
        let model = synthetic_model(spec);
        let (joints, weights) = top_weights(&model);
        for i in 0..model.num_verts() {
            let mut row: Vec<f32> = model.weights.row(i).map(|(_, w)| w).collect();
            row.sort_by(|a, b| b.total_cmp(a));
            let kept = &weights[INFLUENCES * i..INFLUENCES * (i + 1)];
            assert!((kept.iter().sum::<f32>() - 1.0).abs() < 1e-6);
            let scale = row.iter().take(INFLUENCES).sum::<f32>();
            for s in 0..INFLUENCES.min(row.len()) {
                assert!(
                    (kept[s] - row[s] / scale).abs() < 1e-5,
                    "vertex {i} slot {s}"
                );
                let j = joints[INFLUENCES * i + s] as usize;
                let w = model.weights.row(i).find(|&(c, _)| c == j).unwrap().1;
                assert_eq!(w, row[s]);
            }
        }
    }
}
