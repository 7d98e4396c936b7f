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
use smalpets_smal::{BodyModel, BodyParams};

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

/// θ of the posture called `name` on `model`: where a fit starts.
pub fn start_pose(model: &BodyModel, name: &str) -> Option<Vec<f32>> {
    Posture::named(model, name).map(|p| p.pose())
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
