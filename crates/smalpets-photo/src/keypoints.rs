//! 2D keypoints as extra fit terms, read from the StanfordExtra / SMALify JSON layout:
//! an object (or a list whose first entry is one) with `"joints": [[x, y, visible], …]`
//! in StanfordExtra's 24-point order (pixel coordinates of the photo).
//!
//! Points that have a joint of the same meaning in the SMAL skeleton are used
//! (paws, knees, elbows, tail start and end, ear bases); eyes, nose, chin, ear tips,
//! withers and throat are SMALify vertex landmarks of the official mesh, which other
//! body models (the built-in one) do not share, so they are left out.

use std::path::Path;

use smalpets_smal::BodyModel;

use crate::PhotoError;

/// SMAL joint name of each StanfordExtra keypoint (None: not a joint).
pub const STANFORD_EXTRA_JOINTS: [Option<&str>; 24] = [
    Some("LFoot"),
    Some("LLeg3"),
    Some("LLeg2"),
    Some("LFootBack"),
    Some("LLegBack3"),
    Some("LLegBack2"),
    Some("RFoot"),
    Some("RLeg3"),
    Some("RLeg2"),
    Some("RFootBack"),
    Some("RLegBack3"),
    Some("RLegBack2"),
    Some("Tail1"),
    Some("Tail7"),
    Some("LEar"),
    Some("REar"),
    None,
    None,
    None,
    None,
    None,
    None,
    None,
    None,
];

/// One usable keypoint: a joint of the body model and where the photo shows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint {
    pub joint: usize,
    /// Pixel position in the photo.
    pub xy: [f32; 2],
}

/// Reads the visible keypoints of `path` that map to joints of `model`.
pub fn read_keypoints(path: &Path, model: &BodyModel) -> Result<Vec<Keypoint>, PhotoError> {
    let bad = |problem: String| PhotoError::Keypoints {
        path: path.to_path_buf(),
        problem,
    };
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot be read ({e})")))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("is not JSON ({e})")))?;
    let entry = match &v {
        serde_json::Value::Array(a) => a.first().ok_or_else(|| bad("is an empty list".into()))?,
        other => other,
    };
    let joints = entry
        .get("joints")
        .and_then(|j| j.as_array())
        .ok_or_else(|| bad("has no \"joints\" list of [x, y, visible] triples".into()))?;
    if joints.len() != STANFORD_EXTRA_JOINTS.len() {
        return Err(bad(format!(
            "has {} joints, expected StanfordExtra's {}",
            joints.len(),
            STANFORD_EXTRA_JOINTS.len()
        )));
    }
    let mut out = Vec::new();
    for (k, (j, name)) in joints.iter().zip(STANFORD_EXTRA_JOINTS).enumerate() {
        let t: Vec<f64> = j
            .as_array()
            .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
            .unwrap_or_default();
        if t.len() != 3 || t.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!(
                "joint {k} is not an [x, y, visible] triple of numbers"
            )));
        }
        let joint = name.and_then(|n| model.joint_index(n));
        if let (Some(joint), true) = (joint, t[2] > 0.5) {
            out.push(Keypoint {
                joint,
                xy: [t[0] as f32, t[1] as f32],
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_visible_joint_keypoints() {
        let model = smalpets_smal::quadruped::builtin();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k.json");
        let mut joints = vec![serde_json::json!([0.0, 0.0, 0.0]); 24];
        joints[0] = serde_json::json!([10.0, 20.0, 1.0]);
        joints[13] = serde_json::json!([5.0, 6.0, 1.0]);
        joints[16] = serde_json::json!([1.0, 1.0, 1.0]);
        std::fs::write(&p, serde_json::json!([{ "joints": joints }]).to_string()).unwrap();
        let k = read_keypoints(&p, model).unwrap();
        assert_eq!(
            k.len(),
            2,
            "the nose is no joint and hidden points are skipped"
        );
        assert_eq!(k[0].joint, model.joint_index("LFoot").unwrap());
        assert_eq!(k[1].xy, [5.0, 6.0]);
        std::fs::write(&p, "{\"joints\": [[1, 2]]}").unwrap();
        assert!(matches!(
            read_keypoints(&p, model),
            Err(PhotoError::Keypoints { .. })
        ));
    }
}
