//! `smalpets pose AVATAR --set JOINT=RX,RY,RZ ... | --pose FILE -o frame.png|frame.ply`:
//! one posed frame of an avatar, as a picture or as a 3DGS PLY of the posed Gaussians.

use std::path::PathBuf;

use anyhow::bail;
use smalpets_rig::drive::Driver;
use smalpets_rig::pose::{apply, parse_pose};

use super::animate::{check_size, open_avatar};
use super::body_model::SmalArg;
use smalpets_pipeline::stage;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// Rotate a joint on top of the fitted pose: JOINT=RX,RY,RZ, an axis-angle vector in
    /// DEGREES in the SMAL frame (x forward, y left, z up). JOINT is a model joint name
    /// (LLeg1, Head, Tail3, ...) or a plain word (left_front_leg, head, jaw, ears, tail,
    /// spine, ...). E.g. left_front_leg=0,-70,0 raises the left front leg forward.
    /// Repeatable; applied after --pose.
    #[arg(long = "set", value_name = "JOINT=RX,RY,RZ")]
    pub sets: Vec<String>,
    /// A pose file (TOML or JSON): joint → [rx, ry, rz] axis-angle degrees, or
    /// { euler = [x, y, z] } degrees.
    #[arg(long, value_name = "FILE")]
    pub pose: Option<PathBuf>,
    /// Output: .png for a picture, .ply for the posed Gaussians (3DGS PLY).
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Picture size in pixels (PNG output).
    #[arg(long, default_value_t = 384, value_name = "PX")]
    pub size: u32,
    #[command(flatten)]
    pub smal: SmalArg,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let png = match ext.as_deref() {
        Some("png") => true,
        Some("ply") => false,
        _ => bail!(
            "cannot tell the output format of {}: use .png or .ply",
            a.output.display()
        ),
    };
    check_size(a.size)?;
    smalpets_core::atomic::check_writable(&a.output)?;
    let (avatar, model) = open_avatar(&a.avatar, &a.smal)?;
    let spec = parse_pose(&model, a.pose.as_deref(), &a.sets)?;
    let params = apply(&avatar.params, &spec.resolve(&model));
    let mut driver = Driver::new(&model, &avatar)?;
    driver.pose(&params)?;
    if png {
        let cam = stage::still(a.size, &model, &avatar, driver.verts());
        let img = stage::Painter::of(&avatar).paint(driver.gaussians(), &cam)?;
        smalpets_pipeline::picture::write_png(&a.output, &img)?;
    } else {
        let g = driver.gaussians();
        smalpets_core::atomic::write_atomic_with(&a.output, |w| {
            smalpets_splat::gaussian_ply::write_ply_to(w, g)
        })?;
    }
    println!("wrote {}", a.output.display());
    Ok(())
}
