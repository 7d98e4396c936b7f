//! `smalpets motions [--check AVATAR]`: the shipped motion library, and its quality
//! guard on an avatar (how far Gaussians drift from the posed surface and how much
//! they stretch, worst case per motion).

use std::path::PathBuf;

use anyhow::bail;
use smalpets_rig::drive::Driver;
use smalpets_rig::motion::{MotionKind, library};
use smalpets_rig::quality::{CHECK_FPS, MAX_OFFSET, MAX_STRETCH, MAX_STRETCH_P99, check_library};

use super::animate::open_avatar;
use super::body_model::SmalArg;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Play every motion on this avatar and report the worst drift and stretch.
    #[arg(long, value_name = "AVATAR")]
    pub check: Option<PathBuf>,
    #[command(flatten)]
    pub smal: SmalArg,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let lib = library();
    let Some(path) = a.check else {
        println!("motions (smalpets animate AVATAR --motion NAME):");
        for m in &lib {
            let kind = match m.kind {
                MotionKind::Clip(_) => "clip",
                MotionKind::Gait(_) => "gait",
                MotionKind::Sequence(_) => "poses",
            };
            println!(
                "  {:<10} {kind:<5} {:>4.1} s {:<5} {}",
                m.name(),
                m.duration(),
                if m.looping() { "loop" } else { "once" },
                m.description()
            );
        }
        println!(
            "a .toml motion file, a .json/.npz pose sequence or a folder of meshes plays the same way"
        );
        return Ok(());
    };
    let (avatar, model) = open_avatar(&path, &a.smal)?;
    let mut driver = Driver::new(&model, &avatar)?;
    println!(
        "{:<10} {:>6} {:>12} {:>10} {:>14} {:>8}",
        "motion", "frames", "worst drift", "p99 drift", "worst stretch", "p99"
    );
    let mut failed = Vec::new();
    for q in check_library(&mut driver)? {
        println!(
            "{:<10} {:>6} {:>8.4} @{:<3} {:>10.4} {:>9.3} @{:<3} {:>8.3}{}",
            q.motion,
            q.frames,
            q.worst_offset,
            q.worst_offset_frame,
            q.offset_p99,
            q.worst_stretch,
            q.worst_stretch_frame,
            q.stretch_p99,
            if q.passes() { "" } else { "  EXCEEDS" }
        );
        if !q.passes() {
            failed.push(q.motion);
        }
    }
    println!(
        "drift: change of a Gaussian's distance to the posed body surface, in body lengths (bound {MAX_OFFSET}); stretch: scale factor (bounds {MAX_STRETCH} worst, {MAX_STRETCH_P99} p99); @: frame at {CHECK_FPS} fps"
    );
    if !failed.is_empty() {
        bail!(
            "{}: motions {} exceed the quality bounds",
            path.display(),
            failed.join(", ")
        );
    }
    Ok(())
}
