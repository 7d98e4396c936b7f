//! `smalpets bench animate`: the per-frame cost of playing an avatar (issue 6, item 8):
//! LBS of the built-in quadruped, the posed face frames, face-based skinning of every
//! Gaussian (K = 10 faces each) and the forward render of one frame.
//!
//! The avatar is synthetic so the number needs no fitted file: N Gaussians scattered on
//! the faces of the rest mesh (just outside the surface, ~1 cm across), baked with
//! [`FaceSkinning::bake`]. Each frame swings the four legs by a different angle, so
//! every frame really re-poses the mesh and moves every Gaussian.

use super::{cpu_ms, median_ms};
use glam::Vec3;
use smalpets_core::camera::{Camera, Intrinsics};
use smalpets_core::rng::{self, Rng};
use smalpets_raster::{Rasterizer, RenderOptions};
use smalpets_rig::skinning::{DEFAULT_K, FaceFrames, FaceSkinning};
use smalpets_smal::{BodyModel, BodyParams, Lbs, quadruped};
use smalpets_splat::Gaussians;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct AnimateArgs {
    /// Gaussians on the avatar.
    #[arg(long, default_value_t = 50_000)]
    n: usize,
    /// Image side in pixels.
    #[arg(long, default_value_t = 256)]
    size: u32,
    /// Timed frames (the median of each part is reported).
    #[arg(long, default_value_t = 60)]
    frames: usize,
    /// Untimed frames first.
    #[arg(long, default_value_t = 5)]
    warmup: usize,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// The legs the benchmark swings, and the phase of each (a trot: diagonal pairs).
const LEGS: [(&str, f32); 4] = [
    ("LLeg1", 0.0),
    ("RLegBack1", 0.0),
    ("RLeg1", std::f32::consts::PI),
    ("LLegBack1", std::f32::consts::PI),
];

/// `n` Gaussians on random points of the faces of `verts`, pushed 3 mm outwards.
fn avatar(verts: &[f32], faces: &[[u32; 3]], n: usize) -> Gaussians {
    let mut r = rng::seeded(6);
    let v = |i: u32| Vec3::from_slice(&verts[3 * i as usize..3 * i as usize + 3]);
    let mut g = Gaussians::new(0);
    for _ in 0..n {
        let f = faces[r.random_range(0..faces.len())];
        let (a, b, c) = (v(f[0]), v(f[1]), v(f[2]));
        let (mut s, mut t) = (r.random::<f32>(), r.random::<f32>());
        if s + t > 1.0 {
            (s, t) = (1.0 - s, 1.0 - t);
        }
        let normal = (b - a).cross(c - a).normalize_or_zero();
        let p = a + s * (b - a) + t * (c - a) + 0.003 * normal;
        let q: [f32; 4] = std::array::from_fn(|_| rng::normal(&mut r));
        let norm = q.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
        let rgb: [f32; 3] = std::array::from_fn(|_| r.random_range(-1.0..1.0));
        g.push(
            p.to_array(),
            std::array::from_fn(|_| (0.004 * r.random_range(0.7..1.4f32)).ln()),
            q.map(|x| x / norm),
            r.random_range(0.0..3.0),
            &rgb,
        );
    }
    g
}

/// A side view of the whole rest mesh (SMAL frame: x forward, z up).
fn side_camera(verts: &[f32], size: u32) -> Camera {
    let (lo, hi) = verts.chunks(3).map(Vec3::from_slice).fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    );
    let centre = 0.5 * (lo + hi);
    let extent = (hi - lo).max_element();
    let fov = 0.8f32;
    let dist = 0.55 * extent / (0.5 * fov).tan();
    Camera::look_at(
        Intrinsics::from_fov_y(fov, size, size),
        centre + Vec3::new(0.2 * dist, -dist, 0.3 * dist),
        centre,
        Vec3::Z,
    )
}

/// Sets the leg swing of frame `f`.
fn pose_frame(model: &BodyModel, params: &mut BodyParams, f: usize) {
    let phase = f as f32 * std::f32::consts::TAU / 24.0;
    for (name, offset) in LEGS {
        if let Some(j) = model.joint_index(name) {
            // Swing about the side axis (y) of the SMAL frame.
            params.pose[3 * j + 1] = 0.5 * (phase + offset).sin();
        }
    }
}

pub fn run(a: AnimateArgs) -> anyhow::Result<()> {
    if a.n == 0 || a.frames == 0 || a.size == 0 {
        anyhow::bail!("--n, --frames and --size must all be at least 1");
    }
    let model = quadruped::builtin();
    let faces = &model.faces;
    let mut params = BodyParams::zeros(model);
    let mut lbs = Lbs::new();
    let rest = lbs.forward(model, &params)?.verts.clone();
    let cam = side_camera(&rest, a.size);
    let cloud = avatar(&rest, faces, a.n);
    let t_bake = Instant::now();
    let skin = FaceSkinning::bake(&rest, faces, &cloud, DEFAULT_K);
    let bake_ms = t_bake.elapsed().as_secs_f64() * 1e3;

    let opts = RenderOptions::default();
    let mut frames = FaceFrames::default();
    let mut posed = Gaussians::new(0);
    let mut raster = Rasterizer::default();
    let mut frame = 0;
    let (mut skin_ms, mut render_ms) = (Vec::new(), Vec::new());
    let (mut skin_cpu, mut render_cpu) = (0.0, 0.0);
    let total_ms = median_ms(a.warmup, a.frames, || {
        frame += 1;
        let (t0, c0) = (Instant::now(), cpu_ms());
        pose_frame(model, &mut params, frame);
        let verts = &lbs.forward(model, &params).expect("valid pose").verts;
        frames.update(verts, faces);
        skin.deform(&cloud, &frames, &mut posed);
        let (t1, c1) = (Instant::now(), cpu_ms());
        raster.render(&posed, &cam, &opts).expect("valid avatar");
        let (t2, c2) = (Instant::now(), cpu_ms());
        skin_ms.push((t1 - t0).as_secs_f64() * 1e3);
        render_ms.push((t2 - t1).as_secs_f64() * 1e3);
        skin_cpu += c1 - c0;
        render_cpu += c2 - c1;
    });
    // Mean CPU time of all threads per frame (warm-up included): on an idle machine
    // wall ≈ cpu / threads, so a larger wall time means the machine was busy.
    let per_frame = 1.0 / (a.warmup + a.frames) as f64;
    let (skin_cpu, render_cpu) = (skin_cpu * per_frame, render_cpu * per_frame);
    // The parts' medians over the timed frames (the warm-up ones come first).
    let median = |v: &[f64]| {
        let mut timed = v[a.warmup..].to_vec();
        timed.sort_by(f64::total_cmp);
        timed[timed.len() / 2]
    };
    let (skin_ms, render_ms) = (median(&skin_ms), median(&render_ms));
    let fps = 1e3 / total_ms;
    let covered = raster.output().alpha.iter().filter(|&&x| x > 0.5).count();
    if a.json {
        let row = serde_json::json!({
            "n": a.n,
            "k": skin.k,
            "size": a.size,
            "threads": rayon::current_num_threads(),
            "bake_ms": bake_ms,
            "skin_ms": skin_ms,
            "render_ms": render_ms,
            "total_ms": total_ms,
            "fps": fps,
            "skin_cpu_ms": skin_cpu,
            "render_cpu_ms": render_cpu,
        });
        println!("{row}");
    } else {
        let (n, k, size, frames, warmup) = (a.n, skin.k, a.size, a.frames, a.warmup);
        println!(
            "animate: {n} Gaussians on {} faces (K = {k}), {size}x{size} px ({covered} px covered), {} threads, median of {frames} frames (warm-up {warmup})",
            faces.len(),
            rayon::current_num_threads(),
        );
        println!(
            "{:>9} {:>9} {:>11} {:>9} {:>7} {:>12} {:>14}",
            "bake ms", "skin ms", "render ms", "total ms", "fps", "skin cpu ms", "render cpu ms"
        );
        println!(
            "{bake_ms:>9.0} {skin_ms:>9.2} {render_ms:>11.2} {total_ms:>9.2} {fps:>7.1} {skin_cpu:>12.2} {render_cpu:>14.2}"
        );
    }
    Ok(())
}
