//! Where animation frames go: an animated GIF (built in, through the `image` crate's
//! encoder), an MP4 (through `ffmpeg` when it is on PATH), or a folder of numbered PNGs.
//! Each is written atomically: the GIF and MP4 as a temporary file renamed into place,
//! the folder staged under a temporary name. Everything that could make the output
//! fail is checked before the first frame is rendered.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{Context, bail};
use image::RgbaImage;
use smalpets_core::atomic::{StagedDir, check_writable, write_atomic};

/// An output chosen from the path: `.gif`, `.mp4`, or a folder (a path ending in `/`,
/// an existing folder, or a name without an extension).
pub enum Sink {
    Gif {
        path: PathBuf,
        frames: Vec<RgbaImage>,
    },
    Mp4 {
        path: PathBuf,
        frames: Vec<RgbaImage>,
    },
    Dir {
        staged: StagedDir,
        count: usize,
    },
}

/// Whether `path` names a folder of frames.
fn is_dir_path(path: &Path) -> bool {
    let s = path.as_os_str().to_string_lossy();
    s.ends_with('/') || path.is_dir() || path.extension().is_none()
}

impl Sink {
    /// Checks that `path` can be written (and, for `.mp4`, that ffmpeg runs).
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        if is_dir_path(path) {
            let staged = StagedDir::new(path)?;
            return Ok(Sink::Dir { staged, count: 0 });
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("gif") => {
                check_writable(path)?;
                Ok(Sink::Gif {
                    path: path.to_path_buf(),
                    frames: Vec::new(),
                })
            }
            Some("mp4") => {
                let ok = Command::new("ffmpeg")
                    .arg("-version")
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .status()
                    .is_ok_and(|s| s.success());
                if !ok {
                    bail!(
                        "{}: writing .mp4 needs ffmpeg on PATH, which was not found; install ffmpeg or write a .gif or a folder of PNG frames instead",
                        path.display()
                    );
                }
                check_writable(path)?;
                Ok(Sink::Mp4 {
                    path: path.to_path_buf(),
                    frames: Vec::new(),
                })
            }
            _ => bail!(
                "cannot tell the output format of {}: use .gif, .mp4, or a folder (ending in /) for PNG frames",
                path.display()
            ),
        }
    }

    /// Adds the next frame.
    pub fn push(&mut self, img: RgbaImage) -> anyhow::Result<()> {
        match self {
            Sink::Gif { frames, .. } | Sink::Mp4 { frames, .. } => frames.push(img),
            Sink::Dir { staged, count } => {
                let p = staged.path().join(format!("frame_{:04}.png", *count));
                crate::picture::write_png(&p, &img)?;
                *count += 1;
            }
        }
        Ok(())
    }

    /// Writes the file (or moves the folder into place); returns where it went.
    pub fn finish(self, fps: f32) -> anyhow::Result<PathBuf> {
        match self {
            Sink::Gif { path, frames } => {
                write_atomic(&path, &encode_gif(&frames, fps)?)?;
                Ok(path)
            }
            Sink::Mp4 { path, frames } => {
                encode_mp4(&path, &frames, fps)?;
                Ok(path)
            }
            Sink::Dir { staged, .. } => Ok(staged.commit()?),
        }
    }
}

/// An endlessly looping GIF; the frame delay is rounded to GIF's 10 ms steps.
pub fn encode_gif(frames: &[RgbaImage], fps: f32) -> anyhow::Result<Vec<u8>> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let mut bytes = Vec::new();
    {
        let mut enc = GifEncoder::new_with_speed(&mut bytes, 20);
        enc.set_repeat(Repeat::Infinite)?;
        let ms = (1000.0 / fps).round().max(10.0) as u32;
        let delay = image::Delay::from_numer_denom_ms(ms, 1);
        for f in frames {
            enc.encode_frame(image::Frame::from_parts(f.clone(), 0, 0, delay))
                .context("cannot encode the GIF")?;
        }
    }
    Ok(bytes)
}

/// Pipes the frames as raw RGB into ffmpeg (H.264, yuv420p, even size padded),
/// writing a temporary file beside `path` that is renamed over it on success.
fn encode_mp4(path: &Path, frames: &[RgbaImage], fps: f32) -> anyhow::Result<()> {
    let Some(first) = frames.first() else {
        bail!("{}: no frames to write", path.display());
    };
    let (w, h) = first.dimensions();
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let tmp = dir.join(format!(".smalpets-{}.mp4", std::process::id()));
    let mut child = Command::new("ffmpeg")
        .args([
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
        ])
        .args(["-s", &format!("{w}x{h}"), "-r", &fps.to_string(), "-i", "-"])
        .args([
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
        ])
        .args(["-c:v", "libx264", "-f", "mp4"])
        .arg(&tmp)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .context("cannot start ffmpeg")?;
    {
        let mut stdin = child.stdin.take().expect("piped");
        for f in frames {
            let rgb = image::DynamicImage::ImageRgba8(f.clone()).into_rgb8();
            if stdin.write_all(rgb.as_raw()).is_err() {
                break;
            }
        }
    }
    let out = child.wait_with_output().context("ffmpeg did not finish");
    let done = match out {
        Ok(o) if o.status.success() => std::fs::rename(&tmp, path)
            .with_context(|| format!("{}: cannot be written", path.display())),
        Ok(o) => Err(anyhow::anyhow!(
            "ffmpeg could not write {}: {}",
            path.display(),
            String::from_utf8_lossy(&o.stderr)
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ")
        )),
        Err(e) => Err(e),
    };
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done?;
    Ok(())
}
