//! `smalpets repose AVATAR --target PHOTO | --to PHRASE -o OUT/`: the paper's
//! image-driven animation (§4 "Image Driven Modifications") without its generative
//! models. A target photo's silhouette is fitted by the avatar's own body (its shape
//! kept, its pose, orientation and place free, from several headings and postures:
//! `silhouette_fit::fit_pose`); a phrase is read into a library motion or joint
//! rotations (`motion::phrase`). Either way the change becomes one motion, from the
//! avatar's pose to the target, and everything is written from it:
//!
//! - `pose.json`: the target's joint rotations relative to the avatar's fitted pose
//!   (`smalpets pose AVATAR --pose OUT/pose.json` draws it);
//! - `motion.toml`: the motion, playable by `animate --motion` on any avatar;
//! - `repose.gif`: the motion played on this avatar, its end held;
//! - `fit.png` (`--target` only): the target with the reposed avatar over it, the
//!   target's outline in red;
//! - `report.json`: what was understood or how well the target was matched
//!   (`target_iou`: the reposed avatar's silhouette against the target's mask).
//!
//! The body's orientation in the target camera stays out of the pose: `pose.json` holds
//! joint rotations only (the root joint's among them), as pose files do.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::bail;
use glam::{Quat, Vec3};
use image::{GrayImage, RgbaImage};
use serde_json::{Value, json};
use smalpets_core::atomic::{StagedDir, write_atomic};
use smalpets_photo::camera::photo_camera;
use smalpets_photo::overlay::{fit_overlay, mask_iou};
use smalpets_photo::segment::Rect;
use smalpets_photo::silhouette_fit::{FitSchedule, fit_pose};
use smalpets_raster::{Rasterizer, RenderOptions};
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::Driver;
use smalpets_rig::motion::phrase::{Reading, understand};
use smalpets_rig::motion::{LIBRARY, Motion};
use smalpets_smal::{BodyModel, BodyParams};

use super::animate::{check_rate, check_size, open_avatar};
use super::body_model::SmalArg;
use super::progress::Display;
use smalpets_pipeline::events::Cancel;
use smalpets_pipeline::generators::{Generators, expect_output};
use smalpets_pipeline::photo::segmented;
use smalpets_pipeline::picture::write_png;
use smalpets_pipeline::playback::{Frames, write_motion};
use smalpets_pipeline::stage::{CameraMode, Painter, still};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// A photo of an animal in the wanted pose (any animal of about the avatar's build:
    /// the avatar keeps its own shape). Segmented as `fit --image` does.
    #[arg(
        long,
        value_name = "PHOTO",
        required_unless_present = "to",
        conflicts_with = "to"
    )]
    pub target: Option<PathBuf>,
    /// The target's mask, of the photo's size (grey ≥ 128 = animal, or a cut-out's alpha).
    #[arg(long, requires = "target", value_name = "FILE")]
    pub mask: Option<PathBuf>,
    /// A rectangle x,y,w,h (pixels) around the animal in the target photo.
    #[arg(long, requires = "target", value_parser = parse_rect)]
    pub rect: Option<Rect>,
    /// The salient-object model for the target's automatic segmentation (default: the
    /// installed models together).
    #[arg(long, requires = "target", value_name = "FILE")]
    pub seg_model: Option<PathBuf>,
    /// What to do, in words: "sit", "give a paw", "lie down", "wag the tail", "look
    /// left", "raise the left front leg", "turn the head right a bit", "tail up and look
    /// up", "lift the right hind leg by 40 degrees", ...
    #[arg(long, value_name = "PHRASE")]
    pub to: Option<String>,
    /// With --to: get the target picture from your own image editor (Qwen-Image-Edit,
    /// ...): the generator of this name in the generators config (see `fit --generator`)
    /// gets a picture of the avatar as {input}, the phrase as {prompt} and writes
    /// {output} (a .png unless its `ext` says otherwise), which is then the --target.
    #[arg(long, requires = "to", value_name = "NAME")]
    pub generator: Option<String>,
    /// The generators config (TOML). Default: SMALPETS_CONFIG, else generators.toml in
    /// the user's config folder (~/.config/smalpets/).
    #[arg(long, requires = "generator", value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Output folder (must not exist, or be empty).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Seconds the move from the avatar's pose to the target takes in `motion.toml`.
    #[arg(long, default_value_t = 1.5, value_name = "S")]
    pub seconds: f32,
    /// Picture size of `repose.gif`, pixels (square).
    #[arg(long, default_value_t = 192, value_name = "PX")]
    pub size: u32,
    /// Frames per second of `repose.gif`.
    #[arg(long, default_value_t = 24.0, value_name = "F")]
    pub fps: f32,
    #[command(flatten)]
    pub smal: SmalArg,
}

fn parse_rect(s: &str) -> Result<Rect, String> {
    s.parse()
        .map_err(|e: smalpets_photo::PhotoError| e.to_string())
}

/// Seconds `repose.gif` holds the target pose at its end.
const HOLD_S: f32 = 0.75;
/// Rotations smaller than this (degrees) are left out of `pose.json` and `motion.toml`.
const LEAST_DEG: f32 = 0.1;

/// A motion's text and what it was made from.
struct Plan {
    /// `motion.toml`'s text.
    toml: String,
    /// The motion's name in `animate` and the report.
    name: String,
    report: Value,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    check_size(a.size)?;
    check_rate(a.fps, None)?;
    if !(a.seconds.is_finite() && (0.1..=60.0).contains(&a.seconds)) {
        bail!("--seconds {} is out of range (0.1 to 60)", a.seconds);
    }
    let (avatar, model) = open_avatar(&a.avatar, &a.smal)?;
    let staged = StagedDir::new(&a.output)?;
    let root = staged.path();
    let start = Instant::now();
    let plan = match (&a.target, &a.to, &a.generator) {
        (Some(photo), _, _) => to_photo(&a, photo, &model, &avatar, root)?,
        (None, Some(phrase), Some(name)) => {
            let scratch = tempfile::tempdir()
                .map_err(|e| anyhow::anyhow!("cannot make a folder for the editor: {e}"))?;
            let edited = edited_target(&a, name, phrase, &model, &avatar, scratch.path())?;
            let mut plan = to_photo(&a, &edited, &model, &avatar, root)?;
            let keep = root.join(edited.file_name().expect("a file name"));
            std::fs::copy(&edited, &keep)
                .map_err(|e| anyhow::anyhow!("cannot keep the edited target: {e}"))?;
            plan.report["generator"] = json!({ "name": name, "prompt": phrase });
            plan
        }
        (None, Some(phrase), None) => to_phrase(phrase, a.seconds)?,
        (None, None, _) => bail!("give --target PHOTO or --to PHRASE"),
    };
    let motion = Motion::from_toml(&plan.name, &plan.toml, Path::new("motion.toml"))?;
    let frames = motion.frames_on(&model, &avatar, a.fps, None)?;
    let peak = peak_frame(&frames, &avatar.params);
    let deltas = joint_deltas(&model, &avatar.params, &frames[peak]);
    write_atomic(root.join("motion.toml"), plan.toml.as_bytes())?;
    write_atomic(
        root.join("pose.json"),
        serde_json::to_string_pretty(&pose_json(&deltas))?.as_bytes(),
    )?;
    // The GIF holds the target at its end (a loop plays twice instead).
    let mut shown = frames.clone();
    if motion.looping() {
        shown.extend(frames.iter().cloned());
    } else {
        let hold = (HOLD_S * a.fps).round() as usize;
        let last = frames.last().expect("a motion has frames").clone();
        shown.extend(std::iter::repeat_n(last, hold));
    }
    let shown = Frames::Params(shown);
    let show = Display::new(false, false);
    write_motion(
        &model,
        &avatar,
        &shown,
        CameraMode::Auto,
        a.size,
        a.fps,
        &root.join("repose.gif"),
        &|e| show.event(e),
    )?;
    show.finish();
    let mut report = plan.report;
    report["avatar"] = json!(a.avatar.display().to_string());
    report["motion"] = json!({
        "name": plan.name,
        "seconds": motion.duration(),
        "looping": motion.looping(),
        "target_frame": peak,
    });
    report["pose_deg"] = pose_json(&deltas);
    report["seconds"] = json!(start.elapsed().as_secs_f64());
    write_atomic(
        root.join("report.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    let out = staged.commit()?;
    let what = report["understood"]
        .as_str()
        .map(String::from)
        .or_else(|| {
            report["target_iou"]
                .as_f64()
                .map(|iou| format!("target silhouette IoU {iou:.3}"))
        })
        .unwrap_or_default();
    println!(
        "wrote {} (pose.json, motion.toml, repose.gif, report.json{}): {what}",
        out.display(),
        if a.target.is_some() { ", fit.png" } else { "" }
    );
    Ok(())
}

/// The motion a phrase asks for: a library motion's own file, standing up, or a move
/// to the joint rotations it names.
fn to_phrase(phrase: &str, seconds: f32) -> anyhow::Result<Plan> {
    let u = understand(phrase)?;
    let (name, toml) = match &u.reading {
        Reading::Motion(name) => {
            let text = LIBRARY
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, t)| t.to_string())
                .expect("phrases name library motions");
            (name.to_string(), text)
        }
        Reading::Stand => (
            "stand_up".into(),
            clip_toml("stands up", seconds, None, true),
        ),
        Reading::Pose(spec) => {
            let entries: Vec<(String, Vec3)> = spec
                .entries
                .iter()
                .map(|(n, r)| (n.clone(), *r * 180.0 / std::f32::consts::PI))
                .collect();
            (
                "repose".into(),
                clip_toml(&u.how, seconds, Some(&entries), false),
            )
        }
    };
    Ok(Plan {
        toml,
        name,
        report: json!({ "to": phrase, "understood": u.how }),
    })
}

/// Size of the avatar's picture an image editor is given.
const EDIT_SIZE: u32 = 512;

/// The target picture the image editor `name` makes of the avatar for `phrase`: the
/// avatar drawn as fitted into `dir` (`avatar.png`), given to the editor with the phrase,
/// and what it wrote (`edited.png`), checked to be a readable image.
fn edited_target(
    a: &Args,
    name: &str,
    phrase: &str,
    model: &BodyModel,
    avatar: &Avatar,
    dir: &Path,
) -> anyhow::Result<PathBuf> {
    let editor = Generators::load(a.config.as_deref())?.get(name)?.clone();
    let source = dir.join("avatar.png");
    let cam = still(EDIT_SIZE, model, avatar, &avatar.rest_verts);
    write_png(
        &source,
        &Painter::of(avatar).paint(&avatar.gaussians, &cam)?,
    )?;
    let out = dir.join(format!("edited.{}", editor.ext.as_deref().unwrap_or("png")));
    let show = Display::new(false, false);
    editor.run(
        &[
            ("input", &source.to_string_lossy()),
            ("prompt", phrase),
            ("output", &out.to_string_lossy()),
        ],
        dir,
        &|e| show.event(e),
        &Cancel::new(),
    )?;
    expect_output(&editor, &out)?;
    Ok(out)
}

/// The avatar's body fitted to the target photo's silhouette; writes `fit.png` and
/// `mask.png`, returns the move to its pose.
fn to_photo(
    a: &Args,
    path: &Path,
    model: &BodyModel,
    avatar: &Avatar,
    root: &Path,
) -> anyhow::Result<Plan> {
    let t = Instant::now();
    let (photo, fg) = segmented(
        path,
        "target photo",
        a.mask.as_deref(),
        a.rect,
        a.seg_model.as_deref(),
    )?;
    let segment_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let camera = photo_camera(photo.width(), photo.height());
    let fit = fit_pose(
        model,
        &camera,
        &fg.mask,
        &photo,
        avatar,
        &FitSchedule::default(),
    )?;
    let fit_s = t.elapsed().as_secs_f64();
    let (iou, img) = reposed_at(model, avatar, &fit.params, &camera, &fg.mask)?;
    write_png(&root.join("fit.png"), &fit_overlay(&photo, &fg.mask, &img))?;
    write_png(
        &root.join("mask.png"),
        &image::DynamicImage::ImageLuma8(fg.mask.clone()).to_rgba8(),
    )?;
    let deltas = joint_deltas(model, &avatar.params, &fit.params);
    let entries: Vec<(String, Vec3)> = deltas
        .iter()
        .map(|(n, r)| (n.clone(), *r * 180.0 / std::f32::consts::PI))
        .collect();
    let stem = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let toml = clip_toml(
        &format!("moves to the pose of {stem}"),
        a.seconds,
        Some(&entries),
        false,
    );
    Ok(Plan {
        toml,
        name: "repose".into(),
        report: json!({
            "target": path.display().to_string(),
            "foreground": fg.method.label(),
            "target_iou": iou,
            "body_iou": fit.iou,
            "heading_deg": fit.heading_deg,
            "start_pose": fit.start_pose,
            "hypotheses": fit.hypotheses,
            "times_s": { "foreground": segment_s, "pose_fit": fit_s },
        }),
    })
}

/// The avatar's Gaussians posed by `params` (target camera space), rendered through
/// `camera`: their silhouette's IoU against `mask`, and the straight-alpha picture.
pub(crate) fn reposed_at(
    model: &BodyModel,
    avatar: &Avatar,
    params: &BodyParams,
    camera: &smalpets_core::camera::Camera,
    mask: &GrayImage,
) -> anyhow::Result<(f32, RgbaImage)> {
    let mut driver = Driver::new(model, avatar)?;
    let g = driver.pose(params)?;
    let mut raster = Rasterizer::default();
    let out = raster.render(g, camera, &RenderOptions::default())?;
    let iou = mask_iou(&out.alpha, mask);
    let (w, h) = (out.width, out.height);
    let img = RgbaImage::from_fn(w, h, |x, y| {
        let i = (y * w + x) as usize;
        let a = out.alpha[i];
        let c = |k: usize| ((out.rgb[3 * i + k] / a.max(1e-3)).clamp(0.0, 1.0) * 255.0) as u8;
        image::Rgba([c(0), c(1), c(2), (a.clamp(0.0, 1.0) * 255.0) as u8])
    });
    Ok((iou, img))
}

/// Per joint, by name, the rotation (axis-angle, radians) that takes `base`'s pose to
/// `to`'s, the joints that hardly move left out.
fn joint_deltas(model: &BodyModel, base: &BodyParams, to: &BodyParams) -> Vec<(String, Vec3)> {
    smalpets_rig::pose::deltas(base, to)
        .iter()
        .zip(&model.joint_names)
        .map(|(d, n)| (n.clone(), d.to_scaled_axis()))
        .filter(|(_, r)| r.length().to_degrees() >= LEAST_DEG)
        .collect()
}

/// The frame that stands for a motion's target pose: the one farthest from the avatar's
/// own pose (a sit's end, a paw given, a wag at its widest).
fn peak_frame(frames: &[BodyParams], base: &BodyParams) -> usize {
    let moved = |p: &BodyParams| -> f32 {
        p.pose
            .chunks_exact(3)
            .zip(base.pose.chunks_exact(3))
            .map(|(a, b)| {
                let qa = Quat::from_scaled_axis(Vec3::from_slice(a));
                let qb = Quat::from_scaled_axis(Vec3::from_slice(b));
                qa.angle_between(qb)
            })
            .sum()
    };
    (0..frames.len())
        .max_by(|&i, &j| moved(&frames[i]).total_cmp(&moved(&frames[j])))
        .unwrap_or(0)
}

/// `pose.json`: joint → axis-angle degrees.
fn pose_json(deltas: &[(String, Vec3)]) -> Value {
    let round = |v: f32| (v.to_degrees() * 100.0).round() / 100.0;
    Value::Object(
        deltas
            .iter()
            .map(|(n, r)| (n.clone(), json!([round(r.x), round(r.y), round(r.z)])))
            .collect(),
    )
}

/// A two-key clip from the avatar's pose to `pose` (joint or plain word → axis-angle
/// degrees), or, `from_stand`, to the standing body.
fn clip_toml(
    description: &str,
    seconds: f32,
    pose: Option<&[(String, Vec3)]>,
    from_stand: bool,
) -> String {
    let quoted = serde_json::to_string(description).expect("a string serialises");
    let mut s = format!(
        "# written by smalpets repose\ndescription = {quoted}\nduration = {seconds}\n\n[[key]]\ntime = 0.0\n\n[[key]]\ntime = {seconds}\nease = \"in_out\"\n"
    );
    if from_stand {
        s.push_str("from_stand = true\n");
    }
    if let Some(pose) = pose {
        let items: Vec<String> = pose
            .iter()
            .map(|(n, r)| format!("{n} = [{:.3}, {:.3}, {:.3}]", r.x, r.y, r.z))
            .collect();
        s.push_str(&format!("pose = {{ {} }}\n", items.join(", ")));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_rig::drive::surface_avatar;

    fn args(avatar: &Path, output: PathBuf) -> Args {
        Args {
            avatar: avatar.to_path_buf(),
            target: None,
            mask: None,
            rect: None,
            seg_model: None,
            to: None,
            generator: None,
            config: None,
            output,
            seconds: 0.5,
            size: 48,
            fps: 8.0,
            smal: SmalArg::default(),
        }
    }

    fn read_json(p: &Path) -> Value {
        serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
    }

    /// The degrees `pose.json` gives a joint (zero when it leaves the joint out).
    fn degrees(pose: &Value, joint: &str) -> Vec3 {
        pose.get(joint).map_or(Vec3::ZERO, |v| {
            let c: Vec<f32> = v
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect();
            Vec3::new(c[0], c[1], c[2])
        })
    }

    #[test]
    fn a_phrase_writes_a_pose_that_pose_draws_and_a_motion_that_animate_plays() {
        let dir = tempfile::tempdir().unwrap();
        let m = smalpets_smal::quadruped::builtin();
        let av = surface_avatar(m, &BodyParams::zeros(m), 800, 3).unwrap();
        let avatar = dir.path().join("dog.safetensors");
        av.save(&avatar).unwrap();

        let out = dir.path().join("leg");
        let mut a = args(&avatar, out.clone());
        a.to = Some("raise the left front leg and look left".into());
        run(a).unwrap();
        for f in ["pose.json", "motion.toml", "repose.gif", "report.json"] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        let pose = read_json(&out.join("pose.json"));
        let leg = degrees(&pose, "LLeg1");
        assert!((leg - Vec3::new(0.0, -70.0, 0.0)).length() < 0.1, "{leg}");
        let look = degrees(&pose, "Head") + degrees(&pose, "Neck");
        assert!((look.z - 35.0).abs() < 0.1, "{look}");
        // pose.json is a pose file: applied on the avatar it gives the motion's end.
        let spec = smalpets_rig::pose::parse_pose(m, Some(&out.join("pose.json")), &[]).unwrap();
        let posed = smalpets_rig::pose::apply(&av.params, &spec.resolve(m));
        let motion =
            smalpets_rig::motion::resolve(out.join("motion.toml").to_str().unwrap()).unwrap();
        let end = motion.frames_on(m, &av, 8.0, None).unwrap();
        for (a, b) in posed.pose.iter().zip(&end.last().unwrap().pose) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
        let report = read_json(&out.join("report.json"));
        assert!(
            report["understood"]
                .as_str()
                .unwrap()
                .contains("left front leg")
        );

        // A library motion: its own file, and the pose of its farthest frame.
        let out = dir.path().join("paw");
        let mut a = args(&avatar, out.clone());
        a.to = Some("give a paw".into());
        run(a).unwrap();
        let toml = std::fs::read_to_string(out.join("motion.toml")).unwrap();
        assert!(toml.contains("raises the left front paw"), "{toml}");
        let pose = read_json(&out.join("pose.json"));
        assert!(
            degrees(&pose, "LLeg1").y < -60.0,
            "the paw given is the target"
        );
    }

    #[test]
    fn a_target_render_of_a_posed_avatar_is_matched() {
        let dir = tempfile::tempdir().unwrap();
        let m = smalpets_smal::quadruped::builtin();
        let av = surface_avatar(m, &BodyParams::zeros(m), 4000, 4).unwrap();
        let avatar = dir.path().join("dog.safetensors");
        av.save(&avatar).unwrap();
        // The target: the avatar with its tail up and head down, side-on, as a cut-out.
        let mut spec = smalpets_rig::pose::PoseSpec::default();
        spec.parse_set("tail=0,60,0").unwrap();
        spec.parse_set("head=0,30,0").unwrap();
        let truth = BodyParams {
            global_orient: smalpets_photo::silhouette_fit::hypotheses::axis_angle(
                smalpets_photo::silhouette_fit::hypotheses::orientation(0.0),
            ),
            transl: [0.0, 0.05, 2.6],
            ..smalpets_rig::pose::apply(&av.params, &spec.resolve(m))
        };
        let (w, h) = (160, 120);
        let camera = photo_camera(w, h);
        let mut driver = Driver::new(m, &av).unwrap();
        let g = driver.pose(&truth).unwrap();
        let mut raster = Rasterizer::default();
        let out = raster
            .render(g, &camera, &RenderOptions::default())
            .unwrap();
        let cutout = RgbaImage::from_fn(w, h, |x, y| {
            let i = (y * w + x) as usize;
            let a = out.alpha[i];
            let c = |k: usize| ((out.rgb[3 * i + k] / a.max(1e-3)).clamp(0.0, 1.0) * 255.0) as u8;
            image::Rgba([c(0), c(1), c(2), if a >= 0.5 { 255 } else { 0 }])
        });
        let target = dir.path().join("target.png");
        cutout.save(&target).unwrap();

        let out = dir.path().join("out");
        let mut a = args(&avatar, out.clone());
        a.target = Some(target);
        run(a).unwrap();
        for f in [
            "pose.json",
            "motion.toml",
            "repose.gif",
            "report.json",
            "fit.png",
            "mask.png",
        ] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        let report = read_json(&out.join("report.json"));
        let iou = report["target_iou"].as_f64().unwrap();
        assert!(iou >= 0.9, "target IoU {iou}");
        assert!(report["foreground"].as_str().unwrap().contains("alpha"));
        let pose = read_json(&out.join("pose.json"));
        let lift: f32 = (1..=7).map(|k| degrees(&pose, &format!("Tail{k}")).y).sum();
        assert!(lift > 20.0, "the tail went up {lift}° of the true 60°");

        // The same target, as an image editor's answer to a phrase: a stand-in that
        // notes the prompt it was given and "edits" by handing back the render.
        let said = dir.path().join("prompt.txt");
        let config = dir.path().join("gen.toml");
        std::fs::write(
            &config,
            format!(
                "edit = [\"sh\", \"-c\", \"printf '%s' \\\"$1\\\" > {}; cp {} \\\"$2\\\"\", \"sh\", \"{{prompt}}\", \"{{output}}\"]\n",
                said.display(),
                dir.path().join("target.png").display()
            ),
        )
        .unwrap();
        let edited = dir.path().join("edited");
        let mut a = args(&avatar, edited.clone());
        a.to = Some("tail up, head down".into());
        a.generator = Some("edit".into());
        a.config = Some(config);
        run(a).unwrap();
        assert_eq!(
            std::fs::read_to_string(&said).unwrap(),
            "tail up, head down"
        );
        assert!(edited.join("edited.png").is_file());
        let report = read_json(&edited.join("report.json"));
        assert_eq!(report["generator"]["name"], "edit");
        let iou = report["target_iou"].as_f64().unwrap();
        assert!(iou >= 0.9, "edited target IoU {iou}");
    }
}
