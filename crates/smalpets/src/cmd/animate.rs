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
use smalpets_smal::BodyModel;

use super::body_model::SmalArg;
use super::progress::Display;
use smalpets_pipeline::events::Cancel;
use smalpets_pipeline::generators::Generators;
use smalpets_pipeline::mesh_out::{MeshFormat, write_mesh};
use smalpets_pipeline::playback::{load_frames, write_motion};
use smalpets_pipeline::stage::CameraMode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The avatar file (avatar.safetensors written by `smalpets fit`).
    pub avatar: PathBuf,
    /// A library motion (`smalpets motions` lists them), a motion file (.toml), a pose
    /// sequence (.json/.npz, e.g. GART-style pose arrays) or a folder of OBJ/PLY meshes
    /// with the body's topology.
    #[arg(
        long,
        value_name = "NAME|FILE|DIR",
        required_unless_present = "video",
        conflicts_with = "video"
    )]
    pub motion: Option<String>,
    /// A video of a pet, turned into body meshes by your own video-to-mesh model
    /// (FramePack + ActionMesh, ...): the --generator gets the video as {video}, the
    /// avatar's body mesh (OBJ) as {mesh} and an empty folder as {outdir}, where it
    /// writes one OBJ or PLY per frame with that mesh's topology; those frames play.
    #[arg(long, value_name = "FILE", requires = "generator")]
    pub video: Option<PathBuf>,
    /// The generator of --video, by its name in the generators config (see `fit --generator`).
    #[arg(long, value_name = "NAME", requires = "video")]
    pub generator: Option<String>,
    /// The generators config (TOML). Default: SMALPETS_CONFIG, else generators.toml in
    /// the user's config folder (~/.config/smalpets/).
    #[arg(long, requires = "generator", value_name = "FILE")]
    pub config: Option<PathBuf>,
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

/// The body meshes the video-to-mesh generator `name` makes of `video` for `avatar`: its
/// rest body written as `body.obj` in `dir`, the generator's frames in `dir/meshes/`.
fn generated_meshes(
    video: &Path,
    name: &str,
    config: Option<&Path>,
    avatar: &Avatar,
    dir: &Path,
) -> anyhow::Result<PathBuf> {
    if !video.is_file() {
        bail!("{}: no such video file", video.display());
    }
    let video = std::path::absolute(video)
        .map_err(|e| anyhow::anyhow!("{}: cannot resolve the path: {e}", video.display()))?;
    let generator = Generators::load(config)?.get(name)?.clone();
    let mesh = dir.join("body.obj");
    write_mesh(&mesh, MeshFormat::Obj, &avatar.rest_verts, &avatar.faces)?;
    let out = dir.join("meshes");
    std::fs::create_dir(&out)
        .map_err(|e| anyhow::anyhow!("cannot make the generator's folder: {e}"))?;
    let show = Display::new(false, false);
    generator.run(
        &[
            ("video", &video.to_string_lossy()),
            ("mesh", &mesh.to_string_lossy()),
            ("outdir", &out.to_string_lossy()),
        ],
        dir,
        &|e| show.event(e),
        &Cancel::new(),
    )?;
    let written = std::fs::read_dir(&out).map_or(0, |d| d.count());
    if written == 0 {
        bail!("generator `{name}` exited successfully but wrote no meshes into {{outdir}}");
    }
    Ok(out)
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
    let scratch;
    let motion = match (&a.motion, &a.video, &a.generator) {
        (Some(m), _, _) => m.clone(),
        (None, Some(video), Some(name)) => {
            scratch = tempfile::tempdir()
                .map_err(|e| anyhow::anyhow!("cannot make a folder for the generator: {e}"))?;
            generated_meshes(video, name, a.config.as_deref(), &avatar, scratch.path())?
                .to_string_lossy()
                .into_owned()
        }
        _ => bail!("give --motion, or --video with --generator"),
    };
    let frames = load_frames(&motion, &model, &avatar, a.fps, a.frames)?;
    let start = std::time::Instant::now();
    let show = Display::new(false, false);
    let (out, count) = write_motion(
        &model,
        &avatar,
        &frames,
        a.camera,
        a.size,
        a.fps,
        &a.output,
        &|e| show.event(e),
    )?;
    show.finish();
    println!(
        "wrote {} ({} frames, {}×{} px, {} fps, {:.1} s)",
        out.display(),
        count,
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
            motion: Some(motion.into()),
            video: None,
            generator: None,
            config: None,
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

    #[test]
    fn a_video_to_mesh_generator_drives_the_avatar_with_its_meshes() {
        use image::AnimationDecoder;
        let dir = tempfile::tempdir().unwrap();
        let av = avatar_file(dir.path());
        let video = dir.path().join("clip.mp4");
        std::fs::write(&video, b"a video the stand-in does not read").unwrap();
        // The stand-in writes three frames: the body mesh it was given, unchanged.
        let config = dir.path().join("gen.toml");
        std::fs::write(
            &config,
            "v2m = [\"sh\", \"-c\", \"for i in 0 1 2; do cp \\\"$1\\\" \\\"$2/frame_$i.obj\\\"; done\", \"sh\", \"{mesh}\", \"{outdir}\"]\nnothing = [\"true\", \"{video}\"]\n",
        )
        .unwrap();
        let gif = dir.path().join("v.gif");
        let mut a = args(&av, "walk", gif.clone(), None);
        a.motion = None;
        a.video = Some(video.clone());
        a.generator = Some("v2m".into());
        a.config = Some(config.clone());
        run(a).unwrap();
        let frames =
            image::codecs::gif::GifDecoder::new(std::io::Cursor::new(std::fs::read(&gif).unwrap()))
                .unwrap()
                .into_frames()
                .collect_frames()
                .unwrap();
        assert_eq!(frames.len(), 3);
        let mut a = args(&av, "walk", dir.path().join("n.gif"), None);
        a.motion = None;
        a.video = Some(video);
        a.generator = Some("nothing".into());
        a.config = Some(config);
        let e = format!("{:#}", run(a).unwrap_err());
        assert!(
            e.contains("`nothing` exited successfully but wrote no meshes"),
            "{e}"
        );
    }
}
