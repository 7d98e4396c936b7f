//! The ground under an avatar: where its floor is, which vertices are its paws, and
//! playback that keeps the body on the floor and planted paws where they were set down.
//!
//! The library's motions are joint angles and root offsets keyed on a generic body:
//! they know nothing of an avatar's legs, so played as keyed a `sit` can sink the
//! haunches into the floor and a walk can glide its planted paws. [`settle`] corrects
//! the root of every frame in turn: it lifts a frame that would put any of the body
//! below the floor (never lowers one: a jump stays in the air), then moves the body
//! back by the mean glide of the paws that were planted on the frame before and still
//! are, so that they stay put and the body travels over them, as an animal walks.
//! What the mean leaves (paws that part ways: a keyed stride longer on one side, a hip
//! sway) each leg takes up itself: its shoulder and elbow (hip and knee) turn by the
//! least rotations (damped least squares on their linearisation) that carry its paw
//! back onto the spot it was set down on, at the height it was set down at (the spot
//! of the frame it landed, not of the frame before, so that small misses do not add
//! up). A paw the motion lifts is let go by degrees: held fully while the keyed paw is
//! within the planted band, not at all once it is keyed 3% of the body length above
//! the floor. (Held only while inside the band, a paw the motion slides forward at the band's
//! edge, as `lie_down` stretches the front legs out, was dragged along the floor:
//! 0.081 body lengths on the Quaternius wolf's fit; 0.001 with the fade.)
//! The floor is the rest body's lowest point along the scene's up: where the fitted
//! animal stood, sat or lay.

use glam::{Mat3, Quat, Vec3};
use smalpets_smal::mesh_distance::body_length;
use smalpets_smal::{BodyModel, BodyParams, Lbs};

use super::Posture;
use crate::error::RigError;
use smalpets_smal::LEGS;

/// Where the paws and the floor are, found once per avatar: the vertices each paw
/// joint dominates (by skinning weight), the scene's up, the rest body's lowest height
/// (the floor the asset stood on) and the body length.
pub struct Ground {
    paws: Vec<Vec<usize>>,
    /// Per paw, its joint and the top and middle joints of its leg (shoulder and
    /// elbow, hip and knee), which carry it.
    legs: Vec<(usize, Option<(usize, usize)>)>,
    /// Per paw, the joints of its leg the model has, top to paw.
    chains: Vec<Vec<usize>>,
    up: Vec3,
    floor: f32,
    body: f32,
}

/// A paw counts as planted while its lowest point is within this many body lengths of
/// the floor.
const PLANTED: f32 = 0.01;
/// Height (body lengths) at which a planted paw the motion lifts is let go entirely.
const RELEASE: f32 = 3.0 * PLANTED;

/// Body lengths above where the posture holds it up to which a paw counts as on the
/// ground: as high as the library's walk lifts a paw mid-swing (0.049 on the built-in
/// dog), so a paw on uneven ground or mid-stride keeps its leg as fitted.
pub const HELD_UP: f32 = 0.06;
/// Body lengths from which a paw is held up entirely: as high as `give_paw` raises
/// one (0.18).
pub const HELD_HIGH: f32 = 0.18;

/// Leg lengths above the lowest paw below which a leg's top joint counts as folded
/// under the body for a stepping motion: a tenth of a leg above
/// [`super::posture::LOWERED`], below which hips and shoulders count as lowered (the
/// built-in dog holds them at 1.03–1.07 standing, 0.50 lying).
pub const FOLDED_UNDER: f32 = super::posture::LOWERED + 0.1;
/// How far below [`FOLDED_UNDER`] a leg is held entirely.
pub const FOLDED_BAND: f32 = 0.2;

/// The lowest height of flat `verts` (`V × 3`) along `up`.
fn lowest(verts: &[f32], up: Vec3) -> f32 {
    verts
        .chunks_exact(3)
        .map(|v| Vec3::from_slice(v).dot(up))
        .fold(f32::MAX, f32::min)
}

impl Ground {
    pub fn new(model: &BodyModel, rest_verts: &[f32], up: Vec3) -> Self {
        let floor = lowest(rest_verts, up);
        let paw_of: Vec<Option<usize>> = LEGS
            .iter()
            .map(|l| model.joint_index(l.joints[3]))
            .collect();
        let mut paws = vec![Vec::new(); LEGS.len()];
        for v in 0..model.weights.rows() {
            let dominant = model
                .weights
                .row(v)
                .fold(
                    (usize::MAX, 0.0),
                    |b, (j, w)| if w > b.1 { (j, w) } else { b },
                )
                .0;
            if let Some(p) = paw_of.iter().position(|&j| j == Some(dominant)) {
                paws[p].push(v);
            }
        }
        let mut chains = Vec::new();
        let (paws, legs) = paws
            .into_iter()
            .zip(paw_of.iter().zip(&LEGS))
            .filter_map(|(p, (j, leg))| Some((p, (*j)?, leg)).filter(|x| !x.0.is_empty()))
            .map(|(p, j, leg)| {
                let joints = leg.joints.map(|n| model.joint_index(n));
                chains.push(joints.iter().flatten().copied().collect());
                (p, (j, joints[0].zip(joints[1])))
            })
            .unzip();
        Self {
            paws,
            legs,
            chains,
            up,
            floor,
            body: body_length(rest_verts),
        }
    }

    /// Per paw in one posed mesh: its lowest height above the floor (body lengths) and
    /// its centre on the floor plane.
    pub fn paws(&self, verts: &[f32]) -> Vec<(f32, Vec3)> {
        let at = |v: usize| Vec3::from_slice(&verts[3 * v..3 * v + 3]);
        self.paws
            .iter()
            .map(|p| {
                let low = p
                    .iter()
                    .map(|&v| at(v).dot(self.up))
                    .fold(f32::MAX, f32::min);
                let c = p.iter().map(|&v| at(v)).sum::<Vec3>() / p.len() as f32;
                ((low - self.floor) / self.body, c - c.dot(self.up) * self.up)
            })
            .collect()
    }

    /// Per joint, how far a motion's rotations are held back on it (0: played in full,
    /// 1: not at all).
    ///
    /// Held are the joints of each leg whose paw `base` holds higher above the lowest
    /// paw than `posture` holds it, by more than [`HELD_UP`], fully from [`HELD_HIGH`]
    /// (linear between). A walk swings each leg about its fitted pose, so a leg fitted
    /// raised (a pawing horse: the SPAR3D horse's right fore, 0.40 body lengths up)
    /// swings higher still, its hoof up past the back; put down instead, its splats,
    /// fitted to a folded leg, spread over a straight one. Held as fitted, it stays the
    /// leg the views showed while the others walk.
    ///
    /// For a motion that steps (`stepping`: a gait), so are the legs folded under the
    /// body: those whose top joint (hip or shoulder) stands lower above the lowest paw
    /// than [`FOLDED_UNDER`] leg lengths, fully [`FOLDED_BAND`] below it (linear between;
    /// [`super::posture::LOWERED`] is the band's middle). A sitting dog's haunches
    /// (hip at 0.41–0.46 on the SPAR3D husky) are folded as far as a knee goes, and
    /// the stride's fold on top crumples the shin into the thigh; standing them up
    /// unfolds splats that were fitted to a fold over a straight leg. A body with a leg
    /// folded under it does not travel (the paw would drag), so a gait's legs step on
    /// the spot: `Held::stride`.
    pub fn held_up(
        &self,
        model: &BodyModel,
        base: &BodyParams,
        posture: &Posture,
        stepping: bool,
    ) -> Result<Held, RigError> {
        let mut lbs = Lbs::new();
        let mut heights = |p: &BodyParams| -> Result<(Vec<f32>, Vec<f32>), RigError> {
            let posed = lbs.forward(model, p)?;
            let paws: Vec<f32> = self.paws(&posed.verts).iter().map(|x| x.0).collect();
            let low = paws.iter().copied().fold(f32::MAX, f32::min);
            let floor = self.floor + low * self.body;
            // Each leg's top joint above the lowest paw, in lengths of the leg.
            let at = |js: &[f32], j: usize| Vec3::from_slice(&js[3 * j..3 * j + 3]);
            let tops = self
                .chains
                .iter()
                .map(|c| {
                    let length: f32 = c
                        .windows(2)
                        .map(|b| {
                            at(&posed.rest_joints, b[0]).distance(at(&posed.rest_joints, b[1]))
                        })
                        .sum();
                    (at(&posed.joints, c[0]).dot(self.up) - floor) / (p.scale * length).max(1e-9)
                })
                .collect();
            Ok((paws.iter().map(|x| x - low).collect(), tops))
        };
        let (held, tops) = heights(base)?;
        let mut standing = base.clone();
        standing.pose = posture.pose();
        let (kept, _) = heights(&standing)?;
        let mut out = Held {
            joints: vec![0.0; model.num_joints()],
            stride: 1.0,
        };
        for (((chain, h), k), top) in self.chains.iter().zip(&held).zip(&kept).zip(&tops) {
            let raised = ((h - k - HELD_UP) / (HELD_HIGH - HELD_UP)).clamp(0.0, 1.0);
            let folded = if stepping {
                ((FOLDED_UNDER - top) / FOLDED_BAND).clamp(0.0, 1.0)
            } else {
                0.0
            };
            for &j in chain {
                out.joints[j] = raised.max(folded);
            }
            out.stride = out.stride.min(1.0 - folded);
        }
        Ok(out)
    }

    /// How far the lowest point of `verts` is below the floor, body lengths (≥ 0).
    pub fn penetration(&self, verts: &[f32]) -> f32 {
        ((self.floor - lowest(verts, self.up)) / self.body).max(0.0)
    }
}

/// What a motion holds back on one avatar ([`Ground::held_up`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Held {
    /// Per joint: 0 plays the motion's rotation in full, 1 not at all.
    pub joints: Vec<f32>,
    /// The share of its stride a gait keeps (and so of its no-slip travel): a seated
    /// dog's front legs swept through a stance its haunches hold in place would slide.
    pub stride: f32,
}

/// Paw sliding over a sequence of posed meshes: for each paw, over each run of frames
/// in which it is planted, the farthest its centre moves along the floor from where
/// it was set down, in body lengths; the worst of all.
pub fn paw_slide(ground: &Ground, frames: &[Vec<(f32, Vec3)>]) -> f32 {
    let mut worst = 0.0f32;
    for p in 0..ground.paws.len() {
        let mut down: Option<Vec3> = None;
        for f in frames {
            let (h, c) = f[p];
            if h <= PLANTED {
                let at = *down.get_or_insert(c);
                worst = worst.max(c.distance(at) / ground.body);
            } else {
                down = None;
            }
        }
    }
    worst
}

/// Keeps `frames` (body parameters of consecutive frames) on `ground`: see the module
/// documentation.
pub fn settle(
    frames: &mut [BodyParams],
    model: &BodyModel,
    ground: &Ground,
) -> Result<(), RigError> {
    let mut lbs = Lbs::new();
    let mut before: Option<Vec<(f32, Vec3)>> = None;
    let mut shift = Vec3::ZERO;
    let mut anchors: Vec<Option<(f32, Vec3)>> = vec![None; ground.paws.len()];
    let planted = |a: &(f32, Vec3), n: &(f32, Vec3)| a.0 <= PLANTED && n.0 <= PLANTED;
    for f in frames.iter_mut() {
        let mut t = Vec3::from(f.transl) + shift;
        f.transl = t.to_array();
        let verts = &lbs.forward(model, f)?.verts;
        let depth = ground.penetration(verts);
        let mut paws = ground.paws(verts);
        for p in &mut paws {
            p.0 += depth;
        }
        // The mean glide of the paws planted then and now.
        let glide = before.as_ref().map_or(Vec3::ZERO, |b| {
            let glides: Vec<Vec3> = b
                .iter()
                .zip(&paws)
                .filter(|(a, n)| planted(a, n))
                .map(|(a, n)| n.1 - a.1)
                .collect();
            if glides.is_empty() {
                Vec3::ZERO
            } else {
                glides.iter().sum::<Vec3>() / glides.len() as f32
            }
        });
        shift -= glide;
        t += depth * ground.body * ground.up - glide;
        f.transl = t.to_array();
        // Each planted paw's own glide, taken up by its leg: fully while the keyed
        // paw stays within the planted band, fading out as the motion lifts it to
        // `RELEASE`, so a paw leaves its spot smoothly instead of dragging at the band's edge.
        let hold: Vec<f32> = paws
            .iter()
            .map(|p| ((RELEASE - p.0) / (RELEASE - PLANTED)).clamp(0.0, 1.0))
            .collect();
        if anchors
            .iter()
            .zip(&hold)
            .any(|(a, &w)| a.is_some() && w > 0.0)
        {
            for _ in 0..LOCK_ROUNDS {
                let posed = lbs.forward(model, f)?;
                let now = ground.paws(&posed.verts);
                let joints = posed.joints.clone();
                let moves: Vec<_> = anchors
                    .iter()
                    .zip(&ground.legs)
                    .enumerate()
                    .filter_map(|(p, (a, &(paw, leg)))| {
                        let (leg, a) = (leg?, a.as_ref()?);
                        let lift = if paws[p].0 <= PLANTED {
                            a.0 - now[p].0
                        } else {
                            0.0
                        };
                        let by = hold[p] * (a.1 - now[p].1) + lift * ground.body * ground.up;
                        Some((leg, paw, by))
                    })
                    .collect();
                if moves.iter().all(|m| m.2.length() <= LOCKED * ground.body) {
                    break;
                }
                for (leg, paw, by) in moves {
                    reach(f, model, &joints, leg, paw, by);
                }
            }
        }
        // Where the paws ended, with the body now on the floor; a paw on the floor keeps
        // the spot it was set down on, one off it lets go.
        let ended = ground.paws(&lbs.forward(model, f)?.verts);
        for (a, e) in anchors.iter_mut().zip(&ended) {
            if e.0 <= PLANTED {
                a.get_or_insert(*e);
            } else {
                *a = None;
            }
        }
        before = Some(ended);
    }
    Ok(())
}

/// Most rounds of the per-leg lock per frame (each poses the body once): a linearised
/// step undershoots a paw the motion carries far in one frame (the SPAR3D tabby's fit,
/// its front paw lifting off at the end of `dig`: 0.0245 body lengths of slide after 2
/// rounds, 0.0037 after 6).
const LOCK_ROUNDS: usize = 6;
/// Body lengths within which every held paw counts as back on its spot, which ends the
/// rounds early.
const LOCKED: f32 = 1e-4;

/// Turns the leg joints `(top, mid)` of `f` by the least rotations (about their own
/// positions, damped least squares on the linearisation) that move joint `paw` by `by`
/// (world units), given the posed `joints` of `f`.
fn reach(
    f: &mut BodyParams,
    model: &BodyModel,
    joints: &[f32],
    (top, mid): (usize, usize),
    paw: usize,
    by: Vec3,
) {
    let at = |j: usize| Vec3::from_slice(&joints[3 * j..3 * j + 3]);
    let (rt, rm) = (at(paw) - at(top), at(paw) - at(mid));
    if by.length_squared() < 1e-16 || rt.length_squared() < 1e-12 {
        return;
    }
    // A rotation ω at joint j moves the paw by ω × r_j: the Jacobian is [−[r_t]×, −[r_m]×],
    // so J Jᵀ = Σ (‖r‖² I − r rᵀ), and the least-norm step is ω_j = r_j × y with
    // (J Jᵀ + λI) y = by.
    let gram = |r: Vec3| Mat3::from_diagonal(Vec3::splat(r.length_squared())) - outer(r, r);
    let damping = 1e-3 * rt.length_squared();
    let m = gram(rt) + gram(rm) + Mat3::from_diagonal(Vec3::splat(damping));
    if m.determinant().abs() < 1e-20 {
        return;
    }
    let y = m.inverse() * by;
    let (wt, wm) = (rt.cross(y), rm.cross(y));
    let local = |f: &BodyParams, j: usize| {
        Quat::from_scaled_axis(Vec3::from_slice(&f.pose[3 * j..3 * j + 3]))
    };
    // The world rotation of joint j's parent: the global orientation, then the chain.
    let parent_of = |f: &BodyParams, j: usize| {
        let mut q = Quat::IDENTITY;
        let mut k = model.parents[j];
        while k >= 0 {
            q = local(f, k as usize) * q;
            k = model.parents[k as usize];
        }
        Quat::from_scaled_axis(Vec3::from_array(f.global_orient)) * q
    };
    for (j, w) in [(top, wt), (mid, wm)] {
        let parent = parent_of(f, j);
        let turn = Quat::from_scaled_axis(parent.inverse() * w);
        let r = (turn * local(f, j)).normalize().to_scaled_axis();
        f.pose[3 * j..3 * j + 3].copy_from_slice(&r.to_array());
    }
}

fn outer(a: Vec3, b: Vec3) -> Mat3 {
    Mat3::from_cols(a * b.x, a * b.y, a * b.z)
}
