//! The procedural gait generator behind walk, trot and gallop.
//!
//! Each leg runs the same cycle shifted by its phase offset (the fraction of the cycle
//! at which its foot touches down): during stance (the first `duty` of its cycle) the
//! leg sweeps back at constant rate from `stride` degrees forward to `stride` degrees
//! back, foot planted; during swing it returns forward along a smoothstep while its
//! middle joints fold by up to `fold` degrees to lift the paw. The body travels at the
//! speed that keeps planted feet from sliding: a foot sweeps `2 L sin(stride)` relative
//! to the hip during stance (L = hip-to-paw length of the avatar's shape), so the body
//! moves that far in `duty · cycle` seconds (times `travel`). Spine flexion, lateral
//! sway, head nod, tail sway and a vertical bob ride on the same clock.
//!
//! Angles are about the joint's y axis (the SMAL frame's left axis): a negative angle
//! swings a leg's lower end forward.

use std::f32::consts::TAU;

use glam::{Quat, Vec3};
use smalpets_smal::{BodyModel, LEGS};

use crate::error::RigError;

/// Per-leg phase offsets (fraction of the cycle at which the foot touches down).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phases {
    pub left_hind: f32,
    pub left_front: f32,
    pub right_hind: f32,
    pub right_front: f32,
}

/// A gait, as written in a motion file's `[gait]` table.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gait {
    /// Seconds per full stride cycle.
    pub cycle: f32,
    /// Fraction of the cycle each foot is on the ground.
    pub duty: f32,
    /// Hip/shoulder swing either side of vertical, degrees.
    pub stride: f32,
    /// Fold of the elbow/knee at mid-swing, degrees.
    pub fold: f32,
    pub phase: Phases,
    /// Vertical bob, body lengths (twice per cycle).
    #[serde(default)]
    pub bob: f32,
    /// Spine flexion (pitch), degrees, once per cycle: the gallop's bound.
    #[serde(default)]
    pub flex: f32,
    /// Spine lateral sway (yaw), degrees, once per cycle.
    #[serde(default)]
    pub sway: f32,
    /// Head nod, degrees, twice per cycle.
    #[serde(default)]
    pub nod: f32,
    /// Tail sway, degrees, once per cycle.
    #[serde(default)]
    pub tail: f32,
    /// Tail carriage: a steady raise of the tail, degrees.
    #[serde(default)]
    pub tail_up: f32,
    /// Forward speed as a fraction of the no-slip speed (1: planted feet stay put;
    /// 0: on the spot).
    #[serde(default = "one")]
    pub travel: f32,
}

fn one() -> f32 {
    1.0
}

impl Gait {
    /// Checks the numbers; `what` names the file in errors.
    pub fn check(&self, what: &str) -> Result<(), RigError> {
        let bad = |problem: &str| RigError::BadValue {
            what: what.to_string(),
            text: "gait".into(),
            problem: problem.to_string(),
        };
        let p = self.phase;
        let all = [
            self.cycle,
            self.duty,
            self.stride,
            self.fold,
            self.bob,
            self.flex,
            self.sway,
            self.nod,
            self.tail,
            self.tail_up,
            self.travel,
            p.left_hind,
            p.left_front,
            p.right_hind,
            p.right_front,
        ];
        if !all.iter().all(|x| x.is_finite()) {
            return Err(bad("every number must be finite"));
        }
        if self.cycle <= 0.0 {
            return Err(bad("cycle must be a positive number of seconds"));
        }
        if !(0.05..=0.95).contains(&self.duty) {
            return Err(bad("duty must lie between 0.05 and 0.95"));
        }
        if !(0.0..80.0).contains(&self.stride) {
            return Err(bad("stride must lie between 0 and 80 degrees"));
        }
        Ok(())
    }

    /// The gait bound to `model`'s joints and the leg lengths of `joints` (rest joints
    /// of the avatar's shape, `J × 3`).
    pub fn prepare(&self, model: &BodyModel, joints: &[f32]) -> PreparedGait {
        let idx = |n: &str| model.joint_index(n);
        let at = |j: usize| Vec3::from_slice(&joints[3 * j..3 * j + 3]);
        let mut lengths = Vec::new();
        let legs = LEGS
            .iter()
            .zip([
                self.phase.left_hind,
                self.phase.left_front,
                self.phase.right_hind,
                self.phase.right_front,
            ])
            .map(|(leg, phase)| {
                let j: [Option<usize>; 4] = leg.joints.map(idx);
                if let (Some(top), Some(paw)) = (j[0], j[3]) {
                    lengths.push(at(top).distance(at(paw)));
                }
                (j, leg.front, phase)
            })
            .collect();
        let leg = if lengths.is_empty() {
            0.0
        } else {
            lengths.iter().sum::<f32>() / lengths.len() as f32
        };
        let speed =
            self.travel * 2.0 * leg * self.stride.to_radians().sin() / (self.duty * self.cycle);
        let chain =
            |names: &[&str]| -> Vec<usize> { names.iter().filter_map(|n| idx(n)).collect() };
        PreparedGait {
            gait: *self,
            legs,
            spine: chain(&["spine", "spine0", "spine1", "spine2", "spine3"]),
            tail: chain(&[
                "Tail1", "Tail2", "Tail3", "Tail4", "Tail5", "Tail6", "Tail7",
            ]),
            neck: idx("Neck"),
            head: idx("Head"),
            joints: model.num_joints(),
            speed,
        }
    }
}

/// A gait bound to one model and shape.
#[derive(Debug, Clone)]
pub struct PreparedGait {
    gait: Gait,
    legs: Vec<([Option<usize>; 4], bool, f32)>,
    spine: Vec<usize>,
    tail: Vec<usize>,
    neck: Option<usize>,
    head: Option<usize>,
    joints: usize,
    /// Forward speed, model units per second.
    pub speed: f32,
}

/// Where a leg is in its cycle: swing angle (degrees, + = paw forward) and fold (0..1).
pub fn leg_state(phase: f32, duty: f32, stride: f32) -> (f32, f32) {
    let p = phase.rem_euclid(1.0);
    if p < duty {
        (stride * (1.0 - 2.0 * p / duty), 0.0)
    } else {
        let s = (p - duty) / (1.0 - duty);
        let smooth = s * s * (3.0 - 2.0 * s);
        (
            -stride + 2.0 * stride * smooth,
            (std::f32::consts::PI * s).sin(),
        )
    }
}

impl PreparedGait {
    /// Joint rotations and root offset (model units, body frame) at `t` seconds.
    pub fn sample(&self, t: f32) -> (Vec<Quat>, Vec3) {
        let g = &self.gait;
        let c = t / g.cycle;
        let mut pose = vec![Quat::IDENTITY; self.joints];
        let pitch = |deg: f32| Quat::from_rotation_y(deg.to_radians());
        for (j, front, phase) in &self.legs {
            let (swing, fold) = leg_state(c - phase, g.duty, g.stride);
            let f = g.fold * fold;
            // Front: the elbow folds the forearm back, the wrist flicks the paw back.
            // Hind: the knee folds the shin back, the hock brings the paw forward.
            let (mid, low, paw) = if *front {
                (f, 0.35 * f, 0.5 * f)
            } else {
                (f, -0.9 * f, 0.4 * f)
            };
            for (k, deg) in [-swing, mid, low, paw].into_iter().enumerate() {
                if let Some(j) = j[k] {
                    pose[j] = pitch(deg);
                }
            }
        }
        let once = (TAU * c).sin();
        let spread = |out: &mut Vec<Quat>, chain: &[usize], q: Vec3| {
            for &j in chain {
                out[j] = Quat::from_scaled_axis(q / chain.len() as f32) * out[j];
            }
        };
        spread(
            &mut pose,
            &self.spine,
            Vec3::new(0.0, g.flex * once, g.sway * (TAU * c).cos()).map(f32::to_radians),
        );
        spread(
            &mut pose,
            &self.tail,
            Vec3::new(0.0, -g.tail_up, g.tail * (TAU * c + 1.0).sin()).map(f32::to_radians),
        );
        let nod = g.nod * (2.0 * TAU * c).sin();
        for (j, share) in [(self.neck, 0.4), (self.head, 0.6)] {
            if let Some(j) = j {
                pose[j] = pitch(share * nod) * pose[j];
            }
        }
        let bob = -g.bob * (2.0 * TAU * c).cos();
        (pose, Vec3::new(self.speed * t, 0.0, bob))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legs_run_the_same_cycle_shifted_by_their_phase_offsets() {
        let (duty, stride) = (0.6, 20.0);
        // Touch-down: fully forward, no fold; lift-off: fully back.
        assert_eq!(leg_state(0.0, duty, stride), (20.0, 0.0));
        let (a, f) = leg_state(duty - 1e-4, duty, stride);
        assert!((a + 20.0).abs() < 0.01 && f == 0.0);
        // Mid-swing: vertical and folded the most.
        let (a, f) = leg_state(0.8, duty, stride);
        assert!(a.abs() < 1e-3 && (f - 1.0).abs() < 1e-5);
        // Continuous around the cycle.
        for i in 0..200 {
            let p = i as f32 / 200.0;
            let (a0, f0) = leg_state(p, duty, stride);
            let (a1, f1) = leg_state(p + 0.005, duty, stride);
            assert!(
                (a0 - a1).abs() < 1.0 && (f0 - f1).abs() < 0.05,
                "jump at {p}"
            );
        }

        let m = smalpets_smal::quadruped::builtin();
        let joints = smalpets_smal::lbs::rest_joints(m, &[]).unwrap();
        let gait = Gait {
            cycle: 1.0,
            duty,
            stride,
            fold: 40.0,
            phase: Phases {
                left_hind: 0.0,
                left_front: 0.25,
                right_hind: 0.5,
                right_front: 0.75,
            },
            bob: 0.0,
            flex: 0.0,
            sway: 0.0,
            nod: 0.0,
            tail: 0.0,
            tail_up: 0.0,
            travel: 1.0,
        };
        let p = gait.prepare(m, &joints);
        let hip = |t: f32, name: &str| p.sample(t).0[m.joint_index(name).unwrap()];
        // Each leg at time t + offset is where the left hind leg is at t.
        for t in [0.0, 0.1, 0.37, 0.8] {
            let lh = hip(t, "LLegBack1");
            for (name, off) in [("LLeg1", 0.25), ("RLegBack1", 0.5), ("RLeg1", 0.75)] {
                assert!(
                    hip(t + off, name).dot(lh).abs() > 1.0 - 1e-6,
                    "{name} at {t}"
                );
            }
        }
        // The no-slip speed: 2 L sin(stride) per stance.
        assert!(p.speed > 0.0);
        let travelled = p.sample(1.0).1.x - p.sample(0.0).1.x;
        assert!((travelled - p.speed).abs() < 1e-5);
    }
}
