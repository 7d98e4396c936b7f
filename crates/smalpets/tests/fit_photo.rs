//! `smalpets fit --image` on the RGBA cartoon dog (its alpha is the mask), `--preset
//! fast`: every output of the photo path is written and the fitted body covers the
//! dog's silhouette.
//!
//! Threshold: the body-fit IoU (`photo.iou`) must exceed 0.75 — measured 0.959 (release,
//! 2026-12-14). The avatar rendered at the input view is only smoke-checked (> 0.6,
//! measured 0.637) until the pipeline's registration starts from the photo fit.
//! A body that found the dog but not its pose (the start of the fit, or a wrong
//! heading) stays under 0.6, and the pipeline registration flags below 0.6 as a poor fit.

use std::process::Command;

use smalpets_core::testdata::shared;

#[test]
fn fast_fit_of_the_cartoon_dog_photo() {
    let photo = shared("testdata/images/dog_cartoon_cg__threestudio_dog1_rgba.png");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dog");
    let status = Command::new(env!("CARGO_BIN_EXE_smalpets"))
        .args(["fit", "--image"])
        .arg(&photo)
        .args(["--preset", "fast", "--quiet", "-o"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    for f in [
        "avatar.safetensors",
        "report.json",
        "mask.png",
        "fit.png",
        "proxy.glb",
        "photo_view.png",
        "turntable.png",
    ] {
        assert!(out.join(f).exists(), "{f} was not written");
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let p = &report["photo"];
    let iou = p["iou"].as_f64().unwrap();
    let avatar_iou = p["avatar_at_input_view"]["iou"].as_f64().unwrap();
    eprintln!(
        "body IoU {iou:.3}, avatar IoU {avatar_iou:.3}, PSNR in mask {:.2} dB",
        p["avatar_at_input_view"]["psnr_in_mask"]
    );
    assert!(iou > 0.75, "photo.iou {iou}");
    assert!(
        avatar_iou > 0.6,
        "the avatar seen from the photo's camera: IoU {avatar_iou}"
    );
    assert_eq!(p["foreground"], "Alpha");
    assert!(
        report["stages"]["stage2"].is_object(),
        "the normal fit ran on the proxy"
    );
    let t = &p["texture"];
    assert_eq!(
        t["seen"].as_u64().unwrap()
            + t["mirrored"].as_u64().unwrap()
            + t["diffused"].as_u64().unwrap(),
        t["vertices"].as_u64().unwrap(),
        "every proxy vertex is painted"
    );
}
