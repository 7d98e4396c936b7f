//! `smalpets demo`: what a fresh clone can show without any data.
//!
//! 1. The built-in quadruped as a cat, a dog and a horse, standing and with the left
//!    front leg raised, rendered to PNGs plus a contact sheet of all six.
//! 2. The whole fitting path on an asset the program makes itself: the built-in dog with
//!    a procedural coat, exported as a vertex-coloured GLB, then `smalpets fit` on it
//!    (views → registration → Stage I → Stage II → skinning bake) into `avatar/`.
//! 3. The fitted avatar walking: `smalpets animate avatar/avatar.safetensors --motion
//!    walk -o walk.gif`.
//!
//! Each step stays one function here, so later stages (animation) extend the list.

use std::path::{Path, PathBuf};

use anyhow::Context;
use image::RgbaImage;
use smalpets_smal::{BodyModel, Lbs, quadruped};

use super::model::pose_params;
use smalpets_pipeline::picture as render;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder (created if missing; files of the same name in it are replaced).
    #[arg(short, long, value_name = "DIR", default_value = "smalpets-demo")]
    pub output: PathBuf,
    /// Size of each picture in pixels.
    #[arg(long, default_value_t = 384, value_name = "PX")]
    pub size: u32,
    /// Schedule of the demo fit (fast: about a minute on 2 cores).
    #[arg(long, value_enum, default_value = "fast")]
    pub preset: super::fit::PresetArg,
    /// Only write the body pictures; skip the fit.
    #[arg(long)]
    pub no_fit: bool,
}

/// The families the demo shows.
pub const DEMO_FAMILIES: [&str; 3] = ["cat", "dog", "horse"];

/// The "left front leg raised" pose, as `smalpets model pose --set` arguments (degrees):
/// the upper leg swings forward and up, the forearm folds back.
pub const LEG_RAISED: [&str; 3] = ["LLeg1=0,-70,0", "LLeg2=0,110,0", "LLeg3=0,10,0"];

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(16..=4096).contains(&args.size) {
        anyhow::bail!("--size {} is out of range (16 to 4096 pixels)", args.size);
    }
    let written = write_body_pictures(&args.output, args.size)?;
    for p in &written {
        println!("wrote {}", p.display());
    }
    println!(
        "(each picture: smalpets model pose --family NAME [{}] -o NAME.png)",
        LEG_RAISED.map(|s| format!("--set {s}")).join(" ")
    );
    if !args.no_fit {
        fit_demo_avatar(&args.output, args.preset)?;
        walk_gif(&args.output)?;
    }
    Ok(())
}

/// Exports the built-in dog with a procedural coat as `demo-dog.glb` and fits an
/// avatar to it into `avatar/` (replacing the avatar of an earlier demo run).
pub fn fit_demo_avatar(dir: &Path, preset: super::fit::PresetArg) -> anyhow::Result<()> {
    let glb = write_demo_dog(dir)?;
    println!("wrote {}", glb.display());
    let out = dir.join("avatar");
    if out.join("avatar.safetensors").exists() {
        std::fs::remove_dir_all(&out).with_context(|| {
            format!("{}: cannot replace the earlier demo avatar", out.display())
        })?;
    }
    fit_demo_dog(glb, &out, preset, Vec::new(), false)?;
    println!(
        "wrote the avatar {} (see preview.png there; `smalpets info {}`)",
        out.display(),
        out.join("avatar.safetensors").display()
    );
    Ok(())
}

/// Writes the built-in dog with its procedural coat into `dir` as `demo-dog.glb`, the
/// demo's asset (and `bench fit`'s).
pub fn write_demo_dog(dir: &Path) -> anyhow::Result<PathBuf> {
    let model = quadruped::builtin();
    let params = pose_params(model, Some("dog"), &[], &[])?;
    let verts = Lbs::new().forward(model, &params)?.verts.clone();
    let glb = dir.join("demo-dog.glb");
    smalpets_pipeline::mesh_out::write_coloured_glb(&glb, &verts, &model.faces, &coat(&verts))?;
    Ok(glb)
}

/// `smalpets fit` on the demo's asset `glb` into `out`, with `options` (`NAME=VALUE`)
/// over `preset`: the demo's fit, and `bench fit`'s.
pub fn fit_demo_dog(
    glb: PathBuf,
    out: &Path,
    preset: super::fit::PresetArg,
    options: Vec<String>,
    quiet: bool,
) -> anyhow::Result<()> {
    super::fit::run(super::fit::Args {
        asset: Some(glb),
        views: None,
        photo: Default::default(),
        smal: Default::default(),
        family: "dog".into(),
        preset,
        options,
        seed: 0,
        output: out.to_path_buf(),
        checkpoint_every: 0,
        resume: false,
        quiet,
        json: false,
    })
}

/// Animates the demo avatar walking into `walk.gif`.
pub fn walk_gif(dir: &Path) -> anyhow::Result<()> {
    super::animate::run(super::animate::Args {
        avatar: dir.join("avatar").join("avatar.safetensors"),
        motion: Some("walk".into()),
        video: None,
        generator: None,
        config: None,
        frames: None,
        fps: 24.0,
        camera: smalpets_pipeline::stage::CameraMode::Auto,
        size: 192,
        output: dir.join("walk.gif"),
        smal: Default::default(),
    })
}

/// A tan-and-cream coat with a dark saddle and irregular patches, from each vertex's
/// height in the body and a smooth 3D pattern (deterministic; linear RGBA).
fn coat(verts: &[f32]) -> Vec<[f32; 4]> {
    let (lo, hi) = verts
        .chunks_exact(3)
        .fold((f32::MAX, f32::MIN), |(l, h), p| (l.min(p[2]), h.max(p[2])));
    let smooth = |a: f32, b: f32, x: f32| ((x - a) / (b - a)).clamp(0.0, 1.0);
    let mix = |a: [f32; 3], b: [f32; 3], t: f32| {
        std::array::from_fn::<f32, 3, _>(|i| a[i] + (b[i] - a[i]) * t)
    };
    let cream = [0.85, 0.75, 0.6];
    let tan = [0.55, 0.28, 0.1];
    let saddle = [0.12, 0.07, 0.04];
    verts
        .chunks_exact(3)
        .map(|p| {
            let t = (p[2] - lo) / (hi - lo).max(1e-6);
            let mut c = mix(cream, tan, smooth(0.3, 0.5, t));
            c = mix(c, saddle, 0.8 * smooth(0.62, 0.8, t));
            let n = (7.0 * p[0]).sin() * (9.0 * p[1] + 1.0).sin() * (8.0 * p[2] + 2.0).sin();
            if n > 0.35 {
                c = mix(c, saddle, 0.6);
            }
            if t < 0.07 {
                c = cream;
            }
            [c[0], c[1], c[2], 1.0]
        })
        .collect()
}

/// Renders the built-in quadruped per family, standing and with the left front leg
/// raised, into `dir`, plus `contact-sheet.png`; returns the files written.
pub fn write_body_pictures(dir: &Path, size: u32) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
    smalpets_core::atomic::check_writable(dir.join("probe"))?;
    let model = quadruped::builtin();
    let mut written = Vec::new();
    let mut sheet_rows: [Vec<RgbaImage>; 2] = [Vec::new(), Vec::new()];
    for family in DEMO_FAMILIES {
        for (row, (label, sets)) in [("standing", &[][..]), ("leg-raised", &LEG_RAISED[..])]
            .into_iter()
            .enumerate()
        {
            let img = picture(model, family, sets, size)?;
            let path = dir.join(format!("{family}-{label}.png"));
            render::write_png(&path, &img)?;
            written.push(path);
            sheet_rows[row].push(img);
        }
    }
    let sheet = contact_sheet(&sheet_rows, size);
    let path = dir.join("contact-sheet.png");
    render::write_png(&path, &sheet)?;
    written.push(path);
    Ok(written)
}

fn picture(model: &BodyModel, family: &str, sets: &[&str], size: u32) -> anyhow::Result<RgbaImage> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let params = pose_params(model, Some(family), &[], &sets)?;
    let verts = Lbs::new().forward(model, &params)?.verts.clone();
    Ok(render::render_body(&verts, &model.faces, size))
}

/// Tiles equal-sized pictures: one row per pose, one column per family.
fn contact_sheet(rows: &[Vec<RgbaImage>], size: u32) -> RgbaImage {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0) as u32;
    let mut sheet =
        RgbaImage::from_pixel(cols * size, rows.len() as u32 * size, image::Rgba([255; 4]));
    for (r, row) in rows.iter().enumerate() {
        for (c, img) in row.iter().enumerate() {
            image::imageops::overlay(
                &mut sheet,
                img,
                (c as u32 * size) as i64,
                (r as u32 * size) as i64,
            );
        }
    }
    sheet
}
