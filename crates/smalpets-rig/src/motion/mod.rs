//! Motions: what an avatar does over time, as one set of body parameters per frame.
//!
//! A motion is a keyframed [`clip`], a procedural [`gait`], or a per-frame
//! [`PoseSequence`] (GART-style pose arrays). The library ships as TOML data files
//! (`crates/smalpets-rig/motions/`, embedded in the program); a file path plays the
//! same way. Every motion is applied on top of an avatar's fitted parameters: joint
//! rotations compose with the fitted pose, and the root offset moves the body along
//! its own forward/left/up axes (scaled by the avatar's global scale), so any motion
//! plays on any avatar of any body model. Keys marked `from_stand` are measured from
//! the standing body instead and play relative to the avatar's [`posture`], so a clip
//! that sits a standing dog down leaves a sitting one seated.
//!
//! Motion file (TOML):
//! ```toml
//! description = "one line for `smalpets motions`"
//! duration = 2.0   # seconds (default: the last key's time)
//! loop = true      # wrap the last key back to the first
//! [[key]]
//! time = 0.0
//! ease = "in_out"  # linear | in | out | in_out: the segment arriving at this key
//! from_stand = false # true: pose and root are from the standing body, not the avatar's
//! root = [0, 0, 0] # forward, left, up in body lengths
//! pose = { tail = [0, 0, 30], left_front_leg = [0, -40, 0] }  # degrees
//! ```
//! or a `[gait]` table (see [`gait::Gait`]), or a `[sequence]` table with `fps`,
//! `loop` and `poses` (per frame, J × 3 axis-angle radians).

pub mod clip;
pub mod gait;
pub mod ground;
mod library;
pub mod phrase;
pub mod posture;

use std::path::Path;

use glam::{Quat, Vec3};
use smalpets_smal::{BodyModel, BodyParams};

use crate::error::RigError;
use crate::pose;
use crate::sequence::PoseSequence;
use clip::{Clip, KeyFile, PreparedClip};
use gait::{Gait, PreparedGait};
pub use library::{LIBRARY, library, named};
pub use posture::{POSTURES, Posture, start_pose};

/// What a motion is made of.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionKind {
    Clip(Clip),
    Gait(Gait),
    Sequence(PoseSequence),
}

/// A named motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    name: String,
    description: String,
    pub kind: MotionKind,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct MotionFile {
    description: Option<String>,
    duration: Option<f32>,
    #[serde(rename = "loop", default)]
    looping: bool,
    #[serde(default)]
    key: Vec<KeyFile>,
    gait: Option<Gait>,
    sequence: Option<serde_json::Value>,
}

impl Motion {
    /// The motion's name (the library name or the file's stem).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// One line saying what it does.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Parses a TOML motion file's text; `path` names it in errors.
    pub fn from_toml(name: &str, text: &str, path: &Path) -> Result<Self, RigError> {
        let f: MotionFile =
            toml::from_str(text).map_err(|e| RigError::bad_file(path, pose::oneline(&e)))?;
        let what = path.display().to_string();
        let kind = match (f.key.is_empty(), f.gait, f.sequence) {
            (false, None, None) => {
                MotionKind::Clip(Clip::new(&f.key, f.duration, f.looping, &what)?)
            }
            (true, Some(g), None) => {
                g.check(&what)?;
                MotionKind::Gait(g)
            }
            (true, None, Some(mut s)) => {
                if let Some(obj) = s.as_object_mut() {
                    obj.entry("loop").or_insert(f.looping.into());
                }
                MotionKind::Sequence(PoseSequence::from_value(&s, path)?)
            }
            _ => {
                return Err(RigError::bad_file(
                    path,
                    "a motion file needs exactly one of [[key]] entries, a [gait] table or a [sequence] table",
                ));
            }
        };
        let m = Self {
            name: name.to_string(),
            description: f.description.unwrap_or_default(),
            kind,
        };
        // Names are checked against SMAL's joints and the plain words: a motion plays
        // on any model, skipping joints it lacks.
        if let MotionKind::Clip(c) = &m.kind {
            let smal: Vec<String> = smalpets_smal::SMAL_JOINT_NAMES
                .iter()
                .map(|s| s.to_string())
                .collect();
            for k in &c.keys {
                k.pose
                    .check_names(&smal, false)
                    .map_err(|e| RigError::bad_file(path, e.to_string()))?;
            }
        }
        Ok(m)
    }

    /// A pose sequence as a motion named after its file.
    pub fn from_sequence(name: &str, seq: PoseSequence) -> Self {
        let description = format!(
            "pose sequence: {} frames at {} fps",
            seq.poses.len(),
            seq.fps
        );
        Self {
            name: name.to_string(),
            description,
            kind: MotionKind::Sequence(seq),
        }
    }

    /// Seconds of one play (one cycle for a gait).
    pub fn duration(&self) -> f32 {
        match &self.kind {
            MotionKind::Clip(c) => c.duration,
            MotionKind::Gait(g) => g.cycle,
            MotionKind::Sequence(s) => s.duration(),
        }
    }

    /// Whether it repeats seamlessly.
    pub fn looping(&self) -> bool {
        match &self.kind {
            MotionKind::Clip(c) => c.looping,
            MotionKind::Gait(_) => true,
            MotionKind::Sequence(s) => s.looping,
        }
    }

    /// Frames in one play at `fps`: a loop leaves out its closing frame (it is the
    /// first), a one-shot motion includes both ends.
    pub fn frame_count(&self, fps: f32) -> usize {
        let n = (self.duration() * fps).round().max(0.0) as usize;
        if self.looping() { n.max(1) } else { n + 1 }
    }

    /// One play at `fps`, applied on top of `base` (the avatar's fitted parameters,
    /// found in `posture`).
    pub fn frames(
        &self,
        model: &BodyModel,
        base: &BodyParams,
        posture: &Posture,
        fps: f32,
    ) -> Vec<BodyParams> {
        self.frames_n(model, base, posture, fps, self.frame_count(fps))
    }

    /// `n` frames at `fps` from the start (a loop repeats; a one-shot holds its end).
    pub fn frames_n(
        &self,
        model: &BodyModel,
        base: &BodyParams,
        posture: &Posture,
        fps: f32,
        n: usize,
    ) -> Vec<BodyParams> {
        let player = self.player(model, base, posture, None);
        self.times(fps, n).map(|t| player.at(base, t)).collect()
    }

    /// The times of `n` frames at `fps` from the start: a loop is timed so that a whole
    /// number of frames spans it (its frame count at `fps` over its duration), so
    /// repeating the frames closes the loop exactly.
    fn times(&self, fps: f32, n: usize) -> impl Iterator<Item = f32> {
        let dt = if self.looping() {
            self.duration() / self.frame_count(fps) as f32
        } else {
            1.0 / fps
        };
        (0..n).map(move |i| i as f32 * dt)
    }

    /// `n` frames (one play for `None`) of the motion on `avatar`: on top of its fitted
    /// parameters, from its posture, holding still the legs it holds up (and, for a
    /// gait, the legs folded under it: [`ground::Ground::held_up`]), and kept on its
    /// ground ([`ground::settle`]: no frame sinks the body below its floor, planted paws
    /// stay where they were set down).
    pub fn frames_on(
        &self,
        model: &BodyModel,
        avatar: &crate::avatar::Avatar,
        fps: f32,
        n: Option<usize>,
    ) -> Result<Vec<BodyParams>, RigError> {
        let posture = avatar.posture_on(model);
        let n = n.unwrap_or_else(|| self.frame_count(fps));
        let ground = ground::Ground::new(model, &avatar.rest_verts, Vec3::from(avatar.up));
        let stepping = matches!(self.kind, MotionKind::Gait(_));
        let held = ground.held_up(model, &avatar.params, &posture, stepping)?;
        let player = self.player(model, &avatar.params, &posture, Some(held));
        let mut frames: Vec<BodyParams> = self
            .times(fps, n)
            .map(|t| player.at(&avatar.params, t))
            .collect();
        ground::settle(&mut frames, model, &ground)?;
        Ok(frames)
    }

    /// The motion bound to `model` and `base`, holding back what `held` says.
    fn player(
        &self,
        model: &BodyModel,
        base: &BodyParams,
        posture: &Posture,
        held: Option<ground::Held>,
    ) -> Player {
        let joints = rest_joints(model, &base.betas);
        let body_length = body_length(&joints);
        let kind = match &self.kind {
            MotionKind::Clip(c) => Prepared::Clip(c.prepare(model, posture)),
            MotionKind::Gait(g) => {
                let g = Gait {
                    stride: g.stride * held.as_ref().map_or(1.0, |h| h.stride),
                    ..*g
                };
                Prepared::Gait(g.prepare(model, &joints))
            }
            MotionKind::Sequence(s) => Prepared::Sequence(s.clone(), model.num_joints()),
        };
        Player {
            kind,
            body_length,
            orient: Quat::from_scaled_axis(Vec3::from_array(base.global_orient)),
            held,
        }
    }
}

/// The rest skeleton's joints for `betas` (the mean shape's if they do not fit).
fn rest_joints(model: &BodyModel, betas: &[f32]) -> Vec<f32> {
    smalpets_smal::lbs::rest_joints(model, betas)
        .or_else(|_| smalpets_smal::lbs::rest_joints(model, &[]))
        .unwrap_or_default()
}

/// The unit of root offsets: the rest skeleton's extent along the body (x).
fn body_length(joints: &[f32]) -> f32 {
    let xs = joints.chunks_exact(3).map(|j| j[0]);
    let (lo, hi) = xs.fold((f32::MAX, f32::MIN), |(l, h), x| (l.min(x), h.max(x)));
    if hi > lo { hi - lo } else { 1.0 }
}

enum Prepared {
    Clip(PreparedClip),
    Gait(PreparedGait),
    Sequence(PoseSequence, usize),
}

/// A motion bound to one model and avatar.
struct Player {
    kind: Prepared,
    body_length: f32,
    orient: Quat,
    /// What the avatar holds back (none: the motion plays in full).
    held: Option<ground::Held>,
}

impl Player {
    /// Joint rotations on top of the base pose and root offset (model units, body
    /// frame) at `t` seconds.
    fn deltas(&self, t: f32) -> (Vec<Quat>, Vec3) {
        match &self.kind {
            Prepared::Clip(c) => {
                let (d, r) = c.sample(t);
                (d, r * self.body_length)
            }
            Prepared::Gait(g) => g.sample(t),
            Prepared::Sequence(s, joints) => s.sample(t, *joints),
        }
    }

    fn at(&self, base: &BodyParams, t: f32) -> BodyParams {
        let (mut deltas, root) = self.deltas(t);
        if let Some(held) = &self.held {
            for (d, &w) in deltas.iter_mut().zip(&held.joints) {
                *d = d.slerp(Quat::IDENTITY, w);
            }
        }
        let mut p = pose::apply(base, &deltas);
        let shift = base.scale * (self.orient * root);
        for c in 0..3 {
            p.transl[c] += shift[c];
        }
        p
    }
}

/// A library motion by name (case-insensitive, `-` as `_`; a library name wins over a
/// file or folder of that name), or a motion file: `.toml`
/// (clip, gait or sequence), `.json` or `.npz` (a pose sequence).
pub fn resolve(spec: &str) -> Result<Motion, RigError> {
    if let Some(m) = named(spec) {
        return Ok(m);
    }
    let path = Path::new(spec);
    if path.is_dir() {
        return Err(RigError::bad_file(
            path,
            "is a folder: a folder of meshes drives the Gaussians directly (smalpets animate --motion DIR) and has no body parameters",
        ));
    }
    if !path.is_file() {
        return Err(RigError::UnknownMotion {
            name: spec.to_string(),
            known: LIBRARY
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("motion");
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("toml") => {
            let text = std::fs::read_to_string(path).map_err(|source| RigError::Read {
                path: path.to_path_buf(),
                source,
            })?;
            Motion::from_toml(name, &text, path)
        }
        Some("json") | Some("npz") => Ok(Motion::from_sequence(name, PoseSequence::read(path)?)),
        _ => Err(RigError::bad_file(
            path,
            "is not a motion file (use .toml for clips and gaits, .json or .npz for pose sequences)",
        )),
    }
}
