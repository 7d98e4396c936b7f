//! Free text to what the avatar should do (`smalpets repose --to "give a paw"`): a
//! library motion named by one of its synonyms ("sit down", "shake hands", "lie down"),
//! standing up, or joint rotations read from body part + direction + amount clauses
//! ("raise the left front leg", "turn the head right a bit", "tail up and look left").
//!
//! The rotations are in the SMAL frame of [`crate::pose`] (x forward, y left, z up,
//! degrees about the joint's parent): turning left is +z, pitching a forward-pointing
//! part down (a head looking down, a leg swinging back) is +y, rolling to the right is
//! +x. An amount word scales a clause's base angle ("a bit" ½, "a lot" 1½), and an
//! explicit "by 40 degrees" replaces it.

use glam::Vec3;

use crate::error::RigError;
use crate::pose::PoseSpec;

/// What a phrase asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum Reading {
    /// A library motion, by its name.
    Motion(&'static str),
    /// Back to the standing posture.
    Stand,
    /// Joint rotations on top of the current pose.
    Pose(PoseSpec),
}

/// A phrase understood: what it asks for, and how it was read (for the user).
#[derive(Debug, Clone, PartialEq)]
pub struct Understood {
    pub reading: Reading,
    pub how: String,
}

/// Library motions and the phrases that name them.
const MOTIONS: &[(&str, &[&str])] = &[
    (
        "sit",
        &["sit", "sit down", "sitting", "sits", "take a seat"],
    ),
    (
        "lie_down",
        &[
            "lie down",
            "lie",
            "lying",
            "lay down",
            "laying down",
            "down",
            "lie_down",
        ],
    ),
    (
        "give_paw",
        &[
            "give a paw",
            "give paw",
            "give the paw",
            "paw",
            "shake",
            "shake hands",
            "give_paw",
            "high five",
        ],
    ),
    (
        "wag_tail",
        &["wag the tail", "wag tail", "wag", "wagging", "wag_tail"],
    ),
    (
        "head_tilt",
        &[
            "tilt the head",
            "tilt head",
            "head tilt",
            "cock the head",
            "head_tilt",
        ],
    ),
    ("walk", &["walk", "walking", "go for a walk"]),
    ("trot", &["trot", "trotting"]),
    ("gallop", &["gallop", "galloping", "run", "running"]),
    ("jump", &["jump", "jumping", "hop", "leap"]),
    (
        "play_bow",
        &[
            "play bow",
            "bow",
            "bowing",
            "take a bow",
            "let's play",
            "play",
            "play_bow",
        ],
    ),
    (
        "dig",
        &[
            "dig",
            "digging",
            "dig a hole",
            "scratch the ground",
            "paw the ground",
        ],
    ),
    (
        "shake_off",
        &[
            "shake off",
            "shake it off",
            "shake off the water",
            "shake dry",
            "dry off",
            "shake_off",
        ],
    ),
    (
        "stretch",
        &[
            "stretch",
            "stretching",
            "have a stretch",
            "downward dog",
            "yawn",
        ],
    ),
    (
        "roll_over",
        &[
            "roll over",
            "roll",
            "rolling over",
            "roll on the back",
            "roll_over",
        ],
    ),
];

/// Phrases for standing up.
const STAND: &[&str] = &["stand", "stand up", "standing", "get up", "stand_up"];

/// Words that carry no meaning here.
const FILLER: &[&str] = &[
    "the", "a", "an", "to", "please", "its", "his", "her", "your", "their", "my", "dog", "cat",
    "pet", "puppy", "kitten", "now", "should", "make", "it", "him",
];

/// A part of the body a clause can move, with the joint words (and shares of the
/// rotation) it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Part {
    Head,
    Neck,
    Tail,
    Jaw,
    FrontLeg(Side),
    HindLeg(Side),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Side {
    Left,
    Right,
}

/// Directions a clause can give.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Direction {
    Left,
    Right,
    Up,
    Down,
    Forward,
    Back,
    Out,
    TiltLeft,
    TiltRight,
    Open,
}

/// Reads `text`. An unknown phrase is an error listing the closest phrases understood.
pub fn understand(text: &str) -> Result<Understood, RigError> {
    let words = tokens(text);
    let plain = |ws: &[String]| {
        ws.iter()
            .filter(|w| *w != ",")
            .map(String::as_str)
            .collect::<Vec<_>>()
            .join(" ")
    };
    let said = plain(&words);
    if said.is_empty() {
        return Err(unknown(text));
    }
    let names = |phrases: &[&str]| phrases.iter().any(|p| plain(&tokens(p)) == said);
    if let Some((name, _)) = MOTIONS.iter().find(|(_, phrases)| names(phrases)) {
        return Ok(Understood {
            reading: Reading::Motion(name),
            how: format!("`{}` is the library motion {name}", text.trim()),
        });
    }
    if names(STAND) {
        return Ok(Understood {
            reading: Reading::Stand,
            how: format!("`{}` is the standing posture", text.trim()),
        });
    }
    let mut spec = PoseSpec::default();
    let mut read = Vec::new();
    for clause in words.split(|w| [",", "and", "then"].contains(&w.as_str())) {
        if clause.is_empty() {
            continue;
        }
        let clause: Vec<&str> = clause.iter().map(String::as_str).collect();
        let (entries, how) = clause_pose(&clause).ok_or_else(|| unknown(text))?;
        spec.entries.extend(entries);
        read.push(how);
    }
    if spec.entries.is_empty() {
        return Err(unknown(text));
    }
    Ok(Understood {
        reading: Reading::Pose(spec),
        how: format!("`{}` read as {}", text.trim(), read.join("; ")),
    })
}

/// Lower-case words without punctuation or filler, commas and semicolons as `,`.
fn tokens(text: &str) -> Vec<String> {
    text.to_lowercase()
        .chars()
        .map(|c| match c {
            ',' | ';' => " , ".to_string(),
            c if c.is_alphanumeric() || c == '_' || c == '.' || c == '°' || c == '-' => {
                c.to_string()
            }
            _ => " ".to_string(),
        })
        .collect::<String>()
        .split_whitespace()
        .map(|w| w.trim_end_matches('.').to_string())
        .filter(|w| !w.is_empty() && !FILLER.contains(&w.as_str()))
        .collect()
}

/// One clause as joint rotations (plain joint words, radians) and how it was read.
fn clause_pose(words: &[&str]) -> Option<(Vec<(String, Vec3)>, String)> {
    let has = |w: &[&str]| words.iter().any(|x| w.contains(x));
    const LIMB: [&str; 6] = ["leg", "legs", "paw", "foot", "foreleg", "arm"];
    // "back" names the hind legs just before a limb word, and a direction elsewhere.
    let back_limb = words
        .windows(2)
        .any(|w| w[0] == "back" && LIMB.contains(&w[1]));
    let back_way = words
        .iter()
        .enumerate()
        .any(|(i, w)| *w == "back" && !words.get(i + 1).is_some_and(|n| LIMB.contains(n)));
    let side = if has(&["left"]) && has(&LIMB) {
        Some(Side::Left)
    } else if has(&["right"]) && has(&LIMB) {
        Some(Side::Right)
    } else {
        None
    };
    let hind = has(&["hind", "rear"]) || back_limb;
    let part = if has(&["look", "head", "face"]) {
        Part::Head
    } else if has(&["neck"]) {
        Part::Neck
    } else if has(&["tail"]) {
        Part::Tail
    } else if has(&["mouth", "jaw"]) {
        Part::Jaw
    } else if let Some(s) = side {
        if hind {
            Part::HindLeg(s)
        } else {
            Part::FrontLeg(s)
        }
    } else {
        return None;
    };
    let leg = matches!(part, Part::FrontLeg(_) | Part::HindLeg(_));
    let tilt = has(&["tilt", "cock", "lean"]);
    let direction = if has(&["open"]) {
        Direction::Open
    } else if tilt && has(&["left"]) {
        Direction::TiltLeft
    } else if tilt && has(&["right"]) {
        Direction::TiltRight
    } else if !leg && has(&["left"]) {
        Direction::Left
    } else if !leg && has(&["right"]) {
        Direction::Right
    } else if has(&["out", "outward", "outwards", "sideways", "aside"]) {
        Direction::Out
    } else if has(&["forward", "forwards", "ahead"]) {
        Direction::Forward
    } else if has(&["backward", "backwards", "behind"]) || back_way {
        Direction::Back
    } else if has(&["up", "raise", "lift", "raised", "lifted", "high", "perk"]) {
        Direction::Up
    } else if has(&["down", "lower", "drop", "tuck", "tucked", "low"]) {
        Direction::Down
    } else {
        return None;
    };
    let base = base_rotation(part, direction)?;
    let (scale, amount) = amount(words);
    let degrees = match explicit_degrees(words) {
        Some(d) => base.normalize_or_zero() * d,
        None => base * scale,
    };
    let entries = joints_of(part)
        .iter()
        .map(|(word, share)| {
            (
                word.to_string(),
                degrees * *share * std::f32::consts::PI / 180.0,
            )
        })
        .collect();
    let how = format!(
        "{} {}{} ({:.0}°)",
        part_name(part),
        direction_name(direction),
        amount,
        degrees.length()
    );
    Some((entries, how))
}

/// The rotation (degrees, axis-angle) a part takes for a direction at the plain amount.
fn base_rotation(part: Part, d: Direction) -> Option<Vec3> {
    use Direction as D;
    let v = |x: f32, y: f32, z: f32| Some(Vec3::new(x, y, z));
    match part {
        // The head points forward: turning is about z, nodding about y, tilting about x.
        Part::Head | Part::Neck => match d {
            D::Left => v(0.0, 0.0, 35.0),
            D::Right => v(0.0, 0.0, -35.0),
            D::Up => v(0.0, -25.0, 0.0),
            D::Down => v(0.0, 25.0, 0.0),
            D::TiltLeft => v(-25.0, 0.0, 0.0),
            D::TiltRight => v(25.0, 0.0, 0.0),
            _ => None,
        },
        // The tail points back: raising it is +y, swinging it left is −z.
        Part::Tail => match d {
            D::Up => v(0.0, 60.0, 0.0),
            D::Down => v(0.0, -50.0, 0.0),
            D::Left => v(0.0, 0.0, -50.0),
            D::Right => v(0.0, 0.0, 50.0),
            _ => None,
        },
        Part::Jaw => match d {
            D::Open | D::Down => v(0.0, 25.0, 0.0),
            _ => None,
        },
        // Legs point down: swinging forward is −y, out to the animal's left is +x.
        Part::FrontLeg(s) => {
            let out = if s == Side::Left { 40.0 } else { -40.0 };
            match d {
                D::Up | D::Forward => v(0.0, -70.0, 0.0),
                D::Back => v(0.0, 30.0, 0.0),
                D::Out => v(out, 0.0, 0.0),
                _ => None,
            }
        }
        Part::HindLeg(s) => {
            let out = if s == Side::Left { 50.0 } else { -50.0 };
            match d {
                D::Up | D::Out => v(out, 0.0, 0.0),
                D::Forward => v(0.0, -40.0, 0.0),
                D::Back => v(0.0, 40.0, 0.0),
                _ => None,
            }
        }
    }
}

/// The joint words a part moves and the share of the rotation each takes (a look turns
/// the neck a little and the head the rest).
fn joints_of(part: Part) -> &'static [(&'static str, f32)] {
    match part {
        Part::Head => &[("neck", 0.4), ("head", 0.6)],
        Part::Neck => &[("neck", 1.0)],
        Part::Tail => &[("tail", 1.0)],
        Part::Jaw => &[("jaw", 1.0)],
        Part::FrontLeg(Side::Left) => &[("left_front_leg", 1.0)],
        Part::FrontLeg(Side::Right) => &[("right_front_leg", 1.0)],
        Part::HindLeg(Side::Left) => &[("left_hind_leg", 1.0)],
        Part::HindLeg(Side::Right) => &[("right_hind_leg", 1.0)],
    }
}

fn part_name(p: Part) -> &'static str {
    match p {
        Part::Head => "head",
        Part::Neck => "neck",
        Part::Tail => "tail",
        Part::Jaw => "jaw",
        Part::FrontLeg(Side::Left) => "left front leg",
        Part::FrontLeg(Side::Right) => "right front leg",
        Part::HindLeg(Side::Left) => "left hind leg",
        Part::HindLeg(Side::Right) => "right hind leg",
    }
}

fn direction_name(d: Direction) -> &'static str {
    match d {
        Direction::Left => "left",
        Direction::Right => "right",
        Direction::Up => "up",
        Direction::Down => "down",
        Direction::Forward => "forward",
        Direction::Back => "back",
        Direction::Out => "out",
        Direction::TiltLeft => "tilted left",
        Direction::TiltRight => "tilted right",
        Direction::Open => "open",
    }
}

/// The scale an amount word gives a clause, and the word as said back.
fn amount(words: &[&str]) -> (f32, &'static str) {
    if words
        .iter()
        .any(|w| ["bit", "little", "slightly", "slight"].contains(w))
    {
        (0.5, " a bit")
    } else if words
        .iter()
        .any(|w| ["lot", "far", "fully", "very", "much", "way", "high", "hard"].contains(w))
    {
        (1.5, " a lot")
    } else {
        (1.0, "")
    }
}

/// "by 40 degrees", "40°", "40 deg": an explicit angle.
fn explicit_degrees(words: &[&str]) -> Option<f32> {
    words.iter().enumerate().find_map(|(i, w)| {
        let (num, unit_here) = match w.strip_suffix('°') {
            Some(n) => (n, true),
            None => (*w, false),
        };
        let v: f32 = num.parse().ok().filter(|v: &f32| v.is_finite())?;
        let unit = unit_here
            || words
                .get(i + 1)
                .is_some_and(|u| ["degrees", "degree", "deg", "°"].contains(u));
        unit.then_some(v.clamp(-180.0, 180.0))
    })
}

/// Example phrases, for the message of a phrase not understood.
pub const EXAMPLES: &[&str] = &[
    "sit",
    "lie down",
    "give a paw",
    "wag the tail",
    "tilt the head",
    "walk",
    "trot",
    "gallop",
    "jump",
    "stand up",
    "look left",
    "look up",
    "turn the head right a bit",
    "raise the left front leg",
    "lift the right hind leg",
    "tail up",
    "open the mouth",
];

fn unknown(text: &str) -> RigError {
    let key = text.trim().to_lowercase();
    let mut known: Vec<&str> = MOTIONS
        .iter()
        .flat_map(|(_, p)| p.iter().copied())
        .chain(STAND.iter().copied())
        .chain(EXAMPLES.iter().copied())
        .filter(|p| !p.contains('_'))
        .collect();
    known.sort_by(|a, b| {
        strsim::normalized_levenshtein(&key, b).total_cmp(&strsim::normalized_levenshtein(&key, a))
    });
    known.dedup();
    RigError::UnknownPhrase {
        text: text.trim().to_string(),
        closest: known
            .iter()
            .take(4)
            .map(|p| format!("`{p}`"))
            .collect::<Vec<_>>()
            .join(", "),
        examples: EXAMPLES.join(", "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(text: &str) -> PoseSpec {
        match understand(text).unwrap().reading {
            Reading::Pose(p) => p,
            r => panic!("{text}: {r:?}"),
        }
    }

    fn degrees(p: &PoseSpec, word: &str) -> Vec3 {
        p.entries
            .iter()
            .filter(|(w, _)| w == word)
            .map(|(_, r)| *r * 180.0 / std::f32::consts::PI)
            .sum()
    }

    #[test]
    fn motion_phrases_name_library_motions() {
        for (text, want) in [
            ("Sit!", "sit"),
            ("sit down, please", "sit"),
            ("give a paw", "give_paw"),
            ("Shake hands", "give_paw"),
            ("lie down", "lie_down"),
            ("wag the tail", "wag_tail"),
            ("make the dog jump", "jump"),
            ("Play bow!", "play_bow"),
            ("dig a hole", "dig"),
            ("shake off the water", "shake_off"),
            ("have a stretch", "stretch"),
            ("roll over", "roll_over"),
            ("roll on its back", "roll_over"),
        ] {
            assert_eq!(
                understand(text).unwrap().reading,
                Reading::Motion(want),
                "{text}"
            );
        }
        assert_eq!(understand("stand up").unwrap().reading, Reading::Stand);
        // Every library motion can be asked for by a phrase.
        for m in super::super::library() {
            assert!(
                MOTIONS.iter().any(|(n, _)| *n == m.name()) || m.name() == "gart_walk",
                "no phrase names {}",
                m.name()
            );
        }
        for (name, _) in MOTIONS {
            assert!(
                super::super::named(name).is_some(),
                "{name} is not a library motion"
            );
        }
    }

    #[test]
    fn clauses_read_part_direction_and_amount() {
        let p = pose("raise the left front leg");
        assert!((degrees(&p, "left_front_leg") - Vec3::new(0.0, -70.0, 0.0)).length() < 1e-3);
        let p = pose("turn the head right a bit");
        let turn = degrees(&p, "head") + degrees(&p, "neck");
        assert!(
            (turn - Vec3::new(0.0, 0.0, -17.5)).length() < 1e-3,
            "{turn}"
        );
        let p = pose("look left and tail up");
        assert!(degrees(&p, "head").z > 0.0 && degrees(&p, "tail").y > 0.0);
        let p = pose("lift the right hind leg by 30 degrees");
        assert!((degrees(&p, "right_hind_leg").length() - 30.0).abs() < 1e-3);
        assert!(degrees(&p, "right_hind_leg").x < 0.0, "out to the right");
        let p = pose("raise the left back leg");
        assert!(degrees(&p, "left_hind_leg").x > 0.0, "out to the left");
        assert!(degrees(&pose("open the mouth"), "jaw").y > 0.0);
    }

    /// Where a joint ends up on the built-in body posed by `text`, against the rest pose.
    fn moved(text: &str, joint: &str) -> Vec3 {
        use smalpets_smal::{BodyParams, Lbs};
        let m = smalpets_smal::quadruped::builtin();
        let rest = BodyParams::zeros(m);
        let posed = crate::pose::apply(&rest, &pose(text).resolve(m));
        let j = m.joint_index(joint).unwrap();
        let at = |p: &BodyParams| {
            let joints = Lbs::new().forward(m, p).unwrap().joints.clone();
            Vec3::from_slice(&joints[3 * j..3 * j + 3])
        };
        at(&posed) - at(&rest)
    }

    #[test]
    fn directions_move_the_body_that_way_in_the_smal_frame() {
        // x forward, y the animal's left, z up.
        assert!(moved("look left", "Mouth").y > 0.02);
        assert!(moved("look right", "Mouth").y < -0.02);
        assert!(moved("look up", "Mouth").z > 0.02);
        assert!(moved("look down", "Mouth").z < -0.02);
        assert!(moved("tail up", "Tail7").z > 0.05);
        assert!(moved("tail down", "Tail7").z < -0.05);
        assert!(moved("tail left", "Tail7").y > 0.05);
        let paw = moved("raise the left front leg", "LFoot");
        assert!(paw.x > 0.05 && paw.z > 0.02, "forward and up: {paw}");
        assert!(
            moved("lift the left hind leg", "LFootBack").y > 0.05,
            "out to the left"
        );
        assert!(
            moved("lift the right hind leg", "RFootBack").y < -0.05,
            "out to the right"
        );
    }

    #[test]
    fn unknown_phrases_list_the_closest_in_one_sentence() {
        for text in ["moonwalk", "sitt", "raise the wings", ""] {
            let e = understand(text).unwrap_err().to_string();
            assert!(e.contains("closest") && !e.contains('\n'), "{e}");
        }
        let e = understand("sitt").unwrap_err().to_string();
        assert!(e.contains("`sit`"), "{e}");
    }
}
