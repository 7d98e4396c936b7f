//! `smalpets bench ...`: timings of the hot paths, printed so they can be compared with
//! the reference implementations run on the same machine.

use std::time::Instant;

mod animate;
mod fit;
mod lbs;
mod raster;

#[derive(Debug, clap::Subcommand)]
pub enum BenchCommand {
    /// Time the Gaussian rasterizer on the scene of shared/bench/README.md: forward,
    /// render-only (no backward state) and one training step (forward + L1 + backward +
    /// Adam on all parameters), medians over --iters runs, and peak memory.
    Raster(raster::RasterArgs),
    /// Time LBS forward and forward + backward on a synthetic 3889-vertex, 35-joint model
    /// (the official SMAL's size), with and without pose blend shapes, on one thread.
    Lbs(lbs::LbsArgs),
    /// Time one animation frame of a synthetic 50k-Gaussian avatar: LBS + face frames +
    /// face-based skinning (K = 10), and the forward render at 256², with the frame rate.
    Animate(animate::AnimateArgs),
    /// Time one training iteration of Stage I and of Stage II (everything a step does,
    /// not only the rasterizer) on the demo's dog asset at a preset's image size.
    Fit(fit::FitArgs),
}

pub fn run(c: BenchCommand) -> anyhow::Result<()> {
    match c {
        BenchCommand::Raster(a) => raster::run(a),
        BenchCommand::Lbs(a) => lbs::run(a),
        BenchCommand::Animate(a) => animate::run(a),
        BenchCommand::Fit(a) => fit::run(a),
    }
}

/// Median wall time in ms of `iters` runs of `f` after `warmup` untimed ones.
fn median_ms(warmup: usize, iters: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..warmup {
        f();
    }
    let mut ms: Vec<f64> = (0..iters.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    ms[ms.len() / 2]
}

/// CPU time used so far by all threads of this process, in ms (Linux schedstat; 0
/// elsewhere). Beside wall time it shows how much a busy machine slowed a run.
fn cpu_ms() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    tasks
        .flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-6
}
