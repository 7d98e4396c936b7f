//! `smalpets bench fit` runs the real fit and reports a positive time per iteration of
//! each stage, with the stage's Gaussian count and the preset's image size.

use std::process::Command;

#[test]
fn bench_fit_reports_both_stages() {
    let out = Command::new(env!("CARGO_BIN_EXE_smalpets"))
        .args(["bench", "fit", "--preset", "fast", "--iters", "5", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["preset"], "fast");
    assert_eq!(j["image_size"], 64);
    assert_eq!(j["iters"], 5);
    for stage in ["stage1", "stage2"] {
        let ms = j[stage]["ms_per_iter"].as_f64().unwrap();
        let n = j[stage]["gaussians"].as_u64().unwrap();
        assert!(ms > 0.0 && ms < 10_000.0, "{stage}: {ms} ms/iter");
        assert!(n > 1000, "{stage}: {n} Gaussians");
    }
}
