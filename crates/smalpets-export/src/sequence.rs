//! Writing Gaussians: one cloud as a file, or a motion as a folder of per-frame files
//! (`frame_0000.ply`, ...) that splat viewers such as Brush and SuperSplat play as a
//! sequence, with a `sequence.json` naming the frames and their rate. The folder is
//! staged and renamed into place only when every frame is written.

use std::path::{Path, PathBuf};

use smalpets_core::atomic::StagedDir;
use smalpets_rig::avatar::Avatar;
use smalpets_smal::BodyModel;
use smalpets_splat::Gaussians;

use crate::clip::Clip;
use crate::error::ExportError;
use smalpets_rig::drive::Driver;

/// The Gaussian file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudFormat {
    /// The standard 3DGS PLY (every SH band).
    Ply,
    /// antimatter15 `.splat` (band 0 only).
    Splat,
}

impl CloudFormat {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            CloudFormat::Ply => "ply",
            CloudFormat::Splat => "splat",
        }
    }
}

/// Writes one cloud to `path`, atomically.
pub fn write_cloud(path: &Path, g: &Gaussians, format: CloudFormat) -> Result<(), ExportError> {
    if g.is_empty() {
        return Err(ExportError::NoGaussians);
    }
    match format {
        CloudFormat::Ply => smalpets_splat::write_ply(path, g)?,
        CloudFormat::Splat => smalpets_splat::write_splat(path, g)?,
    }
    Ok(())
}

/// The file name of frame `k`.
pub fn frame_name(k: usize, format: CloudFormat) -> String {
    format!("frame_{k:04}.{}", format.extension())
}

/// Poses `avatar` at every frame of `clip` and writes the folder `dir` (which must not
/// exist, or be empty); returns where it landed.
pub fn write_sequence(
    dir: &Path,
    model: &BodyModel,
    avatar: &Avatar,
    clip: &Clip,
    format: CloudFormat,
) -> Result<PathBuf, ExportError> {
    clip.check(model)?;
    if avatar.gaussians.is_empty() {
        return Err(ExportError::NoGaussians);
    }
    let mut driver = Driver::new(model, avatar)?;
    let staged = StagedDir::new(dir)?;
    let mut files = Vec::with_capacity(clip.frames.len());
    for params in &clip.frames {
        // The clip was checked, so posing cannot fail on its parameters.
        let g = driver.pose(params)?;
        let name = frame_name(files.len(), format);
        write_cloud(&staged.path().join(&name), g, format)?;
        files.push(name);
    }
    let manifest = serde_json::json!({
        "motion": clip.name,
        "fps": clip.fps,
        "frames": files,
        "gaussians": avatar.gaussians.len(),
    });
    let text = serde_json::to_string_pretty(&manifest).expect("a JSON value serialises");
    smalpets_core::atomic::write_atomic(staged.path().join("sequence.json"), text.as_bytes())?;
    Ok(staged.commit()?)
}
