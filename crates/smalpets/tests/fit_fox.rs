//! `smalpets fit --preset fast` on a real test mesh (Fox.glb, textured and skinned).
//!
//! The threshold: an empty render (all background) of the held-out views already scores
//! some PSNR because most of each frame is background, so the fit must beat that
//! baseline by a margin that only a recognisable, coloured fox reaches (4 dB: measured,
//! the empty render scores 14.9 dB and the fast preset 19.6 dB after Stage I, 20.2 dB
//! after Stage II).

mod fast_fit;

use smalpets_core::testdata::shared;

#[test]
fn fast_fit_of_the_fox_beats_an_empty_render() {
    smalpets_core::needs_shared!();
    let fit = fast_fit::fast_fit(
        "--asset",
        &shared("testdata/meshes/Fox.glb"),
        "fox",
        &[
            "avatar.safetensors",
            "report.json",
            "preview.png",
            "body.glb",
            "turntable.gif",
        ],
        &[],
    );
    let (out, report) = (&fit.out, &fit.report);
    let psnr = |stage: &str| report["stages"][stage]["heldout"]["psnr"].as_f64().unwrap();

    // Baseline: the held-out ground truth over white against plain white.
    let ds = smalpets_views::read_dataset(out.join("views")).unwrap();
    let mut baseline = 0.0;
    for &i in &ds.test {
        let img = &ds.images[i];
        let mut se = 0.0f64;
        for p in img.pixels() {
            let a = p[3] as f64 / 255.0;
            for c in 0..3 {
                let gt = a * p[c] as f64 / 255.0 + (1.0 - a);
                se += (1.0 - gt).powi(2);
            }
        }
        let mse = se / (3 * img.width() * img.height()) as f64;
        baseline += 10.0 * (1.0 / mse).log10();
    }
    baseline /= ds.test.len() as f64;
    eprintln!(
        "empty render {baseline:.2} dB, Stage I {:.2} dB, Stage II {:.2} dB",
        psnr("stage1"),
        psnr("stage2")
    );
    assert!(
        psnr("stage2") > baseline + 4.0,
        "Stage II does not beat an empty render by 4 dB"
    );
    assert!(
        psnr("stage2") >= psnr("stage1") - 0.5,
        "Stage II lost what Stage I had"
    );
    assert!(
        !out.with_file_name("fox.checkpoint").exists(),
        "a finished fit removes its checkpoint"
    );
}
