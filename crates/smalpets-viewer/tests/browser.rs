//! The viewer end to end in headless Chromium, driven by playwright-core (`e2e.mjs`):
//! the avatar renders mid-walk, a slider moves a leg, a motion plays, the one-file
//! export draws the same frame as the server's page, and the page's skinned means are
//! the Rust rig's. Needs node, playwright-core (`SMALPETS_PLAYWRIGHT` names its
//! `node_modules`) and Chromium (`SMALPETS_CHROMIUM`, default /usr/bin/chromium):
//! skipped without them on a bare clone, a failure where `.ci/run` installed them.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use image::{Rgb, RgbImage};
use smalpets_core::testdata::checkers_required;
use smalpets_rig::drive::Driver;
use smalpets_viewer::payload;

/// The playwright-core `node_modules` folder, node and Chromium, when all are here.
fn tools() -> Option<PathBuf> {
    let modules = std::env::var_os("SMALPETS_PLAYWRIGHT").map(PathBuf::from);
    let chromium = std::env::var_os("SMALPETS_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| "/usr/bin/chromium".into());
    let node = Command::new("node").arg("--version").output().is_ok();
    match modules {
        Some(m) if node && chromium.exists() && m.join("playwright-core").exists() => Some(m),
        _ => {
            assert!(
                !checkers_required(),
                "the browser test needs node, playwright-core (SMALPETS_PLAYWRIGHT) and Chromium (SMALPETS_REQUIRE_CHECKERS=1)"
            );
            println!("skipped: node, playwright-core (SMALPETS_PLAYWRIGHT) or Chromium is missing");
            None
        }
    }
}

fn png(dir: &Path, name: &str) -> RgbImage {
    image::open(dir.join(name)).unwrap().to_rgb8()
}

/// The drawing area: left of the control panel, above the status line.
const AREA: (u32, u32) = (940, 660);

/// Pixels of the drawing area that differ by more than `tol` in some channel.
fn changed(a: &RgbImage, b: &RgbImage, tol: u8) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for y in 0..AREA.1 {
        for x in 0..AREA.0 {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            if p.0.iter().zip(q.0).any(|(u, v)| u.abs_diff(v) > tol) {
                out.push((x, y));
            }
        }
    }
    out
}

#[test]
fn the_viewer_draws_poses_and_plays_the_avatar_in_chromium() {
    let Some(modules) = tools() else { return };
    let (server, avatar) = common::serve(20_000);
    let (model, _) = common::dog(1);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let bytes = payload::build(model, &avatar, &smalpets_rig::motion::library(), "dog").unwrap();
    let html = out.join("dog.html");
    std::fs::write(&html, smalpets_viewer::page::standalone(&bytes, "dog")).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/e2e.mjs");
    let run = Command::new("node")
        .arg(&script)
        .arg(&modules)
        .arg(format!("http://{}", server.addr()))
        .arg(&html)
        .arg(out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "e2e.mjs failed: {}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    // SMALPETS_KEEP_SCREENSHOTS=DIR keeps the pictures to look at.
    if let Some(keep) = std::env::var_os("SMALPETS_KEEP_SCREENSHOTS") {
        for f in [
            "mid_walk.png",
            "slider.png",
            "play_a.png",
            "play_b.png",
            "export.png",
        ] {
            std::fs::copy(out.join(f), Path::new(&keep).join(f)).unwrap();
        }
    }
    let errors = std::fs::read_to_string(out.join("errors.json")).unwrap();
    assert_eq!(errors, "[]", "the page threw");

    // The avatar is there: in the middle, pixels that are not the background, and of the
    // dog's tan-to-brown (red above blue).
    let mid = png(out, "mid_walk.png");
    let bg = *mid.get_pixel(5, 5);
    let body: Vec<&Rgb<u8>> = (180..540)
        .flat_map(|y| (200..740).map(move |x| (x, y)))
        .map(|(x, y)| mid.get_pixel(x, y))
        .filter(|p| p.0.iter().zip(bg.0).any(|(u, v)| u.abs_diff(v) > 30))
        .collect();
    println!("avatar pixels in the middle: {}", body.len());
    assert!(
        body.len() > 5_000,
        "the middle is blank ({} pixels)",
        body.len()
    );
    let warm = body
        .iter()
        .filter(|p| p.0[0] as i32 > p.0[2] as i32 + 20)
        .count();
    assert!(warm * 2 > body.len(), "the avatar is not dog-coloured");

    // The slider moved something, and only part of the picture.
    let moved = changed(&mid, &png(out, "slider.png"), 40);
    println!("pixels the leg slider changed: {}", moved.len());
    assert!(moved.len() > 300, "the slider moved nothing");
    assert!(
        moved.len() < body.len(),
        "the slider changed the whole avatar"
    );

    // The motion plays.
    let play = changed(&png(out, "play_a.png"), &png(out, "play_b.png"), 40);
    println!(
        "pixels changed between two moments of the walk: {}",
        play.len()
    );
    assert!(play.len() > 300, "the motion did not move");

    // The export draws the server's frame.
    let same = changed(&mid, &png(out, "export.png"), 2);
    assert!(
        same.len() < 50,
        "the export differs from the page at {} pixels",
        same.len()
    );

    // The page's skinned means are the rig's (frame 15 of the walk at t = 0.5 s).
    let probe: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("probe.json")).unwrap()).unwrap();
    let walk = smalpets_rig::motion::named("walk").unwrap();
    let frames = walk.frames_on(model, &avatar, payload::FPS, None).unwrap();
    let mut driver = Driver::new(model, &avatar).unwrap();
    let want = driver.pose(&frames[15]).unwrap();
    let length = payload_body_length(&bytes);
    let mut worst = 0.0f32;
    for m in probe["means"].as_array().unwrap() {
        let g = m[0].as_u64().unwrap() as usize;
        for c in 0..3 {
            let got = m[c + 1].as_f64().unwrap() as f32;
            worst = worst.max((got - want.means[3 * g + c]).abs() / length);
        }
    }
    println!("worst skinned-mean difference, browser vs Rust: {worst:.2e} body lengths");
    assert!(
        worst < 1e-4,
        "the browser's skinning is off by {worst:.2e} body lengths"
    );
    let bench: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    println!("frame timing at 1280x720 (20k Gaussians): {bench}");
}

/// The body length the page scales by, read from the payload's header.
fn payload_body_length(bytes: &[u8]) -> f32 {
    let len = u32::from_le_bytes(bytes[4..8].try_into().unwrap()) as usize;
    let h: serde_json::Value = serde_json::from_slice(&bytes[8..8 + len]).unwrap();
    h["body_length"].as_f64().unwrap() as f32
}
