//! `smalpets animate AVATAR --motion NAME|FILE|DIR -o out.gif|out.mp4|DIR/`: play a
//! library motion, a motion file, a pose sequence or a folder of body meshes on a
//! fitted avatar and write the frames.
//!
//! Every frame's body is posed first (LBS is cheap) so the camera can frame the whole
//! motion; then each frame's Gaussians are skinned and rendered.

pub mod output;
pub mod stage;

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use anyhow::bail;
use glam::Vec3;
use indicatif::{ProgressBar, ProgressStyle};
use smalpets_core::camera::Camera;
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::Driver;
use smalpets_rig::motion;
use smalpets_rig::sequence::MeshSequence;
use smalpets_smal::{BodyModel, BodyParams, Lbs};

use super::body_model::SmalArg;
use output::Sink;
use stage::{CameraMode, Painter};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// A library motion (`smalpets motions` lists them), a motion file (.toml), a pose
    /// sequence (.json/.npz, e.g. GART-style pose arrays) or a folder of OBJ/PLY meshes
    /// with the body's topology.
    #[arg(long, value_name = "NAME|FILE|DIR")]
    pub motion: String,
    /// Number of frames (default: one play; a looping motion repeats to fill 2 s).
    #[arg(long, value_name = "N")]
    pub frames: Option<usize>,
    /// Frames per second.
    #[arg(long, default_value_t = 24.0, value_name = "F")]
    pub fps: f32,
    /// Camera: fixed (one side-on three-quarter view framing the whole motion), follow
    /// (the same view riding along with the travel), orbit (circle once), or auto
    /// (fixed, or follow when the animal travels farther than its own length).
    #[arg(long, value_enum, default_value = "auto")]
    pub camera: CameraMode,
    /// Picture size in pixels (square).
    #[arg(long, default_value_t = 192, value_name = "PX")]
    pub size: u32,
    /// Output: .gif, .mp4 (needs ffmpeg) or a folder (ending in /) of PNG frames.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    #[command(flatten)]
    pub smal: SmalArg,
}

/// Reads an avatar and the body model it was fitted on (checked to be the same).
pub fn open_avatar(
    path: &Path,
    smal: &SmalArg,
) -> anyhow::Result<(Avatar, Cow<'static, BodyModel>)> {
    let avatar = Avatar::load(path)?;
    let model = smal.load()?;
    avatar.check_model(&model, path)?;
    Ok((avatar, model))
}

/// Checks a picture size.
pub fn check_size(size: u32) -> anyhow::Result<()> {
    if !(16..=4096).contains(&size) {
        bail!("--size {size} is out of range (16 to 4096 pixels)");
    }
    Ok(())
}

/// What drives the frames.
pub enum Frames {
    /// Body parameters, posed through LBS.
    Params(Vec<BodyParams>),
    /// Body meshes given directly.
    Meshes(Vec<Vec<f32>>),
}

impl Frames {
    fn len(&self) -> usize {
        match self {
            Frames::Params(p) => p.len(),
            Frames::Meshes(m) => m.len(),
        }
    }
}

/// The frames `spec` describes for `avatar`: `n` of them, or one play by default.
pub fn load_frames(
    spec: &str,
    model: &BodyModel,
    avatar: &Avatar,
    fps: f32,
    n: Option<usize>,
) -> anyhow::Result<Frames> {
    let path = Path::new(spec);
    if path.is_dir() && motion::named(spec).is_none() {
        let seq = MeshSequence::read_dir(path, avatar.rest_verts.len() / 3, &avatar.faces)?;
        let count = n.unwrap_or(seq.frames.len());
        let frames = (0..count)
            .map(|i| seq.frames[i % seq.frames.len()].clone())
            .collect();
        return Ok(Frames::Meshes(frames));
    }
    let m = motion::resolve(spec)?;
    let count = n.unwrap_or_else(|| {
        let one = m.frame_count(fps);
        if m.looping() {
            one * (2.0 * fps / one as f32).ceil().max(1.0) as usize
        } else {
            one
        }
    });
    Ok(Frames::Params(m.frames_on(
        model,
        avatar,
        fps,
        Some(count),
    )?))
}

/// Cameras for `frames`, planned from every frame's body, in the scene of `avatar`.
pub fn plan_cameras(
    mode: CameraMode,
    size: u32,
    model: &BodyModel,
    avatar: &Avatar,
    frames: &Frames,
) -> anyhow::Result<Vec<Camera>> {
    let mut lbs = Lbs::new();
    let mut bodies = Vec::with_capacity(frames.len());
    let mut roots = Vec::with_capacity(frames.len());
    match frames {
        Frames::Params(ps) => {
            for p in ps {
                let posed = lbs.forward(model, p)?;
                bodies.push(stage::subsample(&posed.verts, 3));
                roots.push(Vec3::from_slice(&posed.joints[0..3]));
            }
        }
        Frames::Meshes(ms) => {
            for m in ms {
                let b = stage::subsample(m, 3);
                roots.push(b.iter().sum::<Vec3>() / b.len().max(1) as f32);
                bodies.push(b);
            }
        }
    }
    Ok(stage::plan(mode, size, model, avatar, &bodies, &roots))
}

/// Skins and renders every frame into `sink`, with a progress bar on a terminal.
pub fn play(
    driver: &mut Driver<'_>,
    frames: &Frames,
    cams: &[Camera],
    sink: &mut Sink,
) -> anyhow::Result<()> {
    let bar = ProgressBar::new(frames.len() as u64).with_style(
        ProgressStyle::with_template("{prefix:>8} [{bar:30}] {pos}/{len} frames (ETA {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix("render");
    let mut painter = Painter::of(driver.avatar());
    for (i, cam) in cams.iter().enumerate() {
        let g = match frames {
            Frames::Params(ps) => driver.pose(&ps[i])?,
            Frames::Meshes(ms) => driver.mesh(&ms[i])?,
        };
        sink.push(painter.paint(g, cam)?)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(())
}

/// Checks a frame rate and frame count.
pub fn check_rate(fps: f32, frames: Option<usize>) -> anyhow::Result<()> {
    if !(fps.is_finite() && (1.0..=120.0).contains(&fps)) {
        bail!("--fps {fps} is out of range (1 to 120)");
    }
    if let Some(n) = frames
        && !(1..=10_000).contains(&n)
    {
        bail!("--frames {n} is out of range (1 to 10000)");
    }
    Ok(())
}

pub fn run(a: Args) -> anyhow::Result<()> {
    check_size(a.size)?;
    check_rate(a.fps, a.frames)?;
    let (avatar, model) = open_avatar(&a.avatar, &a.smal)?;
    let frames = load_frames(&a.motion, &model, &avatar, a.fps, a.frames)?;
    let mut driver = Driver::new(&model, &avatar)?;
    let cams = plan_cameras(a.camera, a.size, &model, &avatar, &frames)?;
    let mut sink = Sink::open(&a.output)?;
    let start = std::time::Instant::now();
    play(&mut driver, &frames, &cams, &mut sink)?;
    let out = sink.finish(a.fps)?;
    println!(
        "wrote {} ({} frames, {}×{} px, {} fps, {:.1} s)",
        out.display(),
        cams.len(),
        a.size,
        a.size,
        a.fps,
        start.elapsed().as_secs_f32()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_rig::drive::surface_avatar;

    fn avatar_file(dir: &Path) -> PathBuf {
        let m = smalpets_smal::quadruped::builtin();
        let av = surface_avatar(m, &BodyParams::zeros(m), 1500, 2).unwrap();
        let p = dir.join("dog.safetensors");
        av.save(&p).unwrap();
        p
    }

    fn args(avatar: &Path, motion: &str, output: PathBuf, frames: Option<usize>) -> Args {
        Args {
            avatar: avatar.to_path_buf(),
            motion: motion.into(),
            frames,
            fps: 12.0,
            camera: CameraMode::Fixed,
            size: 64,
            output,
            smal: SmalArg::default(),
        }
    }

    #[test]
    fn gif_decodes_with_every_frame_and_folders_hold_pngs() {
        use image::AnimationDecoder;
        let dir = tempfile::tempdir().unwrap();
        let av = avatar_file(dir.path());
        let gif = dir.path().join("walk.gif");
        run(args(&av, "walk", gif.clone(), None)).unwrap();
        let bytes = std::fs::read(&gif).unwrap();
        let frames = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(bytes))
            .unwrap()
            .into_frames()
            .collect_frames()
            .unwrap();
        // walk loops once a second: the default fills 2 s at 12 fps.
        assert_eq!(frames.len(), 24);
        let first = frames[0].buffer();
        assert_eq!(first.dimensions(), (64, 64));
        // The dog is in the picture: some pixels are far from the backdrop.
        let dark = first.pixels().filter(|p| p[0] < 180).count();
        assert!(dark > 100, "only {dark} dog pixels");
        assert_ne!(frames[0].buffer(), frames[6].buffer(), "the legs move");

        let out = dir.path().join("frames/");
        let mut a = args(&av, "sit", out.clone(), Some(5));
        a.camera = CameraMode::Orbit;
        run(a).unwrap();
        let mut names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            (0..5)
                .map(|i| format!("frame_{i:04}.png"))
                .collect::<Vec<_>>()
        );
        let e = run(args(&av, "walk", dir.path().join("x.avi"), Some(2))).unwrap_err();
        assert!(format!("{e:#}").contains("use .gif, .mp4"), "{e:#}");
    }
}
