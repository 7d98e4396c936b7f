//! Poses: joint rotations addressed by name, from `--set JOINT=RX,RY,RZ` arguments or
//! pose files, applied on top of an avatar's fitted body parameters.
//!
//! Rotations are given in DEGREES in the SMAL frame (x forward, y left, z up) relative
//! to the joint's parent, as an axis-angle vector (direction = axis, length = angle) or
//! as Euler angles. A rotation is applied on top of the joint's existing rotation
//! (`R = R_given · R_base`), so the zero rotation keeps the fitted pose and the same pose
//! transfers to any avatar. A pose file is TOML or JSON mapping names to rotations:
//!
//! ```toml
//! left_front_leg = [0, -70, 0]          # axis-angle degrees: swing forward
//! LLeg2 = { axis_angle = [0, 110, 0] }  # the same, spelled out
//! head = { euler = [0, 10, 15] }        # about x, then the turned y, then the turned z
//! ```
//!
//! Names are a model's joint names or the plain words of [`names`].

pub mod names;

use std::path::Path;

use glam::{EulerRot, Quat, Vec3};
use smalpets_smal::{BodyModel, BodyParams, SMAL_JOINT_NAMES};

use crate::error::RigError;

/// A rotation as written in a pose or motion file, in degrees.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(untagged)]
pub enum RotationSpec {
    /// Axis-angle vector in degrees.
    AxisAngle([f32; 3]),
    /// `{ axis_angle = [...] }` or `{ euler = [...] }`.
    Tagged(TaggedRotation),
}

/// The spelled-out forms of a [`RotationSpec`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaggedRotation {
    pub axis_angle: Option<[f32; 3]>,
    /// Intrinsic x-y-z Euler angles in degrees.
    pub euler: Option<[f32; 3]>,
}

impl RotationSpec {
    /// The rotation as an axis-angle vector in radians; `what` names it in errors.
    pub fn to_axis_angle(&self, what: &str) -> Result<Vec3, RigError> {
        let bad = |problem: &str| RigError::BadValue {
            what: what.to_string(),
            text: format!("{self:?}"),
            problem: problem.to_string(),
        };
        let deg = |v: [f32; 3]| -> Result<Vec3, RigError> {
            if v.iter().all(|x| x.is_finite()) {
                Ok(Vec3::from_array(v) * std::f32::consts::PI / 180.0)
            } else {
                Err(bad("every angle must be a finite number of degrees"))
            }
        };
        match *self {
            RotationSpec::AxisAngle(v) => deg(v),
            RotationSpec::Tagged(TaggedRotation {
                axis_angle: Some(v),
                euler: None,
            }) => deg(v),
            RotationSpec::Tagged(TaggedRotation {
                axis_angle: None,
                euler: Some(e),
            }) => {
                let e = deg(e)?;
                Ok(Quat::from_euler(EulerRot::XYZ, e.x, e.y, e.z).to_scaled_axis())
            }
            RotationSpec::Tagged(_) => Err(bad("give exactly one of axis_angle or euler")),
        }
    }
}

/// Named joint rotations (axis-angle, radians), in the order given; not yet tied to a
/// model, so a pose or motion can be checked once and played on any avatar.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseSpec {
    pub entries: Vec<(String, Vec3)>,
}

impl PoseSpec {
    /// Parses `JOINT=RX,RY,RZ` (degrees, axis-angle).
    pub fn parse_set(&mut self, s: &str) -> Result<(), RigError> {
        let bad = |problem: &str| RigError::BadValue {
            what: "--set".into(),
            text: s.to_string(),
            problem: problem.to_string(),
        };
        let (joint, v) = s
            .split_once('=')
            .ok_or_else(|| bad("it is not JOINT=RX,RY,RZ"))?;
        let comps: Vec<&str> = v.split(',').collect();
        if comps.len() != 3 {
            return Err(bad("expected three comma-separated degrees RX,RY,RZ"));
        }
        let mut r = [0.0; 3];
        for (c, x) in comps.iter().enumerate() {
            r[c] = x
                .trim()
                .parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("`{}` is not a finite number", x.trim())))?;
        }
        let r = RotationSpec::AxisAngle(r).to_axis_angle("--set")?;
        self.entries.push((joint.trim().to_string(), r));
        Ok(())
    }

    /// Reads a pose file: TOML (`.toml`) or JSON (anything else), names → rotations.
    pub fn read(path: &Path) -> Result<Self, RigError> {
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let map: std::collections::BTreeMap<String, RotationSpec> = if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
        {
            toml::from_str(&text).map_err(|e| RigError::bad_file(path, oneline(&e)))?
        } else {
            serde_json::from_str(&text).map_err(|e| RigError::bad_file(path, oneline(&e)))?
        };
        Self::from_map(&map, &path.display().to_string())
    }

    /// From a parsed name → rotation table; `what` names it in errors.
    pub fn from_map(
        map: &std::collections::BTreeMap<String, RotationSpec>,
        what: &str,
    ) -> Result<Self, RigError> {
        let entries = map
            .iter()
            .map(|(k, v)| Ok((k.clone(), v.to_axis_angle(&format!("{what}: {k}"))?)))
            .collect::<Result<_, RigError>>()?;
        Ok(Self { entries })
    }

    /// Checks that every name addresses a joint of `joint_names` (or, unless `strict`,
    /// is at least a SMAL name or a plain word).
    pub fn check_names(&self, joint_names: &[String], strict: bool) -> Result<(), RigError> {
        let smal = names_of(&SMAL_JOINT_NAMES);
        for (name, r) in &self.entries {
            let known = names::targets(joint_names, name, *r).is_some()
                || (!strict && names::targets(&smal, name, *r).is_some());
            if !known {
                return Err(unknown_joint(name, joint_names));
            }
        }
        Ok(())
    }

    /// Per joint of `model`, the rotation to apply on top of the base pose (identity
    /// where none is given). Names the model lacks are skipped: use
    /// [`PoseSpec::check_names`] first where that must be an error.
    pub fn resolve(&self, model: &BodyModel) -> Vec<Quat> {
        let mut out = vec![Quat::IDENTITY; model.num_joints()];
        for (name, r) in &self.entries {
            for (j, rj) in names::targets(&model.joint_names, name, *r).unwrap_or_default() {
                out[j] = (Quat::from_scaled_axis(rj) * out[j]).normalize();
            }
        }
        out
    }
}

/// `--set` arguments and an optional pose file, checked against `model`'s joints.
pub fn parse_pose(
    model: &BodyModel,
    file: Option<&Path>,
    sets: &[String],
) -> Result<PoseSpec, RigError> {
    let mut spec = PoseSpec::default();
    if let Some(p) = file {
        spec = PoseSpec::read(p)?;
        spec.check_names(&model.joint_names, true)
            .map_err(|e| RigError::bad_file(p, e.to_string()))?;
    }
    let mut extra = PoseSpec::default();
    for s in sets {
        extra.parse_set(s)?;
    }
    extra.check_names(&model.joint_names, true)?;
    spec.entries.extend(extra.entries);
    Ok(spec)
}

/// `base` with each joint's rotation `deltas[j]` applied on top (`R_j = Δ_j · R_base,j`).
pub fn apply(base: &BodyParams, deltas: &[Quat]) -> BodyParams {
    let mut p = base.clone();
    for (j, d) in deltas.iter().enumerate() {
        if *d == Quat::IDENTITY {
            continue;
        }
        let b = Quat::from_scaled_axis(Vec3::from_slice(&base.pose[3 * j..3 * j + 3]));
        let r = (*d * b).normalize().to_scaled_axis();
        p.pose[3 * j..3 * j + 3].copy_from_slice(&r.to_array());
    }
    p
}

/// Per joint, the rotation that takes `base`'s pose to `to`'s (`R_to = Δ · R_base`): what
/// [`apply`] puts on top of `base` to give `to`'s pose.
pub fn deltas(base: &BodyParams, to: &BodyParams) -> Vec<Quat> {
    let q = |p: &[f32]| Quat::from_scaled_axis(Vec3::from_slice(p));
    to.pose
        .chunks_exact(3)
        .zip(base.pose.chunks_exact(3))
        .map(|(t, b)| (q(t) * q(b).inverse()).normalize())
        .collect()
}

fn unknown_joint(name: &str, joint_names: &[String]) -> RigError {
    RigError::UnknownJoint {
        name: name.to_string(),
        joints: joint_names.join(", "),
        words: names::word_list(),
    }
}

fn names_of(n: &[&str]) -> Vec<String> {
    n.iter().map(|s| s.to_string()).collect()
}

/// A parser's message on one line.
pub(crate) fn oneline(e: &dyn std::fmt::Display) -> String {
    e.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_smal::quadruped;

    #[test]
    fn sets_parse_and_bad_ones_say_why_in_one_sentence() {
        let m = quadruped::builtin();
        let sets = ["left_front_leg=0,-90,0", "tail=0,0,70"].map(String::from);
        let spec = parse_pose(m, None, &sets).unwrap();
        let d = spec.resolve(m);
        let p = apply(&BodyParams::zeros(m), &d);
        assert!((p.pose[3 * 7 + 1] + std::f32::consts::FRAC_PI_2).abs() < 1e-5);
        assert!((p.pose[3 * 25 + 2] - 10f32.to_radians()).abs() < 1e-5);
        let err = |s: &str| {
            parse_pose(m, None, &[s.to_string()])
                .unwrap_err()
                .to_string()
        };
        let e = err("LeftLeg=0,1,0");
        assert!(
            e.contains("no joint named `LeftLeg`") && e.contains("LLeg1"),
            "{e}"
        );
        assert!(e.contains("left_front_leg"), "{e}");
        assert!(!e.contains('\n'));
        assert!(err("LLeg1=0,nan,0").contains("not a finite number"));
        assert!(err("LLeg1=0,1").contains("three comma-separated"));
        assert!(err("LLeg1").contains("JOINT=RX,RY,RZ"));
    }

    #[test]
    fn applying_on_top_composes_with_the_base_pose() {
        let m = quadruped::builtin();
        let mut base = BodyParams::zeros(m);
        base.pose[3 * 16 + 2] = 0.3;
        let mut spec = PoseSpec::default();
        spec.parse_set("head=0,0,20").unwrap();
        let p = apply(&base, &spec.resolve(m));
        assert!((p.pose[3 * 16 + 2] - 0.3 - 20f32.to_radians()).abs() < 1e-5);
        // The zero pose leaves the base alone.
        assert_eq!(apply(&base, &PoseSpec::default().resolve(m)), base);
        // And `deltas` undoes `apply`.
        let back = apply(&base, &deltas(&base, &p));
        for (a, b) in back.pose.iter().zip(&p.pose) {
            assert!((a - b).abs() < 1e-5);
        }
    }

    #[test]
    fn pose_files_in_toml_and_json() {
        let m = quadruped::builtin();
        let dir = tempfile::tempdir().unwrap();
        let toml_path = dir.path().join("p.toml");
        std::fs::write(
            &toml_path,
            "left_front_leg = [0, -70, 0]\nhead = { euler = [0, 0, 30] }\nLLeg2 = { axis_angle = [0, 110, 0] }\n",
        )
        .unwrap();
        let json_path = dir.path().join("p.json");
        std::fs::write(
            &json_path,
            r#"{"left_front_leg": [0, -70, 0], "head": {"euler": [0, 0, 30]}, "LLeg2": {"axis_angle": [0, 110, 0]}}"#,
        )
        .unwrap();
        let a = parse_pose(m, Some(&toml_path), &[]).unwrap();
        let b = parse_pose(m, Some(&json_path), &[]).unwrap();
        assert_eq!(a, b);
        let d = a.resolve(m);
        assert!((d[16].to_scaled_axis() - Vec3::new(0.0, 0.0, 30f32.to_radians())).length() < 1e-5);
        assert!((d[8].to_scaled_axis().y - 110f32.to_radians()).abs() < 1e-5);

        let bad = |name: &str, text: &str| {
            let p = dir.path().join(name);
            std::fs::write(&p, text).unwrap();
            let e = parse_pose(m, Some(&p), &[]).unwrap_err().to_string();
            assert!(e.contains(name) && !e.contains('\n'), "{e}");
            e
        };
        assert!(bad("w.toml", "wings = [1, 2, 3]\n").contains("no joint named `wings`"));
        bad("n.json", r#"{"head": [1, 2]}"#);
        bad(
            "x.toml",
            "head = { euler = [1, 2, 3], axis_angle = [1, 2, 3] }\n",
        );
        bad("t.toml", "this is not toml");
    }
}
