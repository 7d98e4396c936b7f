//! Postures: the whole-body poses a fit starts from and an avatar is found in
//! (standing, mid-stride, sitting, lying), and what clips keyed from the standing pose
//! do on an avatar that is not standing.
//!
//! A posture is defined by the library itself: `stand` is the rest pose, a looping
//! motion's posture is its pose a quarter into the cycle (a gait's mid-stride), a
//! one-shot motion's is its held end. So `sit` is exactly what the `sit` clip ends in.
//!
//! Clips such as `sit` and `give_paw` key their poses from the standing body
//! (`from_stand = true`). Added on top of an avatar that was fitted sitting they would
//! sit it twice (pelvis, hips and knees folded through the body); so on an avatar in
//! posture P, a from-stand key's rotation A of a joint becomes A·P⁻¹ on top of the
//! avatar's pose, and its root offset loses P's: a sitting avatar's `sit` holds still,
//! its `give_paw` only lifts the paw, and a lying avatar's `sit` rises to sitting.

use glam::{Quat, Vec3};
use smalpets_smal::{BodyModel, BodyParams, Lbs};

use smalpets_smal::LEGS;

/// The postures, in the order an asset's registration tries them: image-to-3D models
/// are fed walking animals as often as standing ones (a mid-stride body explains
/// spread legs that the rest pose's straight ones do not), and pets sit and lie.
pub const POSTURES: [&str; 4] = ["stand", "walk", "sit", "lie_down"];

/// A posture on one model: per joint its rotation from the standing rest pose, and
/// its root offset (forward, left, up in body lengths).
#[derive(Debug, Clone, PartialEq)]
pub struct Posture {
    pub rotations: Vec<Quat>,
    pub root: Vec3,
}

impl Posture {
    /// The standing rest pose: no rotation, no offset.
    pub fn stand(model: &BodyModel) -> Self {
        Self {
            rotations: vec![Quat::IDENTITY; model.num_joints()],
            root: Vec3::ZERO,
        }
    }

    /// The posture called `name` on `model` (None for a name that is not a posture).
    pub fn named(model: &BodyModel, name: &str) -> Option<Self> {
        if !POSTURES.contains(&name) {
            return None;
        }
        if name == "stand" {
            return Some(Self::stand(model));
        }
        let motion = super::named(name)?;
        let rest = BodyParams::zeros(model);
        let stand = Self::stand(model);
        let frames = motion.frames(model, &rest, &stand, 12.0);
        let pick = if motion.looping() {
            frames.len() / 4
        } else {
            frames.len().checked_sub(1)?
        };
        let frame = frames.get(pick)?;
        let length = super::body_length(&super::rest_joints(model, &rest.betas));
        Some(Self {
            rotations: frame
                .pose
                .chunks_exact(3)
                .map(|r| Quat::from_scaled_axis(Vec3::from_slice(r)))
                .collect(),
            root: Vec3::from_array(frame.transl) / length,
        })
    }

    /// θ of the posture (`3 × joints` axis-angle): a fit's start pose.
    pub fn pose(&self) -> Vec<f32> {
        self.rotations
            .iter()
            .flat_map(|q| q.to_scaled_axis().to_array())
            .collect()
    }
}

/// Below this height above the body's lowest point, in leg lengths, hips and shoulders
/// count as lowered: the built-in dog holds them at 1.03–1.07 standing (the paw's
/// thickness below its joint) and at 0.50 lying.
pub const LOWERED: f32 = 0.75;

/// Above this rise of the line from the hips to the shoulders (radians, about 17°) a
/// body counts as sitting: the built-in dog's `sit` rises 0.52, standing and lying
/// bodies stay level.
pub const SITTING_PITCH: f32 = 0.3;

/// How high a fitted body holds its hips and shoulders above its lowest point, each in
/// leg lengths (the bones from the hip or shoulder to the paw, left and right averaged).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Stance {
    pub hips: f32,
    pub shoulders: f32,
    /// How far the line from the hips to the shoulders rises above the floor, radians.
    pub pitch: f32,
}

/// Hip and shoulder heights of the body `params` poses, along the scene's `up`; None
/// when the model lacks the SMAL leg joints.
pub fn stance(model: &BodyModel, params: &BodyParams, up: Vec3) -> Option<Stance> {
    let mut lbs = Lbs::new();
    let posed = lbs.forward(model, params).ok()?;
    let up = up.normalize_or_zero();
    let floor = posed
        .verts
        .chunks_exact(3)
        .map(|v| Vec3::from_slice(v).dot(up))
        .fold(f32::INFINITY, f32::min);
    let joint = |js: &[f32], name: &str| {
        let j = model.joint_index(name)?;
        Some(Vec3::from_slice(&js[3 * j..3 * j + 3]))
    };
    // Mean over the front (or hind) legs of the top joint's height over the leg's length.
    let height = |front: bool| -> Option<f32> {
        let (mut sum, mut n) = (0.0, 0.0);
        for leg in LEGS.iter().filter(|l| l.front == front) {
            let mut length = 0.0;
            for pair in leg.joints.windows(2) {
                length += (joint(&posed.rest_joints, pair[0])?
                    - joint(&posed.rest_joints, pair[1])?)
                .length();
            }
            let top = joint(&posed.joints, leg.joints[0])?.dot(up) - floor;
            sum += top / (params.scale * length).max(1e-9);
            n += 1.0;
        }
        Some(sum / n)
    };
    let spine = spine(model, &posed.joints)?;
    Some(Stance {
        pitch: spine.dot(up).clamp(-1.0, 1.0).asin(),
        hips: height(false)?,
        shoulders: height(true)?,
    })
}

/// The unit direction from the mean of the hind legs' top joints (hips) to the front
/// legs' (shoulders) in posed `joints`; None without the SMAL leg joints.
fn spine(model: &BodyModel, joints: &[f32]) -> Option<Vec3> {
    let tops = |front: bool| -> Option<Vec3> {
        let sum = LEGS
            .iter()
            .filter(|l| l.front == front)
            .map(|l| {
                let j = model.joint_index(l.joints[0])?;
                Some(Vec3::from_slice(joints.get(3 * j..3 * j + 3)?))
            })
            .sum::<Option<Vec3>>()?;
        Some(sum / 2.0)
    };
    Some((tops(true)? - tops(false)?).normalize_or_zero())
}

/// The way the body `params` poses faces along the floor (unit, level on `up`): from
/// its hips to its shoulders, which a sitting or rearing body keeps, where its root's
/// forward axis tilts up and turns with the fit (40° off on the SPAR3D husky, sitting).
/// None without the SMAL leg joints, or for a spine within 25° of the vertical (a
/// body on end, whose level remainder says little: a cat statue fitted upright).
pub fn facing(model: &BodyModel, params: &BodyParams, up: Vec3) -> Option<Vec3> {
    let posed = Lbs::new().forward(model, params).ok()?.joints.clone();
    let s = spine(model, &posed)?;
    let up = up.normalize_or_zero();
    if s.dot(up).abs() > ON_END_COS {
        return None;
    }
    (s - s.dot(up) * up).try_normalize()
}

/// cos 25°: a spine nearer the vertical than this stands on end.
const ON_END_COS: f32 = 0.906;

/// The posture a fitted body is in, read off its geometry rather than its joint
/// angles: a body registered from the lying start can unfold its legs into a walking
/// animal's outlines through bends no walking animal has, and is still nearest to
/// lying by angle. A body whose back rises by [`SITTING_PITCH`] is sitting, one whose
/// hips and shoulders are both lowered ([`LOWERED`]) lying; a body on its legs is
/// `walk` or `stand`, whichever its legs are nearer to by joint rotation. None when
/// the model lacks the SMAL leg joints.
pub fn classify(model: &BodyModel, params: &BodyParams, up: Vec3) -> Option<&'static str> {
    let s = stance(model, params, up)?;
    if s.pitch > SITTING_PITCH {
        return Some("sit");
    }
    if s.hips < LOWERED && s.shoulders < LOWERED {
        return Some("lie_down");
    }
    let legs: Vec<usize> = LEGS
        .iter()
        .flat_map(|l| l.joints)
        .filter_map(|name| model.joint_index(name))
        .collect();
    let away = |name: &str| -> f32 {
        let target = Posture::named(model, name)
            .map(|p| p.rotations)
            .unwrap_or_default();
        legs.iter()
            .filter_map(|&j| {
                let q =
                    Quat::from_scaled_axis(Vec3::from_slice(params.pose.get(3 * j..3 * j + 3)?));
                Some(q.angle_between(*target.get(j)?).powi(2))
            })
            .sum()
    };
    Some(if away("walk") < away("stand") {
        "walk"
    } else {
        "stand"
    })
}

/// θ of the posture called `name` on `model`: where a fit starts.
pub fn start_pose(model: &BodyModel, name: &str) -> Option<Vec<f32>> {
    Posture::named(model, name).map(|p| p.pose())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_body_faces_from_its_hips_to_its_shoulders_sitting_or_turned() {
        let m = smalpets_smal::quadruped::builtin();
        let yaw = Vec3::new(0.0, 0.0, 0.7);
        let want = Quat::from_scaled_axis(yaw) * Vec3::X;
        for name in ["stand", "sit", "lie_down"] {
            let mut p = BodyParams::zeros(m);
            p.pose = start_pose(m, name).unwrap();
            p.global_orient = yaw.to_array();
            let f = facing(m, &p, Vec3::Z).unwrap();
            assert!(f.dot(want) > 0.99 && f.z.abs() < 1e-6, "{name}: {f}");
        }
        // Stood on its tail, a body has no level way it faces.
        let mut p = BodyParams::zeros(m);
        p.global_orient = [0.0, -1.5, 0.0];
        assert_eq!(facing(m, &p, Vec3::Z), None);
    }

    #[test]
    fn postures_are_the_library_poses_and_stand_is_rest() {
        let m = smalpets_smal::quadruped::builtin();
        assert!(start_pose(m, "stand").unwrap().iter().all(|&x| x == 0.0));
        assert!(Posture::named(m, "give_paw").is_none(), "not a posture");
        let sit = Posture::named(m, "sit").unwrap();
        // The sit clip lowers the rear: its held end is below and behind the standing root.
        assert!(sit.root.z < -0.05 && sit.root.x < 0.0, "{:?}", sit.root);
        let knee = m.joint_index("LLegBack2").unwrap();
        assert!(sit.rotations[knee].angle_between(Quat::IDENTITY) > 1.0);
        for name in POSTURES {
            assert_eq!(start_pose(m, name).unwrap().len(), 3 * m.num_joints());
        }
    }

    #[test]
    fn a_body_is_classified_by_where_it_holds_its_hips_and_shoulders() {
        let m = smalpets_smal::quadruped::builtin();
        for name in POSTURES {
            // Each posture, turned on its side and scaled, with the scene's up turned
            // with it: the heights are measured along the scene's up, in leg lengths.
            let turn = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
            let params = BodyParams {
                pose: start_pose(m, name).unwrap(),
                global_orient: turn.to_scaled_axis().to_array(),
                scale: 2.5,
                ..BodyParams::zeros(m)
            };
            let up = turn * Vec3::Z;
            let s = stance(m, &params, up).unwrap();
            assert_eq!(classify(m, &params, up), Some(name), "{name}: {s:?}");
        }
    }
}
