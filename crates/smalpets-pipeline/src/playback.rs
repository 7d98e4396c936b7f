//! Playing an avatar: the frames a motion, a pose sequence or a mesh folder gives, the
//! cameras that frame them, and the skinned Gaussians of each frame rendered into a sink
//! (a GIF, an MP4, PNG frames); the turntable every fit writes.

use std::path::{Path, PathBuf};

use glam::Vec3;
use smalpets_core::camera::Camera;
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::Driver;
use smalpets_rig::motion;
use smalpets_rig::sequence::MeshSequence;
use smalpets_smal::{BodyModel, BodyParams, Lbs};

use crate::events::{Event, Events};
use crate::sink::Sink;
use crate::stage::{self, CameraMode, Painter};

/// What drives the frames.
pub enum Frames {
    /// Body parameters, posed through LBS.
    Params(Vec<BodyParams>),
    /// Body meshes given directly.
    Meshes(Vec<Vec<f32>>),
}

impl Frames {
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn len(&self) -> usize {
        match self {
            Frames::Params(p) => p.len(),
            Frames::Meshes(m) => m.len(),
        }
    }
}

/// The frames `spec` describes for `avatar`: `n` of them, or one play by default.
pub fn load_frames(
    spec: &str,
    model: &BodyModel,
    avatar: &Avatar,
    fps: f32,
    n: Option<usize>,
) -> anyhow::Result<Frames> {
    let path = Path::new(spec);
    if path.is_dir() && motion::named(spec).is_none() {
        let seq = MeshSequence::read_dir(path, avatar.rest_verts.len() / 3, &avatar.faces)?;
        let count = n.unwrap_or(seq.frames.len());
        let frames = (0..count)
            .map(|i| seq.frames[i % seq.frames.len()].clone())
            .collect();
        return Ok(Frames::Meshes(frames));
    }
    let m = motion::resolve(spec)?;
    let count = n.unwrap_or_else(|| {
        let one = m.frame_count(fps);
        if m.looping() {
            one * (2.0 * fps / one as f32).ceil().max(1.0) as usize
        } else {
            one
        }
    });
    Ok(Frames::Params(m.frames_on(
        model,
        avatar,
        fps,
        Some(count),
    )?))
}

/// Cameras for `frames`, planned from every frame's body, in the scene of `avatar`.
fn plan_cameras(
    mode: CameraMode,
    size: u32,
    model: &BodyModel,
    avatar: &Avatar,
    frames: &Frames,
) -> anyhow::Result<Vec<Camera>> {
    let mut lbs = Lbs::new();
    let mut bodies = Vec::with_capacity(frames.len());
    let mut roots = Vec::with_capacity(frames.len());
    match frames {
        Frames::Params(ps) => {
            for p in ps {
                let posed = lbs.forward(model, p)?;
                bodies.push(stage::subsample(&posed.verts, 3));
                roots.push(Vec3::from_slice(&posed.joints[0..3]));
            }
        }
        Frames::Meshes(ms) => {
            for m in ms {
                let b = stage::subsample(m, 3);
                roots.push(b.iter().sum::<Vec3>() / b.len().max(1) as f32);
                bodies.push(b);
            }
        }
    }
    Ok(stage::plan(mode, size, model, avatar, &bodies, &roots))
}

/// Skins and renders every frame into `sink`, one [`Event::Tick`] of step `render` a frame.
pub fn play(
    driver: &mut Driver<'_>,
    frames: &Frames,
    cams: &[Camera],
    sink: &mut Sink,
    on: Events,
) -> anyhow::Result<()> {
    let mut painter = Painter::of(driver.avatar());
    for (i, cam) in cams.iter().enumerate() {
        let g = match frames {
            Frames::Params(ps) => driver.pose(&ps[i])?,
            Frames::Meshes(ms) => driver.mesh(&ms[i])?,
        };
        sink.push(painter.paint(g, cam)?)?;
        on(Event::Tick {
            step: "render",
            done: i + 1,
            total: cams.len(),
        });
    }
    Ok(())
}

/// Plays `frames` on `avatar` into `output` (.gif, .mp4 or a folder/) at `size`
/// pixels, `fps` frames a second, seen by cameras `mode` plans from every frame's body:
/// what `animate` writes, and every other command that shows a motion. Returns where
/// it went and how many frames it holds.
#[allow(clippy::too_many_arguments)]
pub fn write_motion(
    model: &BodyModel,
    avatar: &Avatar,
    frames: &Frames,
    mode: CameraMode,
    size: u32,
    fps: f32,
    output: &Path,
    on: Events,
) -> anyhow::Result<(PathBuf, usize)> {
    let cams = plan_cameras(mode, size, model, avatar, frames)?;
    let mut driver = Driver::new(model, avatar)?;
    let mut sink = Sink::open(output)?;
    play(&mut driver, frames, &cams, &mut sink, on)?;
    Ok((sink.finish(fps)?, cams.len()))
}

/// Writes `frames` views circling `avatar` once at `size` pixels to `output` (.gif, .mp4
/// or a folder/), `fps` frames a second; returns where it went.
pub fn write_turntable(
    driver: &mut Driver<'_>,
    avatar: &Avatar,
    size: u32,
    frames: usize,
    fps: f32,
    output: &Path,
    on: Events,
) -> anyhow::Result<PathBuf> {
    let mut sink = Sink::open(output)?;
    let up = Vec3::from(avatar.up);
    let view = stage::side_view(driver.model(), avatar);
    let pos = stage::subsample(&avatar.rest_verts, 1);
    let cams = stage::orbit(&pos, size, view, up, frames);
    let poses = Frames::Params(vec![avatar.params.clone(); frames]);
    play(driver, &poses, &cams, &mut sink, on)?;
    sink.finish(fps)
}
