//! The animation quality guard: over a motion, how far the skinned Gaussians drift from
//! the posed body surface and how much their scales stretch, worst case per motion.
//!
//! Face-based skinning carries a Gaussian with the average of its K nearest faces, so
//! where those faces part ways (a bending knee, the fold of a sitting haunch) it can be
//! pulled off the surface it sat on, and a stretched face sum grows it. Both are
//! measured against the rest pose: the offset is the change of a Gaussian's distance to
//! the nearest point of the body mesh (posed vs rest), in body lengths (the rest mesh's
//! largest bounding-box side), over every face ([`MeshDistance::closest_exact`]: the
//! nearest-centroid candidates miss a large torso face when a swung leg's small faces
//! crowd in, which read as 0.025 of drift on Gaussians that stayed on their faces);
//! the stretch is the factor `max(s, 1/s)` its scales were
//! multiplied by. [`MAX_OFFSET`] and [`MAX_STRETCH`] bound the worst Gaussian of any
//! frame, [`MAX_STRETCH_P99`] the 99th percentile: a few Gaussians on the most stretched
//! faces (between a raised leg and the chest) may grow, the coat as a whole may not.
//!
//! Two measures of the body against the ground, as GaussianDog's viewer reports them
//! (max paw-contact error, max floor penetration): a paw that is planted (its lowest
//! point within 1% of the body length of the floor) should stay where it was set down
//! ([`MAX_PAW_SLIDE`]), and no part of the body should sink below the floor
//! ([`MAX_PENETRATION`]). The floor is the rest body's lowest point along the scene's
//! up: where the fitted animal stood, sat or lay.

use smalpets_core::stats::p99;
use smalpets_smal::mesh_distance::{MeshDistance, body_length};

use crate::avatar::Avatar;
use crate::drive::Driver;
use crate::error::RigError;
use crate::motion::Motion;
use crate::motion::ground::{Ground, paw_slide};
use crate::skinning::FaceSkinning;
use glam::Vec3;
use rayon::prelude::*;
use smalpets_smal::{BodyModel, Lbs};
use smalpets_splat::Gaussians;

/// Largest allowed change of a Gaussian's distance to the body surface, in body
/// lengths. 2% of the body length is about a fifth of a leg's thickness on the built-in
/// dog: more would show as splats floating off a folded joint. (Measured on the
/// library: at most 0.3%.)
pub const MAX_OFFSET: f32 = 0.02;
/// Largest allowed scale factor of any one Gaussian (either way). LBS stretches the
/// faces where a limb meets the body: the library's deepest poses (a gallop's
/// stride, a paw raised to shake, the legs folded to lie down) grow a handful of
/// Gaussians there by 2–3× (on the demo dog: gallop 2.3, lie_down 2.0, give_paw 1.8).
/// 3.5× is the bound: beyond it a splat becomes a visible blob.
pub const MAX_STRETCH: f32 = 3.5;
/// Largest allowed 99th percentile of the scale factor over all Gaussians and frames:
/// the coat as a whole keeps its grain. Measured on the library (built-in dog): 1.02
/// (wag_tail) to 1.41 (lie_down, whose folded legs squeeze and stretch the haunches).
pub const MAX_STRETCH_P99: f32 = 1.5;

/// Largest allowed slide of a planted paw along the floor, in body lengths: 2% is
/// about a paw's width on the built-in dog, where a glide starts to show.
pub const MAX_PAW_SLIDE: f32 = 0.02;
/// Largest allowed depth of the body below the floor, in body lengths: 1% sinks a
/// paw's pad, not the paw.
pub const MAX_PENETRATION: f32 = 0.01;

/// The worst cases of one motion.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MotionQuality {
    pub motion: String,
    pub frames: usize,
    /// Worst change of distance to the surface, body lengths, and its frame.
    pub worst_offset: f32,
    pub worst_offset_frame: usize,
    /// 99th percentile of the change of distance over all sampled Gaussians and frames.
    pub offset_p99: f32,
    /// Worst scale factor (≥ 1) and its frame.
    pub worst_stretch: f32,
    pub worst_stretch_frame: usize,
    /// 99th percentile of the scale factor over all Gaussians and frames.
    pub stretch_p99: f32,
    /// Farthest a planted paw slides along the floor, body lengths.
    pub paw_slide: f32,
    /// Deepest the body goes below the floor, body lengths.
    pub floor_penetration: f32,
}

impl MotionQuality {
    /// Whether the motion stays within every bound: the skinning holds and the body
    /// keeps to the ground.
    pub fn passes(&self) -> bool {
        self.skinning_holds() && self.grounded()
    }

    /// Whether the skinning holds: the motion stays within [`MAX_OFFSET`],
    /// [`MAX_STRETCH`] and [`MAX_STRETCH_P99`].
    pub fn skinning_holds(&self) -> bool {
        self.worst_offset <= MAX_OFFSET
            && self.worst_stretch <= MAX_STRETCH
            && self.stretch_p99 <= MAX_STRETCH_P99
    }

    /// Whether the motion keeps to the ground: planted paws within [`MAX_PAW_SLIDE`],
    /// the body within [`MAX_PENETRATION`] of the floor. Playback settles every frame on
    /// the floor and each planted paw's leg holds it where it was set down
    /// ([`crate::motion::ground`]).
    pub fn grounded(&self) -> bool {
        self.paw_slide <= MAX_PAW_SLIDE && self.floor_penetration <= MAX_PENETRATION
    }
}

/// How the baked skinning binds the avatar's Gaussians to the body's parts.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BindingReport {
    pub gaussians: usize,
    /// Gaussians with a face among their K whose part (the model's per-face label, a
    /// joint) is not on the skeleton chain through the part of the face they sit on,
    /// within two joints up or down: bound to another limb (a sibling), or to the torso
    /// across a gap. None when the model has no part labels.
    pub across_parts: Option<usize>,
    /// Gaussians farther than `far` body lengths from the surface (skinning carries
    /// them with faces they do not sit on).
    pub far_from_body: usize,
    pub far: f32,
    /// The farthest Gaussian's distance, body lengths.
    pub max_distance: f32,
}

/// The binding of `skin` (baked on `rest_verts` of `model`) for the rest cloud `g`;
/// `far` is the distance from the surface, in body lengths, beyond which a Gaussian
/// counts as off the body.
pub fn binding_report(
    skin: &FaceSkinning,
    model: &BodyModel,
    rest_verts: &[f32],
    g: &Gaussians,
    far: f32,
) -> BindingReport {
    let mesh = MeshDistance::new(rest_verts, &model.faces);
    let body = body_length(rest_verts);
    let parts = model.face_parts.as_deref();
    let parent = |j: i32| {
        usize::try_from(j)
            .ok()
            .and_then(|j| model.parents.get(j).copied())
            .unwrap_or(-1)
    };
    let up_to_two = |a: u32, b: u32| {
        let p = parent(a as i32);
        p == b as i32 || (p >= 0 && parent(p) == b as i32)
    };
    let adjacent = |a: u32, b: u32| a == b || up_to_two(a, b) || up_to_two(b, a);
    let k = skin.k;
    let (mut across, mut beyond, mut max_distance) = (0, 0, 0.0f32);
    for i in 0..g.len() {
        let on = mesh.closest(Vec3::from_slice(&g.means[3 * i..3 * i + 3]));
        let d = on.distance / body;
        max_distance = max_distance.max(d);
        beyond += (d > far) as usize;
        if let Some(parts) = parts {
            let home = parts[on.face as usize];
            let bound = &skin.faces[i * k..(i + 1) * k];
            across += bound.iter().any(|&f| !adjacent(home, parts[f as usize])) as usize;
        }
    }
    BindingReport {
        gaussians: g.len(),
        across_parts: parts.map(|_| across),
        far_from_body: beyond,
        far,
        max_distance,
    }
}

/// Frame rate, frames and Gaussians of the library check (`motions --check` and every
/// fit's `animation_check`): 24 fps, at most 48 frames per motion, 4000 Gaussians for
/// the surface distance (every Gaussian for the stretch).
pub const CHECK_FPS: f32 = 24.0;
const CHECK_FRAMES: usize = 48;
const CHECK_GAUSSIANS: usize = 4000;

/// The library check as JSON (`report.json`'s `animation_check`, `motions --check
/// --json`): how many motions pass every bound (and how many keep to the ground), each
/// motion's worst cases and verdicts, the bounds.
pub fn check_report(check: &[MotionQuality]) -> serde_json::Value {
    serde_json::json!({
        "passed": check.iter().filter(|q| q.passes()).count(),
        "grounded": check.iter().filter(|q| q.grounded()).count(),
        "motions": check.iter().map(|q| {
            let mut v = serde_json::json!(q);
            v["passes"] = serde_json::json!(q.passes());
            v["skinning_holds"] = serde_json::json!(q.skinning_holds());
            v["grounded"] = serde_json::json!(q.grounded());
            v
        }).collect::<Vec<_>>(),
        "bounds": {
            "worst_offset": MAX_OFFSET,
            "worst_stretch": MAX_STRETCH,
            "stretch_p99": MAX_STRETCH_P99,
            "paw_slide": MAX_PAW_SLIDE,
            "floor_penetration": MAX_PENETRATION,
        },
    })
}

/// The names of the motions in `check` that exceed any bound.
pub fn failing(check: &[MotionQuality]) -> Vec<&str> {
    check
        .iter()
        .filter(|q| !q.passes())
        .map(|q| q.motion.as_str())
        .collect()
}

/// Every motion of the library, measured on `avatar`, the motions in parallel (one
/// driver per worker: the check was one core's work, 5 s of every fit).
pub fn check_library(model: &BodyModel, avatar: &Avatar) -> Result<Vec<MotionQuality>, RigError> {
    crate::motion::library()
        .par_iter()
        .map_init(
            || None,
            |driver: &mut Option<Driver<'_>>, m| {
                let d = match driver {
                    Some(d) => d,
                    None => driver.insert(Driver::new(model, avatar)?),
                };
                measure(d, m, CHECK_FPS, CHECK_FRAMES, CHECK_GAUSSIANS)
            },
        )
        .collect()
}

/// Measures `motion` played at `fps` on the driver's avatar, over at most `max_frames`
/// frames (evenly spread over one play) and at most `max_gaussians` Gaussians (evenly
/// strided) for the surface distance; the stretch is measured on every Gaussian of those
/// frames, the paws and the floor on every frame.
pub fn measure(
    driver: &mut Driver<'_>,
    motion: &Motion,
    fps: f32,
    max_frames: usize,
    max_gaussians: usize,
) -> Result<MotionQuality, RigError> {
    let avatar = driver.avatar();
    let faces = avatar.faces.clone();
    let rest = avatar.gaussians.clone();
    let all = motion.frames_on(driver.model(), avatar, fps, None)?;
    let step = all.len().div_ceil(max_frames.max(1)).max(1);
    let stride = rest.len().div_ceil(max_gaussians.max(1)).max(1);
    let sample: Vec<usize> = (0..rest.len()).step_by(stride).collect();
    let point =
        |g: &smalpets_splat::Gaussians, i: usize| Vec3::from_slice(&g.means[3 * i..3 * i + 3]);
    let body = body_length(&avatar.rest_verts);
    let rest_mesh = MeshDistance::new(&avatar.rest_verts, &faces);
    let d0: Vec<f32> = sample
        .iter()
        .map(|&i| rest_mesh.closest_exact(point(&rest, i)).distance)
        .collect();
    let mut q = MotionQuality {
        motion: motion.name().to_string(),
        frames: 0,
        worst_offset: 0.0,
        worst_offset_frame: 0,
        offset_p99: 0.0,
        worst_stretch: 1.0,
        worst_stretch_frame: 0,
        stretch_p99: 1.0,
        paw_slide: 0.0,
        floor_penetration: 0.0,
    };
    let ground = Ground::new(driver.model(), &avatar.rest_verts, Vec3::from(avatar.up));
    // The ground on every frame (the body alone is cheap to pose): on every
    // `step`-th frame a paw that lifted and landed again in between would read as a
    // slide.
    let mut lbs = Lbs::new();
    let mut paws = Vec::with_capacity(all.len());
    for params in &all {
        let verts = &lbs.forward(driver.model(), params)?.verts;
        paws.push(ground.paws(verts));
        q.floor_penetration = q.floor_penetration.max(ground.penetration(verts));
    }
    let mut offsets = Vec::new();
    let mut stretches = Vec::new();
    for (f, params) in all.iter().enumerate().step_by(step) {
        let g = driver.pose(params)?;
        for (a, b) in g.log_scales.iter().zip(&rest.log_scales).step_by(3) {
            let s = (a - b).abs().exp();
            if s.is_nan() || s > q.worst_stretch {
                q.worst_stretch = if s.is_finite() { s } else { f32::INFINITY };
                q.worst_stretch_frame = f;
            }
            stretches.push(s);
        }
        let g = g.clone();
        let mesh = MeshDistance::new(driver.verts(), &faces);
        for (k, &i) in sample.iter().enumerate() {
            let p = point(&g, i);
            let off = if p.is_finite() {
                (mesh.closest_exact(p).distance - d0[k]).abs() / body
            } else {
                f32::INFINITY
            };
            if off.is_nan() || off > q.worst_offset {
                q.worst_offset = off;
                q.worst_offset_frame = f;
            }
            offsets.push(off);
        }
        q.frames += 1;
    }
    q.paw_slide = paw_slide(&ground, &paws);
    q.offset_p99 = p99(&mut offsets, 0.0);
    q.stretch_p99 = p99(&mut stretches, 1.0);
    Ok(q)
}
