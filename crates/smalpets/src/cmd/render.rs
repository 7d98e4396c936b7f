//! `smalpets render AVATAR [--turntable | --views N] -o OUT`: the avatar as fitted, as
//! one picture from the side, a turntable circling it once (GIF, MP4 or PNG frames), or
//! a views folder to edit and lift back with `restyle --edited`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use smalpets_pipeline::events::Event;

use smalpets_rig::drive::Driver;

use super::animate::{check_rate, check_size, open_avatar};
use super::body_model::SmalArg;
use super::progress::Display;
use smalpets_pipeline::playback::write_turntable;
use smalpets_pipeline::stage;
use smalpets_style::lift::write_views;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// Circle the avatar once instead of one still picture.
    #[arg(long, conflicts_with = "views")]
    pub turntable: bool,
    /// Render N views from around and above the avatar into the folder OUT, as
    /// `smalpets views` writes them (images/r_XXXX.png with alpha, nerfstudio
    /// transforms.json): edit any of the images in any tool, then lift the edits onto
    /// the avatar with `smalpets restyle AVATAR --edited OUT -o NEW`.
    #[arg(long, value_name = "N")]
    pub views: Option<usize>,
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
    if let Some(n) = a.views {
        if !(1..=1000).contains(&n) {
            anyhow::bail!("--views {n}: give between 1 and 1000 views");
        }
        let (avatar, _) = open_avatar(&a.avatar, &a.smal)?;
        let show = Display::new(false, false);
        let done = AtomicUsize::new(0);
        let out = write_views(&avatar, &a.avatar, n, 0, a.size, &a.output, &|| {
            show.event(Event::Tick {
                step: "views",
                done: done.fetch_add(1, Ordering::Relaxed) + 1,
                total: n,
            })
        })?;
        show.finish();
        println!(
            "wrote {} ({n} views of {} px): edit the images, then `smalpets restyle {} --edited {} -o NEW`",
            out.display(),
            a.size,
            a.avatar.display(),
            out.display()
        );
        return Ok(());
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
