//! `smalpets views`: render the pseudo-ground-truth multi-view dataset of an asset.

use std::path::PathBuf;

use smalpets_pipeline::views::{ViewsSpec, render_views};
use smalpets_views::orient::SignedAxis;

use super::progress::Display;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The asset (.glb, .gltf, .obj, .ply mesh or 3DGS .ply).
    #[arg(long)]
    pub asset: PathBuf,
    /// Output folder (must not exist, or be empty).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Number of views.
    #[arg(long, default_value_t = 96)]
    pub count: usize,
    /// How many views are held out for testing (spread evenly).
    #[arg(long, default_value_t = 8)]
    pub holdout: usize,
    /// Camera distance from the centre (the asset is scaled into the unit sphere).
    #[arg(long, default_value_t = 2.0)]
    pub radius: f32,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 40.0)]
    pub fov: f32,
    /// Image width and height in pixels.
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Restrict cameras to elevations MIN,MAX in degrees (e.g. -10,60).
    #[arg(long, value_parser = parse_band, allow_hyphen_values = true)]
    pub elevation: Option<(f32, f32)>,
    /// The asset's up axis (+x, -x, +y, -y, +z, -z); guessed from the geometry if absent.
    #[arg(long, allow_hyphen_values = true)]
    pub up: Option<SignedAxis>,
    /// The direction the animal faces (an axis like +z); guessed if absent.
    #[arg(long, allow_hyphen_values = true)]
    pub forward: Option<SignedAxis>,
    /// Pose a skinned glTF at this animation frame (time N/30 s) instead of the rest pose.
    #[arg(long)]
    pub frame: Option<u32>,
    /// Which glTF animation --frame samples (name or index; the first by default).
    #[arg(long)]
    pub animation: Option<String>,
    /// Shade with a simple Lambert light instead of unlit albedo.
    #[arg(long)]
    pub lit: bool,
    /// Also write an 8-view contact sheet PNG beside the dataset (OUTPUT.contact.png).
    #[arg(long)]
    pub contact_sheet: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
}

fn parse_band(s: &str) -> Result<(f32, f32), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or("expected MIN,MAX in degrees, e.g. -10,60")?;
    let a: f32 = a
        .trim()
        .parse()
        .map_err(|_| format!("{a:?} is not a number"))?;
    let b: f32 = b
        .trim()
        .parse()
        .map_err(|_| format!("{b:?} is not a number"))?;
    if !(-90.0..=90.0).contains(&a) || !(-90.0..=90.0).contains(&b) || a > b {
        return Err("the band must satisfy -90 <= MIN <= MAX <= 90".into());
    }
    Ok((a, b))
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let spec = ViewsSpec {
        asset: a.asset,
        output: a.output,
        count: a.count,
        holdout: a.holdout,
        radius: a.radius,
        fov: a.fov,
        size: a.size,
        elevation: a.elevation,
        up: a.up,
        forward: a.forward,
        frame: a.frame,
        animation: a.animation,
        lit: a.lit,
        contact_sheet: a.contact_sheet,
    };
    let show = Display::new(a.quiet, false);
    render_views(&spec, &|e| show.event(e))?;
    show.finish();
    Ok(())
}
