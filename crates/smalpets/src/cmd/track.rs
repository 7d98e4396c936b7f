//! `smalpets track AVATAR --frames DIR | --video FILE [--masks DIR] -o OUT/`: motion
//! capture of a pet from a video (the paper's Step 2–3 without FramePack and ActionMesh).
//! The avatar's body, shape kept, is fitted to each frame's outline: the first frame by
//! the full pose search of `repose --target`, each later one from the frame before
//! (`silhouette_fit::follow_pose`, held near it), then the whole track is smoothed over
//! time and each smoothed pose settled on its frame's outline by a short fit from it
//! ([`SETTLE_ITERS`]). Writes `motion.toml` (a pose sequence, relative to the avatar's
//! fitted pose, so it plays on any avatar), `overlay.gif` (each frame with the reposed
//! avatar over it and the frame's outline in red) and `report.json` (per-frame
//! silhouette IoU of the avatar's Gaussians against the frame's mask, after smoothing
//! and settling).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, bail};
use glam::{Quat, Vec3};
use image::RgbaImage;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use smalpets_core::atomic::{StagedDir, write_atomic};
use smalpets_photo::camera::photo_camera;
use smalpets_photo::overlay::fit_overlay;
use smalpets_photo::segment::foreground;
use smalpets_photo::silhouette_fit::{FitSchedule, fit_pose, follow_pose};
use smalpets_rig::avatar::Avatar;
use smalpets_smal::{BodyModel, BodyParams};

use super::animate::{check_rate, open_avatar};
use super::body_model::SmalArg;
use super::repose::reposed_at;
use smalpets_models::detect::Detector;
use smalpets_pipeline::photo::{mask_of, read_image, saliency_nets};
use smalpets_pipeline::sink::encode_gif;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// A folder of video frames (PNG/JPEG, in name order); files whose names start with
    /// `mask` are masks, not frames.
    #[arg(
        long,
        value_name = "DIR",
        required_unless_present = "video",
        conflicts_with = "video"
    )]
    pub frames: Option<PathBuf>,
    /// A video file, split into frames at --fps with ffmpeg (which must be installed).
    #[arg(long, value_name = "FILE")]
    pub video: Option<PathBuf>,
    /// A folder of the frames' masks (grey ≥ 128 = animal), one per frame in name order
    /// (names starting with `mask`; the frames' own folder may hold them). Without,
    /// each frame is segmented as `fit --image` segments.
    #[arg(long, value_name = "DIR")]
    pub masks: Option<PathBuf>,
    /// Output folder (must not exist, or be empty).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Frames per second of the video (the motion's rate, and the rate a --video is split at).
    #[arg(long, default_value_t = 24.0, value_name = "F")]
    pub fps: f32,
    /// Longest side of `overlay.gif`'s frames, pixels.
    #[arg(long, default_value_t = 320, value_name = "PX")]
    pub size: u32,
    #[command(flatten)]
    pub smal: SmalArg,
}

/// Weights of the smoothing pass over a frame and its neighbours (a frame's fit jitters
/// by a few degrees where its outline leaves the pose open).
const SMOOTH: [f32; 5] = [1.0, 2.0, 3.0, 2.0, 1.0];
/// Steps of the pass that settles each smoothed pose on its frame's outline: the
/// smoothing averages away what the outline shows as well as the jitter it leaves open
/// (a trotting leg's swing over five frames), and a short fit from the smoothed pose,
/// held near it, takes back what the outline shows and keeps the smoothing elsewhere.
const SETTLE_ITERS: usize = 60;

pub fn run(a: Args) -> anyhow::Result<()> {
    check_rate(a.fps, None)?;
    if !(32..=2048).contains(&a.size) {
        bail!("--size {} is out of range (32 to 2048 pixels)", a.size);
    }
    let (avatar, model) = open_avatar(&a.avatar, &a.smal)?;
    let staged = StagedDir::new(&a.output)?;
    let split;
    let dir = match (&a.frames, &a.video) {
        (Some(d), _) => d.clone(),
        (None, Some(v)) => {
            split = tempfile::tempdir().context("cannot make a folder for the video's frames")?;
            split_video(v, a.fps, split.path())?;
            split.path().to_path_buf()
        }
        (None, None) => bail!("give --frames DIR or --video FILE"),
    };
    let frames = images(&dir, false)?;
    if frames.is_empty() {
        bail!("{}: the folder holds no PNG or JPEG frames", dir.display());
    }
    let masks = match &a.masks {
        Some(m) => {
            let masks = images(m, true)?;
            if masks.len() != frames.len() {
                bail!(
                    "{}: {} masks for {} frames; give one mask per frame",
                    m.display(),
                    masks.len(),
                    frames.len()
                );
            }
            Some(masks)
        }
        None => None,
    };
    let (nets, detector) = if masks.is_none() {
        (saliency_nets(None)?, Detector::installed()?)
    } else {
        (Vec::new(), None)
    };
    let start = Instant::now();
    let bar = ProgressBar::new(frames.len() as u64).with_style(
        ProgressStyle::with_template("{prefix:>8} [{bar:30}] {pos}/{len} frames (ETA {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix("track");
    let schedule = FitSchedule::default();
    let mut seen = Vec::with_capacity(frames.len());
    let mut fits: Vec<BodyParams> = Vec::with_capacity(frames.len());
    for (i, f) in frames.iter().enumerate() {
        let photo = read_image(f, "frame")?.to_rgba8();
        let given = match &masks {
            Some(m) => Some(mask_of(read_image(&m[i], "mask")?)),
            None => None,
        };
        let fg = foreground(&photo, given.as_ref(), None, &nets, detector.as_ref(), f)?;
        let camera = photo_camera(photo.width(), photo.height());
        let fit = match fits.last() {
            None => fit_pose(&model, &camera, &fg.mask, &photo, &avatar, &schedule)?,
            Some(prev) => follow_pose(&model, &camera, &fg.mask, &avatar, prev, &schedule)?,
        };
        fits.push(fit.params);
        seen.push((photo, fg.mask));
        bar.inc(1);
    }
    bar.set_prefix("settle");
    bar.set_position(0);
    let settle = FitSchedule {
        fine_iters: SETTLE_ITERS,
        offset_iters: 0,
        ..schedule
    };
    let smooth = smoothed(&fits)
        .iter()
        .zip(&seen)
        .map(|(p, (photo, mask))| {
            let camera = photo_camera(photo.width(), photo.height());
            let fit = follow_pose(&model, &camera, mask, &avatar, p, &settle)?;
            bar.inc(1);
            Ok(fit.params)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    bar.finish_and_clear();
    let fit_s = start.elapsed().as_secs_f64();
    let mut ious = Vec::with_capacity(frames.len());
    let mut overlay = Vec::with_capacity(frames.len());
    for ((photo, mask), params) in seen.iter().zip(&smooth) {
        let camera = photo_camera(photo.width(), photo.height());
        let (iou, img) = reposed_at(&model, &avatar, params, &camera, mask)?;
        ious.push(iou);
        overlay.push(shrunk(&fit_overlay(photo, mask, &img), a.size));
    }
    let root = staged.path();
    write_atomic(root.join("overlay.gif"), &encode_gif(&overlay, a.fps)?)?;
    write_atomic(
        root.join("motion.toml"),
        sequence_toml(&model, &avatar, &smooth, a.fps, &dir).as_bytes(),
    )?;
    let mean = ious.iter().sum::<f32>() / ious.len() as f32;
    let report = json!({
        "avatar": a.avatar.display().to_string(),
        "frames": dir.display().to_string(),
        "masks": a.masks.as_ref().map(|m| m.display().to_string()),
        "fps": a.fps,
        "frame_iou": ious,
        "mean_iou": mean,
        "frame_files": frames.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
        "times_s": { "fit": fit_s, "total": start.elapsed().as_secs_f64() },
    });
    write_atomic(
        root.join("report.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    let out = staged.commit()?;
    println!(
        "wrote {} (motion.toml, overlay.gif, report.json): {} frames, mean silhouette IoU {mean:.3}, {:.1} s",
        out.display(),
        frames.len(),
        start.elapsed().as_secs_f32()
    );
    Ok(())
}

/// The PNG and JPEG files of `dir` in name order: the masks (names starting with
/// `mask`) or the frames (the others).
fn images(dir: &Path, masks: bool) -> anyhow::Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the folder", dir.display()))?;
    let mut out: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().to_ascii_lowercase())
                .unwrap_or_default();
            let picture = [".png", ".jpg", ".jpeg"].iter().any(|e| name.ends_with(e));
            picture && name.starts_with("mask") == masks
        })
        .collect();
    out.sort();
    Ok(out)
}

/// Splits `video` into PNG frames at `fps` in `dir` with ffmpeg.
fn split_video(video: &Path, fps: f32, dir: &Path) -> anyhow::Result<()> {
    if !video.is_file() {
        bail!("{}: no such video file", video.display());
    }
    let status = Command::new("ffmpeg")
        .args(["-loglevel", "error", "-i"])
        .arg(video)
        .args(["-vf", &format!("fps={fps}")])
        .arg(dir.join("frame_%05d.png"))
        .status();
    match status {
        Ok(s) if s.success() => Ok(()),
        Ok(_) => bail!("{}: ffmpeg could not read the video", video.display()),
        Err(_) => bail!(
            "{}: reading a video needs ffmpeg on PATH, which was not found; install ffmpeg or give --frames DIR",
            video.display()
        ),
    }
}

/// The track smoothed over time: each frame's joint rotations, orientation and place the
/// weighted mean ([`SMOOTH`]) of its neighbours' (quaternions on its hemisphere).
fn smoothed(fits: &[BodyParams]) -> Vec<BodyParams> {
    let n = fits.len();
    let half = SMOOTH.len() as isize / 2;
    let q = |v: &[f32]| Quat::from_scaled_axis(Vec3::from_slice(v));
    (0..n)
        .map(|i| {
            let mut p = fits[i].clone();
            let near: Vec<(usize, f32)> = (-half..=half)
                .filter_map(|d| {
                    let k = i as isize + d;
                    (0..n as isize)
                        .contains(&k)
                        .then(|| (k as usize, SMOOTH[(d + half) as usize]))
                })
                .collect();
            let total: f32 = near.iter().map(|(_, w)| w).sum();
            let mean_rot = |get: &dyn Fn(&BodyParams) -> Quat| -> Quat {
                let centre = get(&fits[i]);
                let sum = near.iter().fold(glam::Vec4::ZERO, |acc, &(k, w)| {
                    let r = get(&fits[k]);
                    let r = if r.dot(centre) < 0.0 { -r } else { r };
                    acc + glam::Vec4::from(r) * w
                });
                Quat::from_vec4(sum).normalize()
            };
            for j in 0..p.pose.len() / 3 {
                let r = mean_rot(&|b: &BodyParams| q(&b.pose[3 * j..3 * j + 3]));
                p.pose[3 * j..3 * j + 3].copy_from_slice(&r.to_scaled_axis().to_array());
            }
            p.global_orient = mean_rot(&|b: &BodyParams| q(&b.global_orient))
                .to_scaled_axis()
                .to_array();
            let t = near.iter().fold(Vec3::ZERO, |acc, &(k, w)| {
                acc + Vec3::from(fits[k].transl) * w
            }) / total;
            p.transl = t.to_array();
            p
        })
        .collect()
}

/// `motion.toml`: the track as a pose sequence on top of the avatar's fitted pose. Each
/// joint's rotation relative to the avatar's; the root's, the body's turn since the first
/// frame (in its own frame); the root offset, its travel since the first frame in its own
/// frame and the avatar's units.
fn sequence_toml(
    model: &BodyModel,
    avatar: &Avatar,
    track: &[BodyParams],
    fps: f32,
    dir: &Path,
) -> String {
    let first = Quat::from_scaled_axis(Vec3::from(track[0].global_orient));
    let origin = Vec3::from(track[0].transl);
    let num = |v: f32| format!("{v:.5}");
    let rows: Vec<String> = track
        .iter()
        .map(|p| {
            let mut d = smalpets_rig::pose::deltas(&avatar.params, p);
            let turn = first.inverse() * Quat::from_scaled_axis(Vec3::from(p.global_orient));
            d[0] = (turn * d[0]).normalize();
            let v: Vec<String> = d
                .iter()
                .take(model.num_joints())
                .flat_map(|q| q.to_scaled_axis().to_array())
                .map(num)
                .collect();
            format!("  [{}]", v.join(", "))
        })
        .collect();
    let travel: Vec<String> = track
        .iter()
        .map(|p| {
            let t = first.inverse() * (Vec3::from(p.transl) - origin) / avatar.params.scale;
            format!("  [{}, {}, {}]", num(t.x), num(t.y), num(t.z))
        })
        .collect();
    let description = serde_json::to_string(&format!(
        "tracked from {} ({} frames)",
        dir.display(),
        track.len()
    ))
    .expect("a string serialises");
    format!(
        "# written by smalpets track\ndescription = {description}\n\n[sequence]\nfps = {fps}\nloop = false\nposes = [\n{}\n]\ntransl = [\n{}\n]\n",
        rows.join(",\n"),
        travel.join(",\n")
    )
}

/// `img` scaled down so its longer side is at most `size`.
fn shrunk(img: &RgbaImage, size: u32) -> RgbaImage {
    let (w, h) = img.dimensions();
    if w.max(h) <= size {
        return img.clone();
    }
    let (nw, nh) = smalpets_core::camera::scaled_to_long_side(w, h, size);
    image::imageops::resize(img, nw, nh, image::imageops::FilterType::Triangle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_photo::silhouette_fit::hypotheses::{axis_angle, orientation};
    use smalpets_raster::{Rasterizer, RenderOptions};
    use smalpets_rig::drive::{Driver, surface_avatar};
    use smalpets_rig::motion::{MotionKind, Posture};
    use smalpets_smal::{LEGS, Lbs};

    /// The built-in dog as an avatar, saved in `dir`.
    fn dog(dir: &Path) -> (Avatar, PathBuf) {
        let m = smalpets_smal::quadruped::builtin();
        let av = surface_avatar(m, &BodyParams::zeros(m), 4000, 6).unwrap();
        let path = dir.join("dog.safetensors");
        av.save(&path).unwrap();
        (av, path)
    }

    /// `poses` of `av` rendered at `heading` (degrees, 0 = side-on) as cut-outs (their
    /// alpha is the mask) into `dir/frames`.
    fn render_frames(dir: &Path, av: &Avatar, poses: &[BodyParams], heading: f32) -> PathBuf {
        let m = smalpets_smal::quadruped::builtin();
        let place = axis_angle(orientation(heading));
        let frames = dir.join("frames");
        std::fs::create_dir(&frames).unwrap();
        let (w, h) = (160, 120);
        let camera = photo_camera(w, h);
        let mut driver = Driver::new(m, av).unwrap();
        let mut raster = Rasterizer::default();
        for (i, p) in poses.iter().enumerate() {
            let at = BodyParams {
                global_orient: place,
                transl: [0.0, 0.05, 2.6],
                ..p.clone()
            };
            let g = driver.pose(&at).unwrap();
            let out = raster
                .render(g, &camera, &RenderOptions::default())
                .unwrap();
            let img = RgbaImage::from_fn(w, h, |x, y| {
                let k = (y * w + x) as usize;
                let a = out.alpha[k];
                let c =
                    |c: usize| ((out.rgb[3 * k + c] / a.max(1e-3)).clamp(0.0, 1.0) * 255.0) as u8;
                image::Rgba([c(0), c(1), c(2), if a >= 0.5 { 255 } else { 0 }])
            });
            img.save(frames.join(format!("frame_{i:02}.png"))).unwrap();
        }
        frames
    }

    fn track(avatar: &Path, frames: PathBuf, out: &Path, fps: f32) -> Vec<f64> {
        run(Args {
            avatar: avatar.to_path_buf(),
            frames: Some(frames),
            video: None,
            masks: None,
            output: out.to_path_buf(),
            fps,
            size: 64,
            smal: SmalArg::default(),
        })
        .unwrap();
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        report["frame_iou"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    }

    #[test]
    fn a_rendered_walk_is_tracked_and_its_motion_plays() {
        let dir = tempfile::tempdir().unwrap();
        let m = smalpets_smal::quadruped::builtin();
        let (av, avatar) = dog(dir.path());
        // Four frames of the library walk, side-on.
        let walk = smalpets_rig::motion::named("walk").unwrap();
        let poses = walk.frames_on(m, &av, 8.0, Some(4)).unwrap();
        let frames = render_frames(dir.path(), &av, &poses, 0.0);
        let out = dir.path().join("out");
        let ious = track(&avatar, frames, &out, 8.0);
        assert_eq!(ious.len(), 4);
        for (i, iou) in ious.iter().enumerate() {
            assert!(*iou >= 0.85, "frame {i}: IoU {iou:.3}");
        }
        assert!(out.join("overlay.gif").is_file());
        // The tracked motion plays on the avatar, one pose per frame.
        let motion =
            smalpets_rig::motion::resolve(out.join("motion.toml").to_str().unwrap()).unwrap();
        assert_eq!(motion.frames_on(m, &av, 8.0, None).unwrap().len(), 4);
    }

    /// Per frame, each leg of [`LEGS`]'s swing: the angle (radians, forward positive)
    /// of its paw about its hip or shoulder, in the frame of the body's root.
    fn swings(m: &BodyModel, frames: &[BodyParams]) -> Vec<[f32; 4]> {
        let mut lbs = Lbs::new();
        let index = |n: &str| m.joint_index(n).unwrap();
        frames
            .iter()
            .map(|f| {
                let posed = lbs.forward(m, f).unwrap();
                let at = |j: usize| Vec3::from_slice(&posed.joints[3 * j..3 * j + 3]);
                let root = Quat::from_scaled_axis(Vec3::from(f.global_orient))
                    * Quat::from_scaled_axis(Vec3::from_slice(&f.pose[0..3]));
                let (fwd, up) = (root * Vec3::X, root * Vec3::Z);
                let mut out = [0.0; 4];
                for (o, leg) in out.iter_mut().zip(&LEGS) {
                    let d = at(index(leg.joints[3])) - at(index(leg.joints[0]));
                    *o = d.dot(fwd).atan2(-d.dot(up));
                }
                out
            })
            .collect()
    }

    /// The period (seconds, searched over 0.6–1.6) that one sinusoid per leg explains
    /// best, and each leg's phase at it (cycles, as a gait file's phases: when the leg
    /// swings forward through vertical), relative to the first leg's.
    fn gait_of(swings: &[[f32; 4]], fps: f32) -> (f32, [f32; 4]) {
        // Least squares fit of a + b cos + c sin: 3×3 normal equations per leg.
        let fit = |period: f32, leg: usize| -> (f32, f32, f32) {
            let w = std::f32::consts::TAU / period;
            let rows: Vec<([f32; 3], f32)> = swings
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    let t = i as f32 / fps;
                    ([1.0, (w * t).cos(), (w * t).sin()], s[leg])
                })
                .collect();
            let mut ata = glam::Mat3::ZERO;
            let mut atb = Vec3::ZERO;
            for (r, y) in &rows {
                let r = Vec3::from(*r);
                ata += glam::Mat3::from_cols(r * r.x, r * r.y, r * r.z);
                atb += r * *y;
            }
            let x = ata.inverse() * atb;
            let residual: f32 = rows
                .iter()
                .map(|(r, y)| (Vec3::from(*r).dot(x) - y).powi(2))
                .sum();
            (residual, x.y, x.z)
        };
        let period = (60..=160)
            .map(|k| k as f32 / 100.0)
            .min_by(|a, b| {
                let cost = |p: f32| (0..4).map(|l| fit(p, l).0).sum::<f32>();
                cost(*a).total_cmp(&cost(*b))
            })
            .unwrap();
        // b cos + c sin = A sin(wt + φ): forward through vertical (rising) at wt = −φ.
        let phase = |l: usize| {
            let (_, b, c) = fit(period, l);
            (-b.atan2(c) / std::f32::consts::TAU).rem_euclid(1.0)
        };
        let first = phase(0);
        let mut out = [0.0; 4];
        for (l, o) in out.iter_mut().enumerate() {
            *o = (phase(l) - first).rem_euclid(1.0);
        }
        (period, out)
    }

    /// Distance between two phases on the cycle.
    fn apart(a: f32, b: f32) -> f32 {
        let d = (a - b).rem_euclid(1.0);
        d.min(1.0 - d)
    }

    #[test]
    fn a_tracked_walk_recovers_its_gait_period_and_leg_phases() {
        let dir = tempfile::tempdir().unwrap();
        let m = smalpets_smal::quadruped::builtin();
        let (av, avatar) = dog(dir.path());
        let walk = smalpets_rig::motion::named("walk").unwrap();
        let MotionKind::Gait(gait) = walk.kind else {
            panic!("the library walk is a gait")
        };
        let keyed = [
            gait.phase.left_hind,
            gait.phase.left_front,
            gait.phase.right_hind,
            gait.phase.right_front,
        ];
        // A cycle and a half, seen three-quarter from above (near and far legs apart).
        let fps = 12.0;
        let n = (1.5 * gait.cycle * fps).round() as usize;
        let poses = walk.frames_on(m, &av, fps, Some(n)).unwrap();
        let frames = render_frames(dir.path(), &av, &poses, 35.0);
        let out = dir.path().join("out");
        let ious = track(&avatar, frames, &out, fps);
        let tracked =
            smalpets_rig::motion::resolve(out.join("motion.toml").to_str().unwrap()).unwrap();
        let tracked = tracked.frames(m, &av.params, &Posture::stand(m), fps);
        assert_eq!(tracked.len(), n);
        let (truth_period, truth) = gait_of(&swings(m, &poses), fps);
        let (period, phases) = gait_of(&swings(m, &tracked), fps);
        eprintln!(
            "IoU {ious:.3?}; period {period:.2} s (rendered {truth_period:.2}, keyed {}); phases {phases:.2?} (rendered {truth:.2?}, keyed {keyed:?})",
            gait.cycle
        );
        // The estimator reads the rendered walk as keyed, ...
        assert!((truth_period - gait.cycle).abs() <= 0.05 * gait.cycle);
        for l in 0..4 {
            assert!(apart(truth[l], keyed[l] - keyed[0]) <= 0.08, "leg {l}");
        }
        // ... and the track as the rendered walk.
        assert!(
            (period - gait.cycle).abs() <= 0.1 * gait.cycle,
            "tracked period {period:.2} s, keyed {} s",
            gait.cycle
        );
        for l in 0..4 {
            assert!(
                apart(phases[l], keyed[l] - keyed[0]) <= 0.1,
                "{}: tracked phase {:.2}, keyed {:.2}",
                LEGS[l].joints[0],
                phases[l],
                (keyed[l] - keyed[0]).rem_euclid(1.0)
            );
        }
    }
}
