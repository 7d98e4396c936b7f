//! `smalpets bench fit`: the cost of one training iteration of the whole fit, not just
//! the rasterizer (the Stage I bound-Gaussian transform and its backward, the render,
//! L1 + SSIM and their gradients, the regularisers, Adam, and in Stage II L_dist's
//! closest-point queries and density control), and where a whole fit's wall time goes.
//!
//! It runs the real `smalpets fit` on the demo's asset (the built-in dog with its
//! procedural coat, 96 views) at a preset's image size and SH degree, shortened to
//! `--iters` iterations per stage, and reads the steps' times from its report
//! (`seconds`). The whole fit is projected from that run: its steps outside training
//! as they took, each stage at its time per iteration over the preset's iterations.
//! `--whole` then runs the preset's full schedule too and puts the measured times
//! beside the projected ones (densification changes a stage's Gaussian count, and with
//! it its time per iteration, so the two differ).

use anyhow::Context;
use serde_json::{Value, json};

use super::super::demo::{fit_demo_dog, write_demo_dog};
use super::super::fit::PresetArg;

#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Preset whose image size, SH degree, density control and schedule are timed.
    #[arg(long, value_enum, default_value = "default")]
    preset: PresetArg,
    /// Iterations of each stage in the short run the whole fit is projected from.
    #[arg(long, default_value_t = 300)]
    iters: usize,
    /// Also run the preset's whole fit and print its measured times beside the projection.
    #[arg(long)]
    whole: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// The steps of a fit of an asset, as report.json's `seconds` names them, and how the
/// table calls them.
const STEPS: [(&str, &str); 8] = [
    ("views", "views"),
    ("registration", "registration"),
    ("stage1", "Stage I"),
    ("stage2", "Stage II"),
    ("fit_other", "held-out, hug, unseen"),
    ("bake", "bake skinning"),
    ("check", "animation check"),
    ("outputs", "outputs"),
];

pub fn run(a: FitArgs) -> anyhow::Result<()> {
    if a.iters == 0 {
        anyhow::bail!("--iters must be at least 1");
    }
    let dir = tempfile::tempdir().context("cannot make a temporary folder")?;
    let glb = write_demo_dog(dir.path())?;
    let full = smalpets_fit::options::FitOptions::preset(a.preset.into());
    // Densification stays within the shortened Stage II, as the options require.
    let short = fit_report(
        &glb,
        &dir.path().join("short"),
        a.preset,
        vec![
            format!("stage1_iters={}", a.iters),
            format!("stage2_iters={}", a.iters),
            format!("densify_until={}", full.densify_until.min(a.iters)),
        ],
    )?;
    let whole = if a.whole {
        Some(fit_report(
            &glb,
            &dir.path().join("whole"),
            a.preset,
            vec![],
        )?)
    } else {
        None
    };
    // What ran, as the fit recorded it.
    let opts = &short["options"];
    let stage = |name: &str| {
        let s = &short["stages"][name];
        let ms = 1e3 * s["seconds"].as_f64().unwrap_or(0.0) / a.iters as f64;
        (ms, s["gaussians"].as_u64().unwrap_or(0))
    };
    let (ms1, n1) = stage("stage1");
    let (ms2, n2) = stage("stage2");
    let step_seconds = |report: &Value, key: &str| report["seconds"][key].as_f64().unwrap_or(0.0);
    let projected: Vec<f64> = STEPS
        .iter()
        .map(|&(key, _)| match key {
            "stage1" => ms1 * full.stage1_iters as f64 / 1e3,
            "stage2" => ms2 * full.stage2_iters as f64 / 1e3,
            _ => step_seconds(&short, key),
        })
        .collect();
    let measured: Option<Vec<f64>> = whole
        .as_ref()
        .map(|w| STEPS.iter().map(|&(key, _)| step_seconds(w, key)).collect());
    // The measured total is the fit's own wall clock (its set-up between steps included).
    let measured_total = whole.as_ref().map(|w| step_seconds(w, "total"));
    let projected_total: f64 = projected.iter().sum();
    let by_step = |v: &[f64], total: f64| -> Value {
        let mut m: serde_json::Map<String, Value> = STEPS
            .iter()
            .zip(v)
            .map(|(&(key, _), &s)| (key.to_string(), json!(s)))
            .collect();
        m.insert("total".into(), json!(total));
        Value::Object(m)
    };
    if a.json {
        println!(
            "{}",
            json!({
                "preset": opts["preset"],
                "image_size": opts["image_size"],
                "sh_degree": opts["sh_degree"],
                "threads": rayon::current_num_threads(),
                "iters": a.iters,
                "stage1": { "ms_per_iter": ms1, "gaussians": n1 },
                "stage2": { "ms_per_iter": ms2, "gaussians": n2 },
                "projected_seconds": by_step(&projected, projected_total),
                "measured_seconds": measured.as_deref().zip(measured_total).map(|(m, t)| by_step(m, t)),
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
    println!();
    println!(
        "whole fit ({} + {} iterations), seconds:",
        full.stage1_iters, full.stage2_iters
    );
    println!("{:>22} {:>10} {:>10}", "step", "projected", "measured");
    let cell = |v: Option<f64>| v.map_or("-".to_string(), |s| format!("{s:.1}"));
    for (i, &(_, label)) in STEPS.iter().enumerate() {
        let m = measured.as_ref().map(|m| m[i]);
        println!("{label:>22} {:>10.1} {:>10}", projected[i], cell(m));
    }
    println!(
        "{:>22} {projected_total:>10.1} {:>10}",
        "total",
        cell(measured_total)
    );
    Ok(())
}

/// Fits the demo dog at `preset` with `options` into `out` and reads its report.
fn fit_report(
    glb: &std::path::Path,
    out: &std::path::Path,
    preset: PresetArg,
    options: Vec<String>,
) -> anyhow::Result<Value> {
    fit_demo_dog(glb.to_path_buf(), out, preset, options, true)?;
    let path = out.join("report.json");
    serde_json::from_slice(
        &std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?,
    )
    .with_context(|| format!("cannot parse {}", path.display()))
}
