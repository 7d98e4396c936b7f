//! `smalpets export AVATAR --format FORMAT [--motion NAME]... -o OUT`: the avatar in the
//! formats other tools open (the writers live in `smalpets-export`).
//!
//! Without a motion each format shows the avatar as fitted. With one, `ply` and
//! `splat` write a folder of per-frame files, `splat-glb` the frame `--frame`; with
//! any number, `rigged-glb` carries each as an animation clip.

use std::path::{Path, PathBuf};

use anyhow::bail;
use smalpets_export::{Clip, CloudFormat, rigged_glb, splat_glb, write_cloud, write_sequence};
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::Driver;
use smalpets_rig::motion;
use smalpets_smal::BodyModel;

use super::animate::open_avatar;
use super::body_model::SmalArg;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// What to write: `ply` (standard 3DGS PLY, for Brush, SuperSplat and other
    /// viewers), `splat` (antimatter15 .splat), `rigged-glb` (glTF 2.0 body with the
    /// SMAL skeleton, skin weights, vertex colours baked from the Gaussians and the
    /// motions as animations, for Blender and three.js) or `splat-glb` (glTF with
    /// KHR_gaussian_splatting) or `html` (one self-contained page with the browser
    /// viewer, the avatar and its motions: every library motion unless --motion names
    /// some; it opens from disk, with no server and no network).
    #[arg(long, value_name = "FORMAT")]
    pub format: String,
    /// A library motion (`smalpets motions` lists them) or a motion file (.toml, or a
    /// .json/.npz pose sequence). Repeat it for several clips in a rigged GLB; `ply` and
    /// `splat` then write OUT as a folder of frames (frame_0000.ply, ...).
    #[arg(long, value_name = "NAME|FILE")]
    pub motion: Vec<String>,
    /// Frames per motion (default: one play).
    #[arg(long, value_name = "N")]
    pub frames: Option<usize>,
    /// Frame rate the motions are sampled at.
    #[arg(long, default_value_t = 24.0, value_name = "F")]
    pub fps: f32,
    /// For `splat-glb` with a motion: which frame to write.
    #[arg(long, default_value_t = 0, value_name = "K")]
    pub frame: usize,
    #[command(flatten)]
    pub smal: SmalArg,
    /// Output file (a folder for `ply`/`splat` with a motion; it must not exist, or be
    /// empty).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// The formats `smalpets export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Cloud(CloudFormat),
    RiggedGlb,
    SplatGlb,
    Html,
}

impl Format {
    fn parse(s: &str) -> anyhow::Result<Self> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "ply" => Format::Cloud(CloudFormat::Ply),
            "splat" => Format::Cloud(CloudFormat::Splat),
            "rigged-glb" => Format::RiggedGlb,
            "splat-glb" => Format::SplatGlb,
            "html" => Format::Html,
            _ => bail!(
                "unknown export format `{s}` (choose ply, splat, rigged-glb, splat-glb or html)"
            ),
        })
    }
}

/// Checks the arguments that need no file, so mistakes fail before any work.
fn check_args(a: &Args, format: Format) -> anyhow::Result<()> {
    if !(a.fps.is_finite() && (1.0..=120.0).contains(&a.fps)) {
        bail!("--fps {} is out of range (1 to 120)", a.fps);
    }
    if let Some(n) = a.frames
        && !(1..=10_000).contains(&n)
    {
        bail!("--frames {n} is out of range (1 to 10000)");
    }
    if a.motion.len() > 1 && !matches!(format, Format::RiggedGlb | Format::Html) {
        bail!(
            "--motion was given {} times, but only rigged-glb and html hold several motions (export the others one at a time)",
            a.motion.len()
        );
    }
    Ok(())
}

/// The clip `spec` describes for `avatar`.
fn clip(spec: &str, model: &BodyModel, avatar: &Avatar, a: &Args) -> anyhow::Result<Clip> {
    let m = motion::resolve(spec)?;
    let n = a.frames.unwrap_or_else(|| m.frame_count(a.fps));
    Ok(Clip {
        name: m.name().to_string(),
        fps: a.fps,
        frames: m.frames_on(model, avatar, a.fps, Some(n))?,
    })
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let format = Format::parse(&a.format)?;
    check_args(&a, format)?;
    let out = &a.output;
    if let (Format::Cloud(f), true) = (format, a.motion.is_empty()) {
        // The fitted cloud as it is: no body model involved.
        let avatar = Avatar::load(&a.avatar)?;
        smalpets_core::atomic::check_writable(out)?;
        write_cloud(out, &avatar.gaussians, f)?;
        eprintln!("wrote {}", out.display());
        return Ok(());
    }
    let (avatar, model) = open_avatar(&a.avatar, &a.smal)?;
    if format == Format::Html {
        return html(&a, &model, &avatar);
    }
    let clips = a
        .motion
        .iter()
        .map(|spec| clip(spec, &model, &avatar, &a))
        .collect::<anyhow::Result<Vec<_>>>()?;
    match format {
        Format::Cloud(f) => {
            let dest = write_sequence(out, &model, &avatar, &clips[0], f)?;
            eprintln!(
                "wrote {} ({} frames)",
                dest.display(),
                clips[0].frames.len()
            );
        }
        Format::SplatGlb => {
            smalpets_core::atomic::check_writable(out)?;
            let bytes = match clips.first() {
                None => splat_glb(&avatar.gaussians)?,
                Some(c) => {
                    let Some(params) = c.frames.get(a.frame) else {
                        bail!(
                            "--frame {} is past the end of motion `{}` ({} frames)",
                            a.frame,
                            c.name,
                            c.frames.len()
                        );
                    };
                    c.check(&model)?;
                    splat_glb(Driver::new(&model, &avatar)?.pose(params)?)?
                }
            };
            write(out, &bytes)?;
            eprintln!("wrote {}", out.display());
        }
        Format::RiggedGlb => {
            smalpets_core::atomic::check_writable(out)?;
            write(out, &rigged_glb(&model, &avatar, &clips)?)?;
            eprintln!("wrote {} ({} animation clips)", out.display(), clips.len());
        }
        Format::Html => unreachable!("written above"),
    }
    Ok(())
}

/// The one-file viewer page of `avatar` with the motions asked for (the library's by
/// default).
fn html(a: &Args, model: &BodyModel, avatar: &Avatar) -> anyhow::Result<()> {
    smalpets_core::atomic::check_writable(&a.output)?;
    let motions = if a.motion.is_empty() {
        motion::library()
    } else {
        a.motion
            .iter()
            .map(|m| motion::resolve(m))
            .collect::<Result<Vec<_>, _>>()?
    };
    let name = super::serve::display_name(&a.avatar);
    let payload = smalpets_viewer::payload::build(model, avatar, &motions, &name)?;
    let page = smalpets_viewer::page::standalone(&payload, &format!("{name} · smalpets"));
    write(&a.output, page.as_bytes())?;
    eprintln!(
        "wrote {} ({:.1} MB: {} Gaussians, {} motions)",
        a.output.display(),
        page.len() as f64 / 1e6,
        avatar.gaussians.len(),
        motions.len()
    );
    Ok(())
}

fn write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    Ok(smalpets_core::atomic::write_atomic(path, bytes)?)
}
