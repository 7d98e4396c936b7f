//! `smalpets motions [--check AVATAR]`: the shipped motion library, and its quality
//! guard on an avatar (how far Gaussians drift from the posed surface and how much
//! they stretch, worst case per motion).

use std::path::PathBuf;

use anyhow::bail;
use smalpets_rig::motion::{MotionKind, library};
use smalpets_rig::quality::{
    CHECK_FPS, MAX_OFFSET, MAX_PAW_SLIDE, MAX_PENETRATION, MAX_STRETCH, MAX_STRETCH_P99,
    check_library, check_report, failing,
};

use super::animate::open_avatar;
use super::body_model::SmalArg;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Play every motion on this avatar and report the worst drift and stretch.
    #[arg(long, value_name = "AVATAR")]
    pub check: Option<PathBuf>,
    /// Print JSON instead of text: the library, or the check's per-motion results.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub smal: SmalArg,
}

fn kind(m: &smalpets_rig::motion::Motion) -> &'static str {
    match m.kind {
        MotionKind::Clip(_) => "clip",
        MotionKind::Gait(_) => "gait",
        MotionKind::Sequence(_) => "poses",
    }
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let lib = library();
    let Some(path) = a.check else {
        if a.json {
            let list: Vec<_> = lib
                .iter()
                .map(|m| {
                    serde_json::json!({
                        "name": m.name(),
                        "kind": kind(m),
                        "seconds": m.duration(),
                        "loop": m.looping(),
                        "description": m.description(),
                    })
                })
                .collect();
            println!("{}", serde_json::to_string_pretty(&list)?);
            return Ok(());
        }
        println!("motions (smalpets animate AVATAR --motion NAME):");
        for m in &lib {
            println!(
                "  {:<10} {:<5} {:>4.1} s {:<5} {}",
                m.name(),
                kind(m),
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
    let check = check_library(&model, &avatar)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&check_report(&check))?);
    } else {
        println!(
            "{:<10} {:>6} {:>12} {:>10} {:>14} {:>8} {:>9} {:>8}",
            "motion",
            "frames",
            "worst drift",
            "p99 drift",
            "worst stretch",
            "p99",
            "paw slide",
            "sinks"
        );
        for q in &check {
            println!(
                "{:<10} {:>6} {:>8.4} @{:<3} {:>10.4} {:>9.3} @{:<3} {:>8.3} {:>9.4} {:>8.4}{}",
                q.motion,
                q.frames,
                q.worst_offset,
                q.worst_offset_frame,
                q.offset_p99,
                q.worst_stretch,
                q.worst_stretch_frame,
                q.stretch_p99,
                q.paw_slide,
                q.floor_penetration,
                match (q.skinning_holds(), q.grounded()) {
                    (true, true) => "",
                    (true, false) => "  off the ground",
                    (false, true) => "  EXCEEDS",
                    (false, false) => "  EXCEEDS, off the ground",
                }
            );
        }
        println!(
            "drift: change of a Gaussian's distance to the posed body surface, in body lengths (bound {MAX_OFFSET}); stretch: scale factor (bounds {MAX_STRETCH} worst, {MAX_STRETCH_P99} p99); paw slide: farthest a planted paw glides (bound {MAX_PAW_SLIDE}); sinks: depth below the floor (bound {MAX_PENETRATION}), both in body lengths; @: frame at {CHECK_FPS} fps"
        );
    }
    let failed = failing(&check);
    if !failed.is_empty() {
        bail!(
            "{}: motions {} exceed the quality bounds",
            path.display(),
            failed.join(", ")
        );
    }
    Ok(())
}
