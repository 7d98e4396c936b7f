//! `smalpets asset info FILE`: what an asset holds and which way it stands.

use std::path::PathBuf;

use smalpets_views::orient::guess_orientation;
use smalpets_views::{AssetStats, ImportOptions, load_asset};

#[derive(Debug, clap::Subcommand)]
pub enum AssetCommand {
    /// Print meshes, triangles, textures, skins, animations, bounds and the guessed
    /// up axis and facing direction of a .glb/.gltf/.obj/.ply asset.
    Info {
        /// The asset file.
        file: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(c: AssetCommand) -> anyhow::Result<()> {
    match c {
        AssetCommand::Info { file, json } => info(file, json),
    }
}

fn info(file: PathBuf, json: bool) -> anyhow::Result<()> {
    let asset = load_asset(&file, &ImportOptions::default())?;
    let s: &AssetStats = &asset.stats;
    if json {
        let (lo, hi) = asset.bounds();
        let g = guess_orientation(&asset);
        let out = serde_json::json!({
            "file": file.display().to_string(),
            "format": format!("{:?}", s.format),
            "gaussians": s.gaussians,
            "meshes": s.meshes,
            "primitives": s.primitives,
            "nodes": s.nodes,
            "triangles": s.triangles,
            "vertices": s.vertices,
            "materials": s.materials,
            "vertex_coloured_primitives": s.vertex_colored_primitives,
            "textures": s.textures.iter().map(|(w, h)| [w, h]).collect::<Vec<_>>(),
            "skins": s.skins.iter().map(|k| serde_json::json!({ "name": k.name, "joints": k.joints })).collect::<Vec<_>>(),
            "animations": s.animations.iter().map(|a| serde_json::json!({ "name": a.name, "seconds": a.duration_secs })).collect::<Vec<_>>(),
            "bounds": { "min": lo.to_array(), "max": hi.to_array() },
            "up_guess": { "axis": g.up.to_string(), "confidence": g.up_confidence },
            "forward_guess": { "direction": g.forward.to_array(), "confidence": g.forward_confidence },
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("file: {}", file.display());
    println!("format: {:?}", s.format);
    if s.gaussians > 0 {
        println!("gaussians: {}", s.gaussians);
    } else {
        println!(
            "meshes: {}  primitives: {}  nodes: {}",
            s.meshes, s.primitives, s.nodes
        );
        println!("triangles: {}  vertices: {}", s.triangles, s.vertices);
        println!(
            "materials: {}  vertex-coloured primitives: {}",
            s.materials, s.vertex_colored_primitives
        );
        let tex: Vec<String> = s.textures.iter().map(|(w, h)| format!("{w}x{h}")).collect();
        println!("textures: {} [{}]", tex.len(), tex.join(", "));
        let skins: Vec<String> = s
            .skins
            .iter()
            .map(|k| format!("{:?} ({} joints)", k.name, k.joints))
            .collect();
        println!("skins: {} [{}]", skins.len(), skins.join(", "));
        let anims: Vec<String> = s
            .animations
            .iter()
            .map(|a| format!("{:?} {:.2}s", a.name, a.duration_secs))
            .collect();
        println!("animations: {} [{}]", anims.len(), anims.join(", "));
    }
    let (lo, hi) = asset.bounds();
    println!(
        "bounds: min [{:.4}, {:.4}, {:.4}] max [{:.4}, {:.4}, {:.4}] size [{:.4}, {:.4}, {:.4}]",
        lo.x,
        lo.y,
        lo.z,
        hi.x,
        hi.y,
        hi.z,
        hi.x - lo.x,
        hi.y - lo.y,
        hi.z - lo.z
    );
    let g = guess_orientation(&asset);
    println!("up (guess): {} (confidence {:.2})", g.up, g.up_confidence);
    println!(
        "forward (guess): [{:.3}, {:.3}, {:.3}] (confidence {:.2})",
        g.forward.x, g.forward.y, g.forward.z, g.forward_confidence
    );
    Ok(())
}
