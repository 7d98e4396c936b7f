//! Joint names: a model's own joint names (SMAL's `LLeg1`, `Tail3`, …, matched without
//! regard to case) and plain words for the parts people actually talk about
//! (`left_front_leg`, `tail`, `head`, `jaw`, `ears`, `spine`, …).
//!
//! A word names one or more joints and says how a rotation given to it is shared:
//! a single joint takes it whole; a left/right pair takes it on the left joint and
//! mirrored on the right one (so `ears=0,0,20` turns both ears outwards alike); a chain
//! splits it evenly over its joints (so `tail=0,0,60` curls the whole tail smoothly
//! rather than kinking its root). Words refer to SMAL joint names; on a model without
//! some of them, those joints are skipped.

use glam::Vec3;

/// How a word shares a rotation among its joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Share {
    /// One joint takes the rotation.
    One,
    /// `[left, right]`: the right joint takes the mirror image (across the y = 0 plane).
    Mirrored,
    /// The rotation is divided evenly over a chain.
    Even,
}

/// A plain word for one or more joints.
#[derive(Debug, Clone, Copy)]
pub struct Word {
    pub word: &'static str,
    pub joints: &'static [&'static str],
    pub share: Share,
}

const fn w(word: &'static str, joints: &'static [&'static str], share: Share) -> Word {
    Word {
        word,
        joints,
        share,
    }
}

const SPINE: &[&str] = &["spine", "spine0", "spine1", "spine2", "spine3"];
const TAIL: &[&str] = &[
    "Tail1", "Tail2", "Tail3", "Tail4", "Tail5", "Tail6", "Tail7",
];

/// Every plain word, in the order `smalpets motions` and error messages list them.
pub const WORDS: &[Word] = &[
    w("hips", &["pelvis0"], Share::One),
    w("spine", SPINE, Share::Even),
    w("back", SPINE, Share::Even),
    w("neck", &["Neck"], Share::One),
    w("head", &["Head"], Share::One),
    w("jaw", &["Mouth"], Share::One),
    w("mouth", &["Mouth"], Share::One),
    w("ears", &["LEar", "REar"], Share::Mirrored),
    w("left_ear", &["LEar"], Share::One),
    w("right_ear", &["REar"], Share::One),
    w("tail", TAIL, Share::Even),
    w("tail_base", &["Tail1"], Share::One),
    w("tail_tip", &["Tail5", "Tail6", "Tail7"], Share::Even),
    w("front_legs", &["LLeg1", "RLeg1"], Share::Mirrored),
    w("hind_legs", &["LLegBack1", "RLegBack1"], Share::Mirrored),
    w("left_front_leg", &["LLeg1"], Share::One),
    w("left_front_elbow", &["LLeg2"], Share::One),
    w("left_front_wrist", &["LLeg3"], Share::One),
    w("left_front_paw", &["LFoot"], Share::One),
    w("right_front_leg", &["RLeg1"], Share::One),
    w("right_front_elbow", &["RLeg2"], Share::One),
    w("right_front_wrist", &["RLeg3"], Share::One),
    w("right_front_paw", &["RFoot"], Share::One),
    w("left_hind_leg", &["LLegBack1"], Share::One),
    w("left_hind_knee", &["LLegBack2"], Share::One),
    w("left_hind_hock", &["LLegBack3"], Share::One),
    w("left_hind_paw", &["LFootBack"], Share::One),
    w("right_hind_leg", &["RLegBack1"], Share::One),
    w("right_hind_knee", &["RLegBack2"], Share::One),
    w("right_hind_hock", &["RLegBack3"], Share::One),
    w("right_hind_paw", &["RFootBack"], Share::One),
];

/// Lower case with `-` and spaces as `_`, so `Left Front-Leg` reads `left_front_leg`.
fn normalise(name: &str) -> String {
    name.trim()
        .chars()
        .map(|c| match c {
            '-' | ' ' => '_',
            c => c.to_ascii_lowercase(),
        })
        .collect()
}

/// The mirror image of a rotation across the y = 0 plane: an axis-angle vector is a
/// pseudovector, so x and z flip and y stays.
pub fn mirror(r: Vec3) -> Vec3 {
    Vec3::new(-r.x, r.y, -r.z)
}

/// The joints `name` addresses in a model with `joint_names`, each with the rotation a
/// rotation `r` given to `name` becomes there; `None` when it names nothing there.
pub fn targets(joint_names: &[String], name: &str, r: Vec3) -> Option<Vec<(usize, Vec3)>> {
    let n = normalise(name);
    if let Some(j) = joint_names.iter().position(|j| normalise(j) == n) {
        return Some(vec![(j, r)]);
    }
    let word = WORDS.iter().find(|w| w.word == n)?;
    let count = word.joints.len() as f32;
    let found: Vec<(usize, Vec3)> = word
        .joints
        .iter()
        .enumerate()
        .filter_map(|(i, jn)| {
            let j = joint_names.iter().position(|x| x == jn)?;
            let rj = match word.share {
                Share::One => r,
                Share::Mirrored if i == 1 => mirror(r),
                Share::Mirrored => r,
                Share::Even => r / count,
            };
            Some((j, rj))
        })
        .collect();
    (!found.is_empty()).then_some(found)
}

/// The plain words, comma-separated, for messages.
pub fn word_list() -> String {
    WORDS.iter().map(|w| w.word).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_smal::SMAL_JOINT_NAMES;

    fn smal() -> Vec<String> {
        SMAL_JOINT_NAMES.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn names_words_and_sharing() {
        let j = smal();
        let r = Vec3::new(0.1, 0.2, 0.3);
        assert_eq!(targets(&j, "lleg1", r), Some(vec![(7, r)]));
        assert_eq!(targets(&j, "Left Front-Leg", r), Some(vec![(7, r)]));
        let ears = targets(&j, "ears", r).unwrap();
        assert_eq!(ears, vec![(33, r), (34, Vec3::new(-0.1, 0.2, -0.3))]);
        let tail = targets(&j, "tail", r).unwrap();
        assert_eq!(tail.len(), 7);
        let sum: Vec3 = tail.iter().map(|t| t.1).sum();
        assert!((sum - r).length() < 1e-6);
        assert_eq!(targets(&j, "wings", r), None);
        // Every word names joints that SMAL has.
        for w in WORDS {
            for jn in w.joints {
                assert!(SMAL_JOINT_NAMES.contains(jn), "{}: {jn}", w.word);
            }
        }
        // A model lacking some of a word's joints gets the rest.
        let partial = vec!["Tail1".to_string(), "Tail2".to_string()];
        assert_eq!(targets(&partial, "tail", r).unwrap().len(), 2);
    }
}
