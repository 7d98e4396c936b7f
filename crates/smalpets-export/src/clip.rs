//! Motions as data: a named, timed sequence of body parameters. The exporters take
//! clips rather than motion names so they do not depend on where a motion came from
//! (the motion library, a pose file, a mesh sequence fitted to a video).

use smalpets_smal::{BodyModel, BodyParams};

use crate::error::ExportError;

/// One motion sampled at a fixed frame rate: frame `k` is shown at time `k / fps`.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// Shown as the animation's name in Blender and three.js.
    pub name: String,
    /// Frames per second.
    pub fps: f32,
    /// Full body parameters per frame (shape, pose, root motion, offsets).
    pub frames: Vec<BodyParams>,
}

impl Clip {
    /// Checks that the clip has frames, a positive frame rate, and that every frame
    /// fits `model`.
    pub fn check(&self, model: &BodyModel) -> Result<(), ExportError> {
        if self.frames.is_empty() {
            return Err(ExportError::EmptyClip {
                clip: self.name.clone(),
            });
        }
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(ExportError::BadFps {
                clip: self.name.clone(),
                fps: self.fps,
            });
        }
        for (frame, p) in self.frames.iter().enumerate() {
            p.check(model).map_err(|source| ExportError::Pose {
                clip: self.name.clone(),
                frame,
                source,
            })?;
        }
        Ok(())
    }

    /// The time of every frame, in seconds.
    pub fn times(&self) -> Vec<f32> {
        (0..self.frames.len())
            .map(|k| k as f32 / self.fps)
            .collect()
    }
}
