//! `smalpets bench raster`: the rasterizer on the scene of shared/bench/README.md, the
//! same scene `torch_splat_bench.py` builds, so the two can be compared as ratios.

use super::{cpu_ms, median_ms};
use smalpets_core::adam::{Adam, AdamConfig};
use smalpets_core::stats::peak_rss_mb;
use smalpets_raster::{ImageGrads, Rasterizer, RenderOptions, bench_scene};

#[derive(Debug, clap::Args)]
pub struct RasterArgs {
    /// Gaussian counts to time.
    #[arg(long, num_args = 1.., default_values_t = [5_000, 20_000, 50_000, 100_000])]
    n: Vec<usize>,
    /// Timed runs per measurement (the median is reported).
    #[arg(long, default_value_t = 9)]
    iters: usize,
    /// Untimed runs before each measurement.
    #[arg(long, default_value_t = 2)]
    warmup: usize,
    /// Print one JSON object per N instead of a table.
    #[arg(long)]
    json: bool,
}

/// The largest `--n`: a degree-3 cloud of this size and its training state take a few GB.
const MAX_N: usize = 2_000_000;

pub fn run(a: RasterArgs) -> anyhow::Result<()> {
    if a.iters == 0 || a.n.iter().any(|&n| n > MAX_N) {
        anyhow::bail!("--iters must be at least 1 and each --n at most {MAX_N} Gaussians");
    }
    let cam = bench_scene::camera();
    let opts = RenderOptions::default();
    if !a.json {
        println!(
            "rasterizer, {0}x{0}, {1} threads, median of {2} (warm-up {3})",
            bench_scene::SIZE,
            rayon::current_num_threads(),
            a.iters,
            a.warmup
        );
        println!(
            "{:>8} {:>11} {:>11} {:>10} {:>13} {:>8}",
            "N", "forward ms", "render ms", "step ms", "step cpu ms", "peak MB"
        );
    }
    let mut r = Rasterizer::default();
    for &n in &a.n {
        let target = r
            .render(&bench_scene::gaussians(n, 1234), &cam, &opts)?
            .rgb
            .clone();
        let mut g = bench_scene::gaussians(n, 0);
        let render_ms = median_ms(a.warmup, a.iters, || {
            r.render(&g, &cam, &opts).expect("valid scene");
        });
        let forward_ms = median_ms(a.warmup, a.iters, || {
            r.render_differentiable(&g, &cam, &opts)
                .expect("valid scene");
        });
        let lr = 1e-3;
        let mut adam = Adam::new(
            AdamConfig {
                eps: 1e-15,
                ..AdamConfig::default()
            },
            &[
                (lr, 3 * n),
                (lr, 3 * n),
                (lr, 4 * n),
                (lr, n),
                (lr, g.sh.len()),
            ],
        );
        let mut v_rgb = vec![0.0f32; target.len()];
        let cpu0 = cpu_ms();
        let step_ms = median_ms(a.warmup, a.iters, || {
            let out = r
                .render_differentiable(&g, &cam, &opts)
                .expect("valid scene");
            // L1 = mean |I − target|; its gradient is sign(I − target) / len.
            let scale = 1.0 / target.len() as f32;
            for ((v, x), t) in v_rgb.iter_mut().zip(&out.rgb).zip(&target) {
                // Branch-free, so it vectorises.
                *v = scale * (f32::from(u8::from(x > t)) - f32::from(u8::from(x < t)));
            }
            let grads = r
                .backward(
                    &g,
                    &cam,
                    &ImageGrads {
                        v_rgb: &v_rgb,
                        v_alpha: None,
                        v_depth: None,
                    },
                )
                .expect("saved state");
            adam.step(
                &mut [
                    &mut g.means,
                    &mut g.log_scales,
                    &mut g.quats,
                    &mut g.opacity_logits,
                    &mut g.sh,
                ],
                &[
                    &grads.v_means,
                    &grads.v_log_scales,
                    &grads.v_quats,
                    &grads.v_opacity_logits,
                    &grads.v_sh,
                ],
            );
        });
        // Mean CPU time of all threads per step (warm-up included): wall ≈ cpu / threads
        // on an idle machine, so a larger wall time means the machine was busy.
        let step_cpu_ms = (cpu_ms() - cpu0) / (a.warmup + a.iters.max(1)) as f64;
        let rss = peak_rss_mb();
        if a.json {
            let row = serde_json::json!({
                "n": n,
                "forward_ms": forward_ms,
                "render_ms": render_ms,
                "step_ms": step_ms,
                "peak_rss_mb": rss,
                "step_cpu_ms": step_cpu_ms,
            });
            println!("{row}");
        } else {
            println!(
                "{n:>8} {forward_ms:>11.2} {render_ms:>11.2} {step_ms:>10.2} {step_cpu_ms:>13.2} {rss:>8.1}"
            );
        }
    }
    Ok(())
}
