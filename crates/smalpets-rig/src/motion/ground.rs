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
//! The floor is the rest body's lowest point along the scene's up: where the fitted
//! animal stood, sat or lay.

use glam::Vec3;
use smalpets_smal::mesh_distance::body_length;
use smalpets_smal::{BodyModel, BodyParams, Lbs};

use crate::error::RigError;

/// Where the paws and the floor are, found once per avatar: the vertices each paw
/// joint dominates (by skinning weight), the scene's up, the rest body's lowest height
/// (the floor the asset stood on) and the body length.
pub struct Ground {
    paws: Vec<Vec<usize>>,
    up: Vec3,
    floor: f32,
    body: f32,
}

/// Joints whose vertices are the paws, in SMAL's names.
const PAW_JOINTS: [&str; 4] = ["LFoot", "RFoot", "LFootBack", "RFootBack"];

/// A paw counts as planted while its lowest point is within this many body lengths of
/// the floor.
const PLANTED: f32 = 0.01;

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
        let paw_of: Vec<Option<usize>> = PAW_JOINTS.iter().map(|n| model.joint_index(n)).collect();
        let mut paws = vec![Vec::new(); PAW_JOINTS.len()];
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
        paws.retain(|p| !p.is_empty());
        Self {
            paws,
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

    /// How far the lowest point of `verts` is below the floor, body lengths (≥ 0).
    pub fn penetration(&self, verts: &[f32]) -> f32 {
        ((self.floor - lowest(verts, self.up)) / self.body).max(0.0)
    }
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
            let planted: Vec<Vec3> = b
                .iter()
                .zip(&paws)
                .filter(|(a, n)| a.0 <= PLANTED && n.0 <= PLANTED)
                .map(|(a, n)| n.1 - a.1)
                .collect();
            if planted.is_empty() {
                Vec3::ZERO
            } else {
                planted.iter().sum::<Vec3>() / planted.len() as f32
            }
        });
        shift -= glide;
        t += depth * ground.body * ground.up - glide;
        f.transl = t.to_array();
        for p in &mut paws {
            p.1 -= glide;
        }
        before = Some(paws);
    }
    Ok(())
}
