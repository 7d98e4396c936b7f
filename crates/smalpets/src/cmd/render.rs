//! `smalpets render AVATAR [--turntable] -o OUT`: the avatar as fitted, as one
//! picture from the side, or a turntable circling it once (GIF, MP4 or PNG frames).

use std::path::PathBuf;

use smalpets_rig::drive::Driver;

use super::animate::{check_rate, check_size, open_avatar};
use super::body_model::SmalArg;
use super::progress::Display;
use smalpets_pipeline::playback::write_turntable;
use smalpets_pipeline::stage;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// Circle the avatar once instead of one still picture.
    #[arg(long)]
    pub turntable: bool,
    /// Turntable frames.
    #[arg(long, default_value_t = 48, value_name = "N")]
    pub frames: usize,
    /// Turntable frames per second.
    #[arg(long, default_value_t = 24.0, value_name = "F")]
    pub fps: f32,
    /// Picture size in pixels (square).
    #[arg(long, default_value_t = 256, value_name = "PX")]
    pub size: u32,
    /// Output: .png for a still; .gif, .mp4 or a folder/ for a turntable.
    #[arg(short, long, value_name = "OUT", default_value = "turntable.gif")]
    pub output: PathBuf,
    #[command(flatten)]
    pub smal: SmalArg,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    check_size(a.size)?;
    check_rate(a.fps, Some(a.frames))?;
    let still = a
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if still {
        smalpets_core::atomic::check_writable(&a.output)?;
    }
    let (avatar, model) = open_avatar(&a.avatar, &a.smal)?;
    let mut driver = Driver::new(&model, &avatar)?;
    if still || !a.turntable {
        if !still {
            anyhow::bail!(
                "{}: a still picture is written as .png (or pass --turntable)",
                a.output.display()
            );
        }
        let cam = stage::still(a.size, &model, &avatar, &avatar.rest_verts);
        let img = stage::Painter::of(&avatar).paint(&avatar.gaussians, &cam)?;
        smalpets_pipeline::picture::write_png(&a.output, &img)?;
        println!("wrote {}", a.output.display());
        return Ok(());
    }
    let show = Display::new(false, false);
    let out = write_turntable(
        &mut driver,
        &avatar,
        a.size,
        a.frames,
        a.fps,
        &a.output,
        &|e| show.event(e),
    )?;
    show.finish();
    println!("wrote {} ({} frames)", out.display(), a.frames);
    Ok(())
}
