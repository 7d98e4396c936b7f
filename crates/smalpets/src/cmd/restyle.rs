//! `smalpets restyle AVATAR [--style NAME | --prompt TEXT] [--shape PRESET]
//! [--set-shape NAME=VALUE] -o OUT`: the avatar in a named style and/or body shape
//! (`smalpets-style`), written as a new avatar folder with a preview and a walk.

use std::path::{Path, PathBuf};

use anyhow::bail;
use smalpets_style::fur::{Reference, add_fur};
use smalpets_views::read_dataset;

use smalpets_core::atomic::StagedDir;
use smalpets_pipeline::events::Event;
use smalpets_pipeline::playback::{load_frames, write_motion};
use smalpets_pipeline::stage::{self, CameraMode};
use smalpets_rig::drive::Driver;
use smalpets_style::lift::{LiftOptions, lift};
use smalpets_style::shape::{ShapePreset, preset_betas, reshape, set_beta};
use smalpets_style::{Style, from_prompt, restyle};

use super::animate::{check_size, open_avatar};
use super::body_model::SmalArg;
use super::progress::Display;

#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("edit").multiple(true).required(true)
    .args(["style", "prompt", "shape", "set_shape", "edited", "fur"])))]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// The style: marble (veined white stone), toon (flat colour bands, outlines), manga
    /// (three inks, outlines), gold or bronze (metal with a view-dependent highlight).
    #[arg(long, conflicts_with = "prompt")]
    pub style: Option<String>,
    /// Free text naming the look ("a marble statue of my dog"): the style it names is
    /// used, and how it was chosen is printed.
    #[arg(long)]
    pub prompt: Option<String>,
    /// A body-shape edit: puppy (larger head, shorter snout and legs, rounder body),
    /// chunky or slim. Proportions change relative to the avatar's own; the Gaussians
    /// follow their faces and the skinning is baked again. Built-in body model only.
    #[arg(long, value_name = "PRESET")]
    pub shape: Option<String>,
    /// Set one shape coefficient β, after --shape: a direction of the built-in model
    /// (leg_length, body_length, girth, neck_length, head_size, snout_length, ear_size,
    /// tail_length, leg_thickness, tail_thickness; proportion = 1 + step·β, see
    /// `smalpets model info`) or `beta<K>` on any model. Repeatable.
    #[arg(long, value_name = "NAME=VALUE")]
    pub set_shape: Vec<String>,
    /// Lift edited views onto the avatar: DIR is a folder `smalpets render AVATAR
    /// --views N -o DIR` wrote, with some of its images edited in any tool (paint, a hue
    /// shift, a diffusion edit). The Gaussians' colours and opacities are fitted to the
    /// edits, geometry frozen, so views never edited show them too; images left
    /// unchanged are skipped, and edits that disagree are averaged.
    #[arg(long, value_name = "DIR")]
    pub edited: Option<PathBuf>,
    /// Optimisation steps of --edited.
    #[arg(long, default_value_t = LiftOptions::default().iterations, value_name = "N")]
    pub lift_iters: usize,
    /// With --edited, fit to the unchanged images too (they hold their part of the
    /// avatar to its own colours).
    #[arg(long)]
    pub keep_unchanged: bool,
    /// Add fur detail: thin strands along the coat's flow (down the legs, out along the
    /// tail and ears, back over the body), lighter and darker than the coat by as much
    /// as makes the renders as detailed as the input's views (measured, reported in
    /// fur.json). Runs after the other edits.
    #[arg(long)]
    pub fur: bool,
    /// The input's views to match the detail of (a views folder); default: `views/`
    /// beside the avatar file, which `smalpets fit` writes.
    #[arg(long, value_name = "DIR", requires = "fur")]
    pub reference: Option<PathBuf>,
    /// Most strands --fur adds.
    #[arg(long, default_value_t = 30_000, value_name = "N", requires = "fur")]
    pub strands: usize,
    /// Output folder (must not exist, or be empty): avatar.safetensors, preview.png and
    /// walk.gif (and lift.json with --edited, fur.json with --fur).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Size of the preview and the GIF, pixels.
    #[arg(long, default_value_t = 256, value_name = "PX")]
    pub size: u32,
    #[command(flatten)]
    pub smal: SmalArg,
}

/// Most reference views the fur's detail is measured on.
const REFERENCE_VIEWS: usize = 8;

/// The views of `dir` the fur is matched on (its held-out views, else views spread
/// over all of them), and as many others to report the detail on.
fn references(dir: &Path) -> anyhow::Result<(Vec<Reference>, Vec<Reference>)> {
    let data = read_dataset(dir)?;
    let n = data.cameras.len();
    let spread = |from: &[usize]| -> Vec<usize> {
        let k = REFERENCE_VIEWS.min(from.len());
        (0..k).map(|j| from[j * from.len() / k]).collect()
    };
    let all: Vec<usize> = (0..n).collect();
    let chosen = spread(if data.test.is_empty() {
        &all
    } else {
        &data.test
    });
    let rest: Vec<usize> = all.into_iter().filter(|i| !chosen.contains(i)).collect();
    let pick = |idx: Vec<usize>| -> Vec<Reference> {
        idx.into_iter()
            .map(|i| Reference {
                camera: data.cameras[i],
                image: data.images[i].clone(),
            })
            .collect()
    };
    let unseen = spread(&rest);
    Ok((pick(chosen), pick(unseen)))
}

/// `NAME=VALUE` of --set-shape.
fn parse_setting(text: &str) -> anyhow::Result<(&str, f32)> {
    let Some((name, value)) = text.split_once('=') else {
        anyhow::bail!("--set-shape `{text}`: write NAME=VALUE, e.g. head_size=1.5");
    };
    let Ok(number) = value.trim().parse::<f32>() else {
        anyhow::bail!("--set-shape `{text}`: `{value}` is not a number");
    };
    Ok((name.trim(), number))
}

pub fn run(a: Args) -> anyhow::Result<()> {
    check_size(a.size)?;
    let style = match (&a.style, &a.prompt) {
        (Some(name), _) => Some(Style::parse(name)?),
        (None, Some(text)) => {
            let choice = from_prompt(text)?;
            println!("style {} (chosen by {})", choice.style.name(), choice.why);
            Some(choice.style)
        }
        (None, None) => None,
    };
    let preset = a.shape.as_deref().map(ShapePreset::parse).transpose()?;
    let settings = a
        .set_shape
        .iter()
        .map(|s| parse_setting(s))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let (avatar, model) = open_avatar(&a.avatar, &a.smal)?;
    let staged = StagedDir::new(&a.output)?;
    let root = staged.path();
    let mut edited = avatar.clone();
    let mut done = Vec::new();
    if preset.is_some() || !a.set_shape.is_empty() {
        let mut betas = avatar.params.betas.clone();
        if let Some(p) = preset {
            betas = preset_betas(&model, &betas, p)?;
            done.push(format!("{} shape", p.name()));
        }
        for &(name, value) in &settings {
            betas = set_beta(&model, &betas, name, value)?;
            done.push(format!("{name} = {value}"));
        }
        edited = reshape(&model, &edited, &betas)?;
    }
    if let Some(style) = style {
        edited = restyle(&model, &edited, style)?;
        done.push(format!("{} style", style.name()));
    }
    if let Some(dir) = &a.edited {
        let opts = LiftOptions {
            iterations: a.lift_iters.max(1),
            keep_unchanged: a.keep_unchanged,
            ..LiftOptions::default()
        };
        let show = Display::new(false, false);
        let (g, report) = lift(&edited, dir, &opts, &|done, total| {
            show.event(Event::Tick {
                step: "lift",
                done,
                total,
            })
        })?;
        show.finish();
        edited.gaussians = g;
        edited.provenance = format!(
            "{{\"lifted\":{},\"from\":{}}}",
            serde_json::to_string(&dir.display().to_string())?,
            edited.provenance
        );
        smalpets_core::atomic::write_atomic(
            root.join("lift.json"),
            serde_json::to_string_pretty(&report)?.as_bytes(),
        )?;
        done.push(format!(
            "{} edited views lifted ({} unchanged skipped), PSNR to the edits {:.1} -> {:.1} dB",
            report.edited.len(),
            report.unchanged.len(),
            report.psnr_before,
            report.psnr_after
        ));
    }
    if a.fur {
        let dir = match &a.reference {
            Some(d) => d.clone(),
            None => a.avatar.parent().unwrap_or(Path::new(".")).join("views"),
        };
        if !dir.join("transforms.json").is_file() {
            bail!(
                "{}: no views to match the fur's detail to (pass --reference with the input's views folder)",
                dir.display()
            );
        }
        let (refs, unseen) = references(&dir)?;
        let (furred, report) = add_fur(&model, &edited, &refs, &unseen, a.strands, 0)?;
        edited = furred;
        smalpets_core::atomic::write_atomic(
            root.join("fur.json"),
            serde_json::to_string_pretty(&report)?.as_bytes(),
        )?;
        done.push(format!(
            "{} fur strands at contrast {:.2}: detail {:.2e} -> {:.2e} (input {:.2e}; on other views {:.2e} -> {:.2e}, input {:.2e})",
            report.strands,
            report.contrast,
            report.detail_before,
            report.detail_after,
            report.detail_input,
            report.unseen_before,
            report.unseen_after,
            report.unseen_input
        ));
    }
    edited.save(&root.join("avatar.safetensors"))?;
    let mut driver = Driver::new(&model, &edited)?;
    driver.pose(&edited.params)?;
    let cam = stage::still(a.size, &model, &edited, driver.verts());
    let img = stage::Painter::of(&edited).paint(driver.gaussians(), &cam)?;
    smalpets_pipeline::picture::write_png(&root.join("preview.png"), &img)?;
    let fps = 24.0;
    let frames = load_frames("walk", &model, &edited, fps, None)?;
    write_motion(
        &model,
        &edited,
        &frames,
        CameraMode::Auto,
        a.size,
        fps,
        &root.join("walk.gif"),
        &|_| {},
    )?;
    let out = staged.commit()?;
    println!(
        "wrote {} ({}; {} Gaussians)",
        out.display(),
        done.join("; "),
        edited.gaussians.len(),
    );
    Ok(())
}
