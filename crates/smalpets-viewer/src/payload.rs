//! The rig payload: everything the page needs to skin and draw one avatar exactly as
//! `smalpets-rig` does, in one binary blob.
//!
//! The browser does the posing itself (so sliders move a leg at once), which takes the
//! body's LBS inputs (the shaped rest vertices with the avatar's β and offsets, the rest
//! joints, the skinning weights, the kinematic tree) and the Gaussians with the K faces
//! each is bound to. The skinning's local positions, local rotations and weights are not
//! sent: the page recomputes them from the rest mesh and the Gaussians by the bake's own
//! formulas (paper §3), which keeps a 50k-Gaussian avatar at about 3.5 MB instead of 21.
//! Motions are sent as baked body parameters per frame (`Motion::frames_on`: the ground
//! contact and the posture are already in them), so the page plays what `animate` plays.
//!
//! Layout: `SPV1`, a little-endian u32 header length, the header (JSON), zero padding to
//! a multiple of 4, then the arrays the header's `arrays` table places (`offset` in
//! bytes from the start of the array section, `length` in elements).

use glam::{Quat, Vec3};
use serde_json::{Value, json};
use smalpets_rig::avatar::Avatar;
use smalpets_rig::motion::Motion;
use smalpets_rig::pose::names::{WORDS, targets};
use smalpets_smal::{BodyModel, BodyParams, Lbs};

use crate::error::ViewerError;

/// The payload's first four bytes.
pub const MAGIC: &[u8; 4] = b"SPV1";

/// Frame rate the motions are baked at; the page holds each frame for 1/FPS s.
pub const FPS: f32 = 30.0;

/// Body parameters per baked motion frame: the pose (3 per joint), the global rotation
/// (3), the translation (3) and the scale (1).
pub fn frame_width(model: &BodyModel) -> usize {
    3 * model.num_joints() + 7
}

/// One array of the payload.
enum Data {
    F32(Vec<f32>),
    U32(Vec<u32>),
    U16(Vec<u16>),
    U8(Vec<u8>),
}

impl Data {
    fn kind(&self) -> &'static str {
        match self {
            Data::F32(_) => "f32",
            Data::U32(_) => "u32",
            Data::U16(_) => "u16",
            Data::U8(_) => "u8",
        }
    }

    fn len(&self) -> usize {
        match self {
            Data::F32(v) => v.len(),
            Data::U32(v) => v.len(),
            Data::U16(v) => v.len(),
            Data::U8(v) => v.len(),
        }
    }

    fn write(&self, out: &mut Vec<u8>) {
        match self {
            Data::F32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::U32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::U16(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::U8(v) => out.extend_from_slice(v),
        }
        while !out.len().is_multiple_of(4) {
            out.push(0);
        }
    }
}

/// The body parameters of a frame, flattened as [`frame_width`] says.
pub fn flatten(p: &BodyParams) -> impl Iterator<Item = f32> + '_ {
    p.pose
        .iter()
        .chain(&p.global_orient)
        .chain(&p.transl)
        .copied()
        .chain([p.scale])
}

/// The payload of `avatar` on `model` with `motions` baked at [`FPS`]; `name` labels it
/// in the page.
pub fn build(
    model: &BodyModel,
    avatar: &Avatar,
    motions: &[Motion],
    name: &str,
) -> Result<Vec<u8>, ViewerError> {
    smalpets_rig::drive::Driver::new(model, avatar)?;
    let g = &avatar.gaussians;
    let n = g.len();
    if n == 0 {
        return Err(ViewerError::NoGaussians);
    }
    // The shaped, unposed body: the fitted β and offsets, nothing else.
    let mut rest = avatar.params.clone();
    rest.pose.iter_mut().for_each(|x| *x = 0.0);
    rest.global_orient = [0.0; 3];
    rest.transl = [0.0; 3];
    rest.scale = 1.0;
    let mut lbs = Lbs::new();
    let shaped = lbs.forward(model, &rest)?;
    let (v_shaped, rest_joints) = (shaped.verts.clone(), shaped.rest_joints.clone());
    let posed = lbs.forward(model, &avatar.params)?;
    let joints = posed.joints.clone();

    let mut arrays: Vec<(String, Data)> = vec![
        ("v_shaped".into(), Data::F32(v_shaped)),
        ("rest_joints".into(), Data::F32(rest_joints)),
        ("w_offsets".into(), Data::U32(model.weights.offsets.clone())),
        ("w_joints".into(), Data::U32(model.weights.cols.clone())),
        ("w_values".into(), Data::F32(model.weights.values.clone())),
        (
            "faces".into(),
            Data::U32(avatar.faces.iter().flatten().copied().collect()),
        ),
        ("rest_verts".into(), Data::F32(avatar.rest_verts.clone())),
        ("means".into(), Data::F32(g.means.clone())),
        ("quats".into(), Data::F32(g.quats.clone())),
        ("log_scales".into(), Data::F32(g.log_scales.clone())),
        (
            "opacity".into(),
            Data::U8(
                g.opacity_logits
                    .iter()
                    .map(|&l| (smalpets_splat::gaussians::sigmoid(l) * 255.0).round() as u8)
                    .collect(),
            ),
        ),
        ("rgb".into(), Data::U8(base_colours(g))),
        ("skin_faces".into(), face_indices(&avatar.skinning.faces)),
        (
            "fitted".into(),
            Data::F32(flatten(&avatar.params).collect()),
        ),
    ];
    let mut listed = Vec::new();
    for (i, m) in motions.iter().enumerate() {
        let frames = m.frames_on(model, avatar, FPS, None)?;
        let same_body = frames
            .iter()
            .all(|f| f.betas == avatar.params.betas && f.offsets == avatar.params.offsets);
        if !same_body {
            return Err(ViewerError::MotionShape(m.name().to_string()));
        }
        listed.push(json!({
            "name": m.name(),
            "description": m.description(),
            "frames": frames.len(),
            "loop": m.looping(),
            "array": format!("motion_{i}"),
        }));
        arrays.push((
            format!("motion_{i}"),
            Data::F32(frames.iter().flat_map(flatten).collect()),
        ));
    }

    let mut table = serde_json::Map::new();
    let mut body = Vec::new();
    for (name, data) in &arrays {
        table.insert(
            name.clone(),
            json!({"type": data.kind(), "offset": body.len(), "length": data.len()}),
        );
        data.write(&mut body);
    }
    let header = json!({
        "name": name,
        "model": model.name,
        "gaussians": n,
        "k": avatar.skinning.k,
        "verts": avatar.rest_verts.len() / 3,
        "joints": model.num_joints(),
        "joint_names": model.joint_names,
        "parents": model.parents,
        "order": parents_first(&model.parents),
        "has_pose_blend": model.posedirs.is_some(),
        "up": avatar.up,
        "forward": forward(model, avatar, &joints),
        "body_length": body_length(&avatar.rest_verts),
        "words": words(model),
        "fps": FPS,
        "motions": listed,
        "arrays": Value::Object(table),
    });
    let header = serde_json::to_vec(&header).expect("the header is plain JSON");
    let mut out = Vec::with_capacity(16 + header.len() + body.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(&header);
    while !out.len().is_multiple_of(4) {
        out.push(b' ');
    }
    out.extend_from_slice(&body);
    Ok(out)
}

/// The Gaussians' face indices, in two bytes each where the mesh allows (SMAL's 7774
/// faces do): a fifth of a 50k-Gaussian payload.
fn face_indices(faces: &[u32]) -> Data {
    if faces.iter().all(|&f| f <= u16::MAX as u32) {
        Data::U16(faces.iter().map(|&f| f as u16).collect())
    } else {
        Data::U32(faces.to_vec())
    }
}

/// Each Gaussian's base colour (its SH DC term) as sRGB bytes. The page draws the DC
/// colour only: the view-dependent bands are left out of the payload.
fn base_colours(g: &smalpets_splat::Gaussians) -> Vec<u8> {
    let coeffs = g.coeffs();
    (0..g.len())
        .flat_map(|i| {
            (0..3).map(move |c| {
                let dc = g.sh[(i * coeffs) * 3 + c];
                ((0.5 + smalpets_splat::gaussians::SH_C0 * dc).clamp(0.0, 1.0) * 255.0).round()
                    as u8
            })
        })
        .collect()
}

/// Joint indices with every parent before its children.
fn parents_first(parents: &[i32]) -> Vec<usize> {
    let mut placed = vec![false; parents.len()];
    let mut order = Vec::with_capacity(parents.len());
    while order.len() < parents.len() {
        let before = order.len();
        for (j, &p) in parents.iter().enumerate() {
            if !placed[j] && (p < 0 || placed[p as usize]) {
                placed[j] = true;
                order.push(j);
            }
        }
        if order.len() == before {
            break; // a cycle: the model's own check refuses it before this
        }
    }
    order
}

/// The body's forward direction in the world (tail root to head, across the up axis):
/// the page's azimuth 90° looks at the face.
fn forward(model: &BodyModel, avatar: &Avatar, joints: &[f32]) -> [f32; 3] {
    let at = |name: &str| {
        model
            .joint_index(name)
            .map(|j| Vec3::from_slice(&joints[3 * j..3 * j + 3]))
    };
    let up = Vec3::from(avatar.up).normalize_or(Vec3::Z);
    let along = match (at("Head"), at("Tail1")) {
        (Some(h), Some(t)) => h - t,
        _ => Quat::from_scaled_axis(Vec3::from(avatar.params.global_orient)) * Vec3::X,
    };
    let f = along - up * along.dot(up);
    f.normalize_or(up.any_orthonormal_vector()).to_array()
}

/// The longest side of the rest body's bounding box.
fn body_length(verts: &[f32]) -> f32 {
    let (lo, hi) = verts.chunks_exact(3).fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), p| {
            let p = Vec3::from_slice(p);
            (lo.min(p), hi.max(p))
        },
    );
    (hi - lo).max_element()
}

/// The plain joint words of `pose` on this model, grouped by body part for the page's
/// sliders: each word's joints with the factor every component of a rotation given to
/// the word takes there (a mirrored pair's right joint flips x and z; a chain shares it).
fn words(model: &BodyModel) -> Value {
    let part = |w: &str| {
        if w.contains("front") {
            "front legs"
        } else if w.contains("hind") {
            "hind legs"
        } else if ["tail", "tail_base", "tail_tip", "hips", "spine", "back"].contains(&w) {
            "back and tail"
        } else {
            "head"
        }
    };
    let list: Vec<Value> = WORDS
        .iter()
        .filter(|w| !["back", "mouth"].contains(&w.word))
        .filter_map(|w| {
            let t = targets(&model.joint_names, w.word, Vec3::ONE)?;
            let joints: Vec<Value> = t.iter().map(|(j, f)| json!([j, f.x, f.y, f.z])).collect();
            Some(json!({"word": w.word, "part": part(w.word), "joints": joints}))
        })
        .collect();
    Value::Array(list)
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_rig::drive::surface_avatar;
    use smalpets_smal::quadruped;

    /// The header and the arrays a payload holds.
    fn parse(bytes: &[u8]) -> (Value, &[u8]) {
        assert_eq!(&bytes[..4], MAGIC);
        let len = u32::from_le_bytes(bytes[4..8].try_into().unwrap()) as usize;
        let header: Value = serde_json::from_slice(&bytes[8..8 + len]).unwrap();
        let start = (8 + len).div_ceil(4) * 4;
        (header, &bytes[start..])
    }

    #[test]
    fn the_payload_places_every_array_and_bakes_the_motions() {
        let m = quadruped::builtin();
        let av = surface_avatar(m, &BodyParams::zeros(m), 300, 2).unwrap();
        let walk = smalpets_rig::motion::named("walk").unwrap();
        let bytes = build(m, &av, std::slice::from_ref(&walk), "dog").unwrap();
        let (h, body) = parse(&bytes);
        assert_eq!(h["gaussians"], 300);
        let a = &h["arrays"];
        let len = |name: &str| a[name]["length"].as_u64().unwrap() as usize;
        assert_eq!(len("means"), 900);
        assert_eq!(len("skin_faces"), 300 * av.skinning.k);
        assert_eq!(len("v_shaped"), 3 * m.num_verts());
        let frames = h["motions"][0]["frames"].as_u64().unwrap() as usize;
        assert_eq!(frames, walk.frame_count(FPS));
        assert_eq!(len("motion_0"), frames * frame_width(m));
        // The last array ends the payload.
        let end = a["motion_0"]["offset"].as_u64().unwrap() as usize + 4 * len("motion_0");
        assert_eq!(end, body.len());
        // The means are the avatar's, bit for bit.
        let off = a["means"]["offset"].as_u64().unwrap() as usize;
        let first = f32::from_le_bytes(body[off..off + 4].try_into().unwrap());
        assert_eq!(first, av.gaussians.means[0]);
        assert_eq!(h["order"][0], 0);
        // The ears word flips the right ear's x and z.
        let ears = h["words"]
            .as_array()
            .unwrap()
            .iter()
            .find(|w| w["word"] == "ears")
            .unwrap();
        assert_eq!(ears["joints"][1][1], -1.0);
        assert_eq!(ears["joints"][1][2], 1.0);
    }
}
