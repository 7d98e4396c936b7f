//! `smalpets info AVATAR`: what an avatar file holds.

use std::path::PathBuf;

use smalpets_rig::avatar::{Avatar, FORMAT, VERSION};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let av = Avatar::load(&a.avatar)?;
    let g = &av.gaussians;
    let p = &av.params;
    if a.json {
        let provenance: serde_json::Value =
            serde_json::from_str(&av.provenance).unwrap_or(av.provenance.clone().into());
        let out = serde_json::json!({
            "file": a.avatar.display().to_string(),
            "format": FORMAT,
            "version": VERSION,
            "model": { "name": av.model.name, "hash": av.model.hash },
            "body_mesh": { "vertices": av.rest_verts.len() / 3, "faces": av.faces.len() },
            "gaussians": g.len(),
            "sh_degree": g.sh_degree,
            "skinning_k": av.skinning.k,
            "params": {
                "betas": p.betas,
                "pose": p.pose,
                "global_orient": p.global_orient,
                "transl": p.transl,
                "scale": p.scale,
                "offsets": p.offsets.is_some(),
            },
            "posture": av.posture,
            "up": av.up,
            "provenance": provenance,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("{}: {FORMAT} version {VERSION}", a.avatar.display());
    println!("body model:   {} (hash {})", av.model.name, av.model.hash);
    println!(
        "body mesh:    {} vertices, {} faces",
        av.rest_verts.len() / 3,
        av.faces.len()
    );
    println!("gaussians:    {} (SH degree {})", g.len(), g.sh_degree);
    println!(
        "skinning:     {} nearest faces per Gaussian (paper: K = 10)",
        av.skinning.k
    );
    let norm = |v: &[f32]| v.iter().map(|x| x * x).sum::<f32>().sqrt();
    println!(
        "body params:  {} betas (|beta| {:.3}), pose |theta| {:.3} rad over {} joints, scale {:.3}, translation [{:.3}, {:.3}, {:.3}], offsets {}",
        p.betas.len(),
        norm(&p.betas),
        norm(&p.pose),
        p.pose.len() / 3,
        p.scale,
        p.transl[0],
        p.transl[1],
        p.transl[2],
        p.offsets.as_ref().map_or("none".to_string(), |d| format!(
            "max {:.4}",
            d.iter().fold(0.0f32, |m, x| m.max(x.abs()))
        ))
    );
    println!(
        "posture:      {} (clips keyed from standing play from it)",
        av.posture
    );
    if let Some(t) = av.train_pixel {
        println!("trained at:   {t:.5} scene units per pixel (finer renders keep that footprint)");
    }
    println!("provenance:   {}", av.provenance);
    Ok(())
}
