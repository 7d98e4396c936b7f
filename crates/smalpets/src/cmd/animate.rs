//! `smalpets animate AVATAR --motion NAME|FILE|DIR -o out.gif|out.mp4|DIR/`: play a
//! library motion, a motion file, a pose sequence or a folder of body meshes on a
//! fitted avatar and write the frames.
//!
//! Every frame's body is posed first (LBS is cheap) so the camera can frame the whole
//! motion; then each frame's Gaussians are skinned and rendered.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use anyhow::bail;
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::Driver;
use smalpets_smal::BodyModel;

use super::body_model::SmalArg;
use super::progress::Display;
use smalpets_pipeline::playback::{load_frames, plan_cameras, play};
use smalpets_pipeline::sink::Sink;
use smalpets_pipeline::stage::CameraMode;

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
    let show = Display::new(false, false);
    play(&mut driver, &frames, &cams, &mut sink, &|e| show.event(e))?;
    show.finish();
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
    use smalpets_smal::BodyParams;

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
