//! The library entry point end to end on the built-in dog: `fit_avatar` reports its steps
//! in order with the views' ticks and the stages' progress, and writes a whole avatar
//! folder; a `Cancel` raised during training stops it with `Cancelled` and leaves no
//! folder and no staging leftovers.

use std::path::Path;
use std::sync::Mutex;

use smalpets_fit::options::FitOptions;
use smalpets_pipeline::events::{Cancel, Cancelled, Event};
use smalpets_pipeline::mesh_out::{MeshFormat, write_mesh};
use smalpets_pipeline::{FitInput, FitRequest, fit_avatar};
use smalpets_smal::{BodyParams, Lbs, quadruped};

fn dog_glb(dir: &Path) -> std::path::PathBuf {
    let m = quadruped::builtin();
    let mut p = BodyParams::zeros(m);
    let mean = &m.family("dog").unwrap().mean;
    p.betas[..mean.len()].copy_from_slice(mean);
    let verts = Lbs::new().forward(m, &p).unwrap().verts.clone();
    let path = dir.join("dog.glb");
    write_mesh(&path, MeshFormat::Glb, &verts, &m.faces).unwrap();
    path
}

fn request(asset: &Path, output: &Path) -> FitRequest {
    FitRequest {
        input: FitInput::Asset(asset.to_path_buf()),
        family: "dog".into(),
        options: FitOptions::smoke(),
        output: output.to_path_buf(),
        checkpoint_every: 0,
        resume: false,
        model_source: "built-in".into(),
    }
}

#[test]
fn a_fit_reports_its_steps_in_order_and_a_raised_cancel_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let asset = dog_glb(dir.path());
    let model = quadruped::builtin();

    let events = Mutex::new(Vec::new());
    let out = dir.path().join("avatar");
    let done = fit_avatar(
        model,
        &request(&asset, &out),
        &|e| events.lock().unwrap().push(e),
        &Cancel::new(),
    )
    .unwrap();
    let events = events.into_inner().unwrap();
    let steps: Vec<&str> = events
        .iter()
        .filter_map(|e| match e {
            Event::Step(s) => Some(*s),
            _ => None,
        })
        .collect();
    assert_eq!(steps, ["views", "fit", "bake", "check", "outputs"]);
    let ticks = events
        .iter()
        .filter(|e| matches!(e, Event::Tick { step: "views", .. }))
        .count();
    assert_eq!(ticks, 96, "one tick per rendered view");
    // Each stage ends with its held-out PSNR, the summary carries the same.
    let closing: Vec<(&str, f32)> = events
        .iter()
        .filter_map(|e| match e {
            Event::Train(p) => p.heldout_psnr.map(|q| (p.stage, q)),
            _ => None,
        })
        .collect();
    assert_eq!(closing.len(), 2, "{closing:?}");
    assert_eq!(closing[0].0, "stage1");
    assert_eq!((closing[1].0, closing[1].1), ("stage2", done.stage2_psnr));
    assert!(done.stage2_psnr > 20.0, "{}", done.stage2_psnr);
    for f in [
        "avatar.safetensors",
        "report.json",
        "preview.png",
        "turntable.gif",
        "body.glb",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert_eq!(done.output, out);

    let cut = dir.path().join("cut");
    let cancel = Cancel::new();
    let e = fit_avatar(
        model,
        &request(&asset, &cut),
        &|e| {
            if matches!(e, Event::Train(p) if p.stage == "stage1") {
                cancel.cancel();
            }
        },
        &cancel,
    )
    .unwrap_err();
    assert!(e.is::<Cancelled>(), "{e:#}");
    assert!(!cut.exists(), "a cancelled fit left its folder");
    let leftovers: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".smalpets-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
