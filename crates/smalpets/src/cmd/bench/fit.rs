//! `smalpets bench fit`: the cost of one training iteration of the whole fit, not just
//! the rasterizer: the Stage I bound-Gaussian transform and its backward, the render,
//! L1 + SSIM and their gradients, the regularisers, Adam, and in Stage II L_dist's
//! closest-point queries (every 10th step) and density control.
//!
//! It runs the real `smalpets fit` on the demo's asset (the built-in dog with its
//! procedural coat, 96 views) at a preset's image size and SH degree, shortened to
//! `--iters` iterations per stage, and reads the stage times from its report.

use anyhow::Context;

use super::super::demo::{fit_demo_dog, write_demo_dog};
use super::super::fit::PresetArg;

#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Preset whose image size, SH degree and density control are timed.
    #[arg(long, value_enum, default_value = "default")]
    preset: PresetArg,
    /// Iterations of each stage.
    #[arg(long, default_value_t = 300)]
    iters: usize,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(a: FitArgs) -> anyhow::Result<()> {
    if a.iters == 0 {
        anyhow::bail!("--iters must be at least 1");
    }
    let dir = tempfile::tempdir().context("cannot make a temporary folder")?;
    let glb = write_demo_dog(dir.path())?;
    let out = dir.path().join("avatar");
    // Densification stays within the shortened Stage II, as the options require.
    let densify_until = smalpets_fit::options::FitOptions::preset(a.preset.into())
        .densify_until
        .min(a.iters);
    fit_demo_dog(
        glb,
        &out,
        a.preset,
        vec![
            format!("stage1_iters={}", a.iters),
            format!("stage2_iters={}", a.iters),
            format!("densify_until={densify_until}"),
        ],
        true,
    )?;
    let path = out.join("report.json");
    let report: serde_json::Value = serde_json::from_slice(
        &std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?,
    )?;
    // What ran, as the fit recorded it.
    let opts = &report["options"];
    let stage = |name: &str| {
        let s = &report["stages"][name];
        let ms = 1e3 * s["seconds"].as_f64().unwrap_or(0.0) / a.iters as f64;
        (ms, s["gaussians"].as_u64().unwrap_or(0))
    };
    let (ms1, n1) = stage("stage1");
    let (ms2, n2) = stage("stage2");
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "preset": opts["preset"],
                "image_size": opts["image_size"],
                "sh_degree": opts["sh_degree"],
                "threads": rayon::current_num_threads(),
                "iters": a.iters,
                "stage1": { "ms_per_iter": ms1, "gaussians": n1 },
                "stage2": { "ms_per_iter": ms2, "gaussians": n2 },
            })
        );
        return Ok(());
    }
    println!(
        "fit iteration on the demo dog (96 views), preset {}: {} px, SH degree {}, {} threads, {} iterations per stage",
        opts["preset"].as_str().unwrap_or_default(),
        opts["image_size"],
        opts["sh_degree"],
        rayon::current_num_threads(),
        a.iters
    );
    println!("{:>9} {:>10} {:>10}", "stage", "ms/iter", "Gaussians");
    println!("{:>9} {ms1:>10.2} {n1:>10}", "Stage I");
    println!("{:>9} {ms2:>10.2} {n2:>10}", "Stage II");
    Ok(())
}
