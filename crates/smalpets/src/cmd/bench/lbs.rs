//! `smalpets bench lbs`: LBS forward and forward + backward time on a synthetic model of
//! the official SMAL's size (3889 vertices, 35 joints), with and without pose blend
//! shapes. Single-threaded by construction (LBS uses no thread pool), so the number is
//! the cost per call on one core.

use smalpets_core::rng;
use smalpets_smal::synthetic::{SyntheticSpec, synthetic_model};
use smalpets_smal::{BodyParams, Lbs, ParamGrads};

use super::median_ms;

#[derive(Debug, clap::Args)]
pub struct LbsArgs {
    /// Vertices of the synthetic model.
    #[arg(long, default_value_t = 3889)]
    verts: usize,
    /// Shape directions.
    #[arg(long, default_value_t = 20)]
    betas: usize,
    /// Skinning influences per vertex.
    #[arg(long, default_value_t = 4)]
    influences: usize,
    /// Timed calls per measurement (the median is reported).
    #[arg(long, default_value_t = 201)]
    iters: usize,
    /// Untimed calls before each measurement.
    #[arg(long, default_value_t = 20)]
    warmup: usize,
    /// Print one JSON object per configuration instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(a: LbsArgs) -> anyhow::Result<()> {
    if a.verts < 3 || a.iters == 0 {
        anyhow::bail!(
            "--verts must be at least 3 (each synthetic joint is regressed from 3 vertices) and --iters at least 1"
        );
    }
    if !a.json {
        println!(
            "LBS, {} vertices, 35 joints, {} shape directions, {} influences/vertex, one thread, median of {} (warm-up {})",
            a.verts, a.betas, a.influences, a.iters, a.warmup
        );
        println!(
            "{:>9} {:>11} {:>21}",
            "posedirs", "forward ms", "forward+backward ms"
        );
    }
    for posedirs in [true, false] {
        let model = synthetic_model(SyntheticSpec {
            verts: a.verts,
            betas: a.betas,
            influences: a.influences,
            posedirs,
            seed: 7,
        });
        // Every joint bent, so no pose blend feature is skipped as zero.
        let mut r = rng::seeded(1);
        let mut params = BodyParams::zeros(&model);
        params
            .betas
            .iter_mut()
            .for_each(|b| *b = rng::normal(&mut r));
        params
            .pose
            .iter_mut()
            .for_each(|t| *t = 0.3 * rng::normal(&mut r));
        params.global_orient = [0.1, 0.2, 0.3];
        params.offsets = Some(vec![0.001; 3 * model.num_verts()]);
        let v_verts: Vec<f32> = (0..3 * model.num_verts())
            .map(|_| rng::normal(&mut r))
            .collect();

        let mut lbs = Lbs::new();
        let mut grads = ParamGrads::default();
        let forward_ms = median_ms(a.warmup, a.iters, || {
            lbs.forward(&model, &params).expect("valid parameters");
        });
        let both_ms = median_ms(a.warmup, a.iters, || {
            lbs.forward(&model, &params).expect("valid parameters");
            lbs.backward(&model, &v_verts, None, &mut grads);
        });
        let label = if posedirs { "present" } else { "absent" };
        if a.json {
            let row = serde_json::json!({
                "verts": a.verts, "joints": model.num_joints(), "betas": a.betas,
                "influences": a.influences, "posedirs": posedirs,
                "forward_ms": forward_ms, "forward_backward_ms": both_ms,
            });
            println!("{row}");
        } else {
            println!("{label:>9} {forward_ms:>11.3} {both_ms:>21.3}");
        }
    }
    Ok(())
}
