//! `smalpets restyle AVATAR --style NAME | --prompt TEXT -o OUT`: the avatar in a named
//! style (`smalpets-style`), written as a new avatar folder with a preview and a walk.

use std::path::PathBuf;

use anyhow::bail;
use smalpets_core::atomic::StagedDir;
use smalpets_pipeline::playback::{load_frames, plan_cameras, play};
use smalpets_pipeline::sink::Sink;
use smalpets_pipeline::stage::{self, CameraMode};
use smalpets_rig::drive::Driver;
use smalpets_style::{Style, from_prompt, restyle};

use super::animate::{check_size, open_avatar};
use super::body_model::SmalArg;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// The style: marble (veined white stone), toon (flat colour bands, outlines), manga
    /// (three inks, outlines), gold or bronze (metal with a view-dependent highlight).
    #[arg(long, conflicts_with = "prompt", required_unless_present = "prompt")]
    pub style: Option<String>,
    /// Free text naming the look ("a marble statue of my dog"): the style it names is
    /// used, and how it was chosen is printed.
    #[arg(long)]
    pub prompt: Option<String>,
    /// Output folder (must not exist, or be empty): avatar.safetensors, preview.png and
    /// walk.gif.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Size of the preview and the GIF, pixels.
    #[arg(long, default_value_t = 256, value_name = "PX")]
    pub size: u32,
    #[command(flatten)]
    pub smal: SmalArg,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    check_size(a.size)?;
    let style = match (&a.style, &a.prompt) {
        (Some(name), _) => Style::parse(name)?,
        (None, Some(text)) => {
            let choice = from_prompt(text)?;
            println!("style {} (chosen by {})", choice.style.name(), choice.why);
            choice.style
        }
        (None, None) => bail!("give --style NAME or --prompt TEXT"),
    };
    let (avatar, model) = open_avatar(&a.avatar, &a.smal)?;
    let staged = StagedDir::new(&a.output)?;
    let root = staged.path();
    let styled = restyle(&model, &avatar, style)?;
    styled.save(&root.join("avatar.safetensors"))?;
    let mut driver = Driver::new(&model, &styled)?;
    driver.pose(&styled.params)?;
    let cam = stage::still(a.size, &model, &styled, driver.verts());
    let img = stage::Painter::of(&styled).paint(driver.gaussians(), &cam)?;
    smalpets_pipeline::picture::write_png(&root.join("preview.png"), &img)?;
    let fps = 24.0;
    let frames = load_frames("walk", &model, &styled, fps, None)?;
    let cams = plan_cameras(CameraMode::Auto, a.size, &model, &styled, &frames)?;
    let mut sink = Sink::open(&root.join("walk.gif"))?;
    play(&mut driver, &frames, &cams, &mut sink, &|_| {})?;
    sink.finish(fps)?;
    let out = staged.commit()?;
    let added = styled.gaussians.len() - avatar.gaussians.len();
    println!(
        "wrote {} ({} style; {} Gaussians{})",
        out.display(),
        style.name(),
        styled.gaussians.len(),
        if added > 0 {
            format!(", {added} of them outline")
        } else {
            String::new()
        }
    );
    Ok(())
}
