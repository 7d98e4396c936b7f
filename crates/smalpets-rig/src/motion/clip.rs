//! Keyframed clips: poses at times, joined by quaternion slerp per joint under an
//! easing curve, with an optional root offset per key. A looping clip's last key runs
//! back into its first at `duration`, so the clip repeats without a jump. A key's pose
//! is on top of the avatar's, or (`from_stand`) measured from the standing body and
//! taken relative to the avatar's posture when the clip is prepared.

use std::collections::BTreeMap;

use glam::{Quat, Vec3};
use smalpets_smal::BodyModel;

use super::posture::Posture;
use crate::error::RigError;
use crate::pose::{PoseSpec, RotationSpec};

/// How a segment between two keys speeds up and slows down.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ease {
    Linear,
    /// Starts slowly.
    In,
    /// Ends slowly.
    Out,
    /// Starts and ends slowly (smoothstep): keys are held poses.
    #[default]
    InOut,
}

impl Ease {
    /// The eased fraction of `u` ∈ [0, 1]; every curve maps 0 → 0 and 1 → 1.
    pub fn apply(self, u: f32) -> f32 {
        let u = u.clamp(0.0, 1.0);
        match self {
            Ease::Linear => u,
            Ease::In => u * u,
            Ease::Out => u * (2.0 - u),
            Ease::InOut => u * u * (3.0 - 2.0 * u),
        }
    }
}

/// One key as written in a motion file.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyFile {
    /// Seconds from the start.
    pub time: f32,
    /// Easing of the segment that arrives at this key.
    #[serde(default)]
    pub ease: Ease,
    /// Root offset (forward, left, up) in body lengths.
    #[serde(default)]
    pub root: [f32; 3],
    /// Joint rotations (names → degrees) on top of the avatar's pose.
    #[serde(default)]
    pub pose: BTreeMap<String, RotationSpec>,
    /// Pose and root are measured from the standing body (the model's rest pose), not
    /// added to the avatar's: the key is a whole-body posture such as sitting.
    #[serde(default)]
    pub from_stand: bool,
}

/// A checked key.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    pub time: f32,
    pub ease: Ease,
    pub root: Vec3,
    pub pose: PoseSpec,
    pub from_stand: bool,
}

/// A keyframed clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    pub keys: Vec<Key>,
    pub duration: f32,
    pub looping: bool,
}

impl Clip {
    /// Checks the keys of a motion file: times finite, increasing, within the duration.
    pub fn new(
        keys: &[KeyFile],
        duration: Option<f32>,
        looping: bool,
        what: &str,
    ) -> Result<Self, RigError> {
        let bad = |problem: String| RigError::BadValue {
            what: what.to_string(),
            text: "keys".into(),
            problem,
        };
        if keys.is_empty() {
            return Err(bad("a clip needs at least one key".into()));
        }
        let mut out = Vec::with_capacity(keys.len());
        for (i, k) in keys.iter().enumerate() {
            if !k.time.is_finite() || k.time < 0.0 {
                return Err(bad(format!(
                    "key {i} has time {} (want ≥ 0 seconds)",
                    k.time
                )));
            }
            if i > 0 && k.time <= keys[i - 1].time {
                return Err(bad(format!(
                    "key {i}'s time {} does not follow the previous key's",
                    k.time
                )));
            }
            if !k.root.iter().all(|x| x.is_finite()) {
                return Err(bad(format!("key {i}'s root offset is not finite")));
            }
            out.push(Key {
                time: k.time,
                ease: k.ease,
                root: Vec3::from_array(k.root),
                pose: PoseSpec::from_map(&k.pose, &format!("{what}: key {i}"))?,
                from_stand: k.from_stand,
            });
        }
        let last = out.last().expect("non-empty").time;
        let duration = duration.unwrap_or(last);
        if !(duration.is_finite() && duration >= last && (duration > 0.0 || !looping)) {
            return Err(bad(format!(
                "duration {duration} s must be at least the last key's time {last} s{}",
                if looping {
                    " and positive for a looping clip"
                } else {
                    ""
                }
            )));
        }
        Ok(Self {
            keys: out,
            duration,
            looping,
        })
    }

    /// Resolves the keys' poses for `model`, on an avatar found in `posture`: a
    /// from-stand key's rotation A of a joint becomes A·P⁻¹ (P the posture's), and its
    /// root offset loses the posture's.
    pub fn prepare(&self, model: &BodyModel, posture: &Posture) -> PreparedClip {
        let (poses, roots) = self
            .keys
            .iter()
            .map(|k| {
                let mut pose = k.pose.resolve(model);
                if !k.from_stand {
                    return (pose, k.root);
                }
                for (q, p) in pose.iter_mut().zip(&posture.rotations) {
                    *q = (*q * p.inverse()).normalize();
                }
                (pose, k.root - posture.root)
            })
            .unzip();
        PreparedClip {
            clip: self.clone(),
            poses,
            roots,
        }
    }
}

/// A clip with its poses resolved for one model and posture.
#[derive(Debug, Clone)]
pub struct PreparedClip {
    clip: Clip,
    poses: Vec<Vec<Quat>>,
    roots: Vec<Vec3>,
}

impl PreparedClip {
    /// Joint rotations and root offset (body lengths) at `t` seconds.
    pub fn sample(&self, t: f32) -> (Vec<Quat>, Vec3) {
        let keys = &self.clip.keys;
        let n = keys.len();
        let t = if self.clip.looping {
            t.rem_euclid(self.clip.duration)
        } else {
            t.clamp(0.0, self.clip.duration)
        };
        // The segment (a → b) containing t, and b's time; a looping clip wraps from its
        // last key to its first at `duration` (+ the first key's time).
        let (a, b, ta, tb) = match keys.iter().position(|k| k.time > t) {
            Some(0) if self.clip.looping => {
                let ta = keys[n - 1].time - self.clip.duration;
                (n - 1, 0, ta, keys[0].time)
            }
            Some(0) => (0, 0, 0.0, 1.0),
            Some(i) => (i - 1, i, keys[i - 1].time, keys[i].time),
            None if self.clip.looping => (
                n - 1,
                0,
                keys[n - 1].time,
                self.clip.duration + keys[0].time,
            ),
            None => (n - 1, n - 1, 0.0, 1.0),
        };
        let u = keys[b].ease.apply((t - ta) / (tb - ta).max(1e-6));
        let pose = self.poses[a]
            .iter()
            .zip(&self.poses[b])
            .map(|(qa, qb)| qa.slerp(*qb, u))
            .collect();
        (pose, self.roots[a].lerp(self.roots[b], u))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn easing_curves_fix_their_ends_and_in_out_is_symmetric() {
        for e in [Ease::Linear, Ease::In, Ease::Out, Ease::InOut] {
            assert_eq!(e.apply(0.0), 0.0);
            assert!((e.apply(1.0) - 1.0).abs() < 1e-6);
            let mut prev = 0.0;
            for i in 1..=20 {
                let v = e.apply(i as f32 / 20.0);
                assert!(v >= prev, "{e:?} is not monotone");
                prev = v;
            }
        }
        assert!((Ease::InOut.apply(0.3) + Ease::InOut.apply(0.7) - 1.0).abs() < 1e-6);
        assert!(Ease::In.apply(0.5) < 0.5 && Ease::Out.apply(0.5) > 0.5);
    }

    fn key(time: f32, head_deg: f32) -> KeyFile {
        KeyFile {
            time,
            ease: Ease::Linear,
            root: [0.0, 0.0, time],
            from_stand: false,
            pose: [(
                "head".to_string(),
                RotationSpec::AxisAngle([0.0, 0.0, head_deg]),
            )]
            .into(),
        }
    }

    #[test]
    fn slerp_between_keys_and_looping_wraps_smoothly() {
        let m = smalpets_smal::quadruped::builtin();
        let head = m.joint_index("Head").unwrap();
        let clip = Clip::new(&[key(0.0, 0.0), key(1.0, 90.0)], Some(2.0), true, "test").unwrap();
        let p = clip.prepare(m, &Posture::stand(m));
        let angle = |t: f32| p.sample(t).0[head].to_scaled_axis().z.to_degrees();
        assert!(angle(0.0).abs() < 1e-3);
        assert!(
            (angle(0.5) - 45.0).abs() < 1e-3,
            "slerp halfway: {}",
            angle(0.5)
        );
        assert!((angle(1.0) - 90.0).abs() < 1e-3);
        // Back from the last key to the first over [1, 2): halfway at 1.5, and the
        // clip's end meets its start.
        assert!((angle(1.5) - 45.0).abs() < 1e-3);
        assert!(angle(1.999).abs() < 0.2);
        assert!((angle(2.25) - angle(0.25)).abs() < 1e-4);
        assert!((p.sample(1.5).1.z - 0.5).abs() < 1e-6);

        let once = Clip::new(&[key(0.5, 0.0), key(1.0, 90.0)], None, false, "test").unwrap();
        let p = once.prepare(m, &Posture::stand(m));
        assert!(
            (p.sample(0.0).0[head].to_scaled_axis().z).abs() < 1e-6,
            "held before the first key"
        );
        assert!((p.sample(5.0).0[head].to_scaled_axis().z.to_degrees() - 90.0).abs() < 1e-3);
        let e = Clip::new(&[key(1.0, 0.0), key(0.5, 0.0)], None, false, "m.toml").unwrap_err();
        assert!(e.to_string().contains("does not follow"), "{e}");
    }
}
