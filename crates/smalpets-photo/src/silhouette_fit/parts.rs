//! A discrete search over where each movable part points, for a pose fit whose target
//! may be far from every start (`repose --target`: a leg raised, the head turned, the
//! tail up). Gradient descent on a silhouette cannot find these: a body leg hanging
//! straight down where the target's leg reaches forward has no gradient towards an
//! outline it does not touch (the multi-view body fit's leg search meets the same:
//! `smalpets_fit::body_fit`). So each part in turn tries a grid of rotations of its top
//! joint about the parent's axes, scored by the hard IoU of the body's triangle
//! coverage against the mask, and keeps the best when it explains more of the outline
//! by [`GAIN`]; two rounds let a part settle once the others have moved out of its way.

use glam::{Quat, Vec3};
use smalpets_core::camera::Camera;
use smalpets_fit::silhouette::{coverage, hard_iou};
use smalpets_smal::{BodyModel, BodyParams, Lbs};

use crate::PhotoError;

/// Mean IoU a move must add to be kept: below it, a move only trades pixels between a
/// part and the body it lies over.
const GAIN: f32 = 0.002;
/// Passes over the parts.
const ROUNDS: usize = 2;

/// A part: its joints with the share of a tried rotation each takes (a tail curls along
/// its length, a look turns the neck a little and the head the rest), and the
/// rotations (axis-angle, radians, in the parent's frame: x forward, y left, z up)
/// tried.
struct Part {
    joints: &'static [(&'static str, f32)],
    tries: fn() -> Vec<Vec3>,
    /// The joints below a leg's top, which its tries also make from the leg held
    /// straight (all of its joints at rest): a leg the start folded (a sitting avatar's
    /// haunches) can then reach an outline's straight running leg, which swinging its
    /// top joint alone never gives.
    below: &'static [&'static str],
}

/// IoU a move must add per radian it turns, on top of [`GAIN`]: one outline has many
/// explanations (a far hind leg swung out or forward, a tail lifted or swung), and the
/// smallest change from the start is the likeliest.
const GAIN_PER_RADIAN: f32 = 0.01;

/// Legs swing forward and back (about y, up to 1.2 rad: a paw given, a leg reaching in
/// a gallop) and out to the side (about x), a front leg a little (a shoulder barely
/// abducts), a hind leg far (a hind leg lifted).
fn front_leg_tries() -> Vec<Vec3> {
    leg_grid(&[-0.3, 0.0, 0.3])
}

fn hind_leg_tries() -> Vec<Vec3> {
    leg_grid(&[-0.8, -0.4, 0.0, 0.4, 0.8])
}

fn leg_grid(outs: &'static [f32]) -> Vec<Vec3> {
    let swings = [-1.2f32, -0.9, -0.6, -0.3, 0.0, 0.3, 0.6];
    swings
        .iter()
        .flat_map(|&s| outs.iter().map(move |&o| Vec3::new(o, s, 0.0)))
        .collect()
}

/// The head turns (about z) and nods (about y).
fn head_tries() -> Vec<Vec3> {
    let turns = [-0.8f32, -0.4, 0.0, 0.4, 0.8];
    let nods = [-0.5f32, -0.25, 0.0, 0.25, 0.5];
    turns
        .iter()
        .flat_map(|&t| nods.iter().map(move |&n| Vec3::new(0.0, n, t)))
        .collect()
}

/// The tail's base lifts or drops (about y) and swings (about z).
fn tail_tries() -> Vec<Vec3> {
    let lifts = [-0.9f32, -0.45, 0.0, 0.45, 0.9];
    let swings = [-0.6f32, 0.0, 0.6];
    lifts
        .iter()
        .flat_map(|&l| swings.iter().map(move |&s| Vec3::new(0.0, l, s)))
        .collect()
}

const TAIL: &[(&str, f32)] = &[
    ("Tail1", 1.0 / 7.0),
    ("Tail2", 1.0 / 7.0),
    ("Tail3", 1.0 / 7.0),
    ("Tail4", 1.0 / 7.0),
    ("Tail5", 1.0 / 7.0),
    ("Tail6", 1.0 / 7.0),
    ("Tail7", 1.0 / 7.0),
];

const PARTS: [Part; 6] = [
    Part {
        joints: &[("LLeg1", 1.0)],
        tries: front_leg_tries,
        below: &["LLeg2", "LLeg3", "LFoot"],
    },
    Part {
        joints: &[("RLeg1", 1.0)],
        tries: front_leg_tries,
        below: &["RLeg2", "RLeg3", "RFoot"],
    },
    Part {
        joints: &[("LLegBack1", 1.0)],
        tries: hind_leg_tries,
        below: &["LLegBack2", "LLegBack3", "LFootBack"],
    },
    Part {
        joints: &[("RLegBack1", 1.0)],
        tries: hind_leg_tries,
        below: &["RLegBack2", "RLegBack3", "RFootBack"],
    },
    Part {
        joints: &[("Neck", 0.4), ("Head", 0.6)],
        tries: head_tries,
        below: &[],
    },
    Part {
        joints: TAIL,
        tries: tail_tries,
        below: &[],
    },
];

/// Searches the parts of `params`' pose against `mask` (coverage ≥ ½ counts, row-major
/// at `camera`'s size), the body's coverage grown by `rim` pixels ([`super::splats`]);
/// returns how many moves were kept. Joints `model` lacks are skipped.
pub fn search_parts(
    model: &BodyModel,
    params: &mut BodyParams,
    camera: &Camera,
    mask: &[f32],
    rim: f32,
) -> Result<usize, PhotoError> {
    let mut lbs = Lbs::new();
    let size = (camera.width() as usize, camera.height() as usize);
    let (mut buf, mut grown, mut from) = (Vec::new(), Vec::new(), Vec::new());
    let mut score = |p: &BodyParams| -> Result<f32, PhotoError> {
        let verts = &lbs.forward(model, p)?.verts;
        coverage(&model.faces, verts, camera, &mut buf);
        super::splats::dilate(&buf, size, rim, &mut grown, &mut from);
        Ok(hard_iou(&grown, mask))
    };
    let mut best = score(params)?;
    let mut moved = 0;
    for _ in 0..ROUNDS {
        for part in &PARTS {
            let joints: Vec<(usize, f32)> = part
                .joints
                .iter()
                .filter_map(|&(n, share)| Some((model.joint_index(n)?, share)))
                .collect();
            if joints.is_empty() {
                continue;
            }
            let below: Vec<usize> = part
                .below
                .iter()
                .filter_map(|n| model.joint_index(n))
                .collect();
            let turned = |r: Vec3, straight: bool| {
                let mut p = params.clone();
                if straight {
                    for &j in below.iter().chain(joints.iter().map(|(j, _)| j)) {
                        p.pose[3 * j..3 * j + 3].fill(0.0);
                    }
                }
                for &(j, share) in &joints {
                    let here = Quat::from_scaled_axis(Vec3::from_slice(&p.pose[3 * j..3 * j + 3]));
                    let q = (Quat::from_scaled_axis(r * share) * here).normalize();
                    p.pose[3 * j..3 * j + 3].copy_from_slice(&q.to_scaled_axis().to_array());
                }
                p
            };
            let mut found = None;
            let mut best_gain = 0.0;
            let starts: &[bool] = if below.is_empty() {
                &[false]
            } else {
                &[false, true]
            };
            for (r, &straight) in (part.tries)()
                .into_iter()
                .flat_map(|r| starts.iter().map(move |s| (r, s)))
            {
                if r == Vec3::ZERO && !straight {
                    continue;
                }
                let trial = turned(r, straight);
                let gain = score(&trial)? - best - GAIN - GAIN_PER_RADIAN * r.length();
                if gain > best_gain {
                    best_gain = gain;
                    found = Some(trial);
                }
            }
            if let Some(p) = found {
                *params = p;
                best = score(params)?;
                moved += 1;
            }
        }
    }
    Ok(moved)
}
