//! `smalpets bench fit` runs the real fit and reports a positive time per iteration of
//! each stage, with the stage's Gaussian count and the preset's image size, and where a
//! whole fit's time goes, projected and (`--whole`) measured.

use std::process::Command;

#[test]
fn bench_fit_reports_both_stages() {
    let out = Command::new(env!("CARGO_BIN_EXE_smalpets"))
        .args([
            "bench", "fit", "--preset", "fast", "--iters", "5", "--whole", "--json",
        ])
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
    // Where the time goes: every step timed, in the projection from the short run and in
    // the whole fast fit, whose steps add up to no more than its wall time.
    let projected = &j["projected_seconds"];
    let measured = &j["measured_seconds"];
    let steps = [
        "views",
        "registration",
        "stage1",
        "stage2",
        "fit_other",
        "bake",
        "check",
        "outputs",
    ];
    let mut sum = 0.0;
    for step in steps {
        let p = projected[step].as_f64().unwrap();
        let m = measured[step].as_f64().unwrap();
        assert!(p >= 0.0 && m >= 0.0, "{step}: projected {p}, measured {m}");
        sum += m;
    }
    for stage in ["registration", "stage1", "stage2"] {
        assert!(
            measured[stage].as_f64().unwrap() > 0.0,
            "{stage} took no time"
        );
    }
    let total = measured["total"].as_f64().unwrap();
    assert!(
        sum <= total + 1e-6,
        "steps {sum} s exceed the fit's {total} s"
    );
    // The projection runs the fast preset's 150 + 150 iterations at the short run's
    // pace: it lands within a factor of three of the real fit.
    let p = projected["total"].as_f64().unwrap();
    assert!(
        p > total / 3.0 && p < 3.0 * total,
        "projected {p} s, measured {total} s"
    );
}
