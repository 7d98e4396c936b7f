//! Registration on real image-to-3D outputs whose pose a person wrote down
//! (`../shared/testdata/generated/PROVENANCE.md`): the SPAR3D husky sits, the SPAR3D
//! horse walks. Each must be registered in that pose, not flagged as a poor fit
//! (held-out silhouette IoU at least `POOR_IOU`), and the fit must record every
//! hypothesis it scored. Registration and the body fit only (`stage1_iters=0`,
//! `stage2_iters=0`), `fast`.

mod fast_fit;

use smalpets_core::testdata::shared;
use smalpets_fit::register::POOR_IOU;

fn register_only(asset: &str, family: &str) -> serde_json::Value {
    let fit = fast_fit::fast_fit(
        "--asset",
        &shared(asset),
        "reg",
        &["report.json", "body_fit.png"],
        &[
            "--family",
            family,
            "--option",
            "stage1_iters=0",
            "--option",
            "stage2_iters=0",
            "--option",
            "densify_until=0",
        ],
    );
    let sheet = image::open(fit.out.join("body_fit.png")).unwrap();
    assert!(
        sheet.width() >= 256,
        "body_fit.png shows the views large enough to judge"
    );
    let r = fit.report["registration"].clone();
    eprintln!(
        "{asset}: from {} as {}, held-out IoU {:.3}, {} hypotheses",
        r["start_pose"],
        r["pose"],
        r["iou"].as_f64().unwrap(),
        r["hypotheses"].as_array().unwrap().len()
    );
    assert!(r["hypotheses"].as_array().unwrap().len() >= 4);
    let iou = r["iou"].as_f64().unwrap() as f32;
    assert!(
        iou >= POOR_IOU && r["poor_fit"] == false,
        "held-out IoU {iou}"
    );
    r
}

#[test]
fn the_sitting_husky_is_registered_sitting() {
    smalpets_core::needs_shared!();
    let r = register_only(
        "testdata/generated/spar3d_dog_husky_sitting_fromphoto.glb",
        "dog",
    );
    assert_eq!(r["pose"], "sit");
}

#[test]
fn the_walking_horse_is_registered_standing_or_walking() {
    smalpets_core::needs_shared!();
    let r = register_only("testdata/generated/spar3d_horse_walking.glb", "horse");
    let pose = r["pose"].as_str().unwrap();
    assert!(pose == "stand" || pose == "walk", "registered as {pose}");
}
