//! `smalpets views`: render the pseudo-ground-truth multi-view dataset of an asset.

use std::path::{Path, PathBuf};

use anyhow::bail;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use smalpets_core::atomic::{check_writable, write_atomic};
use smalpets_views::dataset::{contact_sheet, encode_png, transformed};
use smalpets_views::orient::{SignedAxis, guess_orientation, normalized_from_asset};
use smalpets_views::{
    DatasetSpec, ImportOptions, Lighting, MeshRenderOptions, ViewSphere, load_asset, write_dataset,
};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The asset (.glb, .gltf, .obj, .ply mesh or 3DGS .ply).
    #[arg(long)]
    pub asset: PathBuf,
    /// Output folder (must not exist, or be empty).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Number of views.
    #[arg(long, default_value_t = 96)]
    pub count: usize,
    /// How many views are held out for testing (spread evenly).
    #[arg(long, default_value_t = 8)]
    pub holdout: usize,
    /// Camera distance from the centre (the asset is scaled into the unit sphere).
    #[arg(long, default_value_t = 2.0)]
    pub radius: f32,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 40.0)]
    pub fov: f32,
    /// Image width and height in pixels.
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Restrict cameras to elevations MIN,MAX in degrees (e.g. -10,60).
    #[arg(long, value_parser = parse_band, allow_hyphen_values = true)]
    pub elevation: Option<(f32, f32)>,
    /// The asset's up axis (+x, -x, +y, -y, +z, -z); guessed from the geometry if absent.
    #[arg(long, allow_hyphen_values = true)]
    pub up: Option<SignedAxis>,
    /// The direction the animal faces (an axis like +z); guessed if absent.
    #[arg(long, allow_hyphen_values = true)]
    pub forward: Option<SignedAxis>,
    /// Pose a skinned glTF at this animation frame (time N/30 s) instead of the rest pose.
    #[arg(long)]
    pub frame: Option<u32>,
    /// Which glTF animation --frame samples (name or index; the first by default).
    #[arg(long)]
    pub animation: Option<String>,
    /// Shade with a simple Lambert light instead of unlit albedo.
    #[arg(long)]
    pub lit: bool,
    /// Also write an 8-view contact sheet PNG beside the dataset (OUTPUT.contact.png).
    #[arg(long)]
    pub contact_sheet: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
}

impl Args {
    /// The dataset of `asset` at `size`² that `smalpets fit --asset` renders: DESIGN.md's
    /// 96 views (8 held out) and 40° FoV, but with the cameras at radius 3 instead of 2,
    /// where the whole unit sphere fits the frame (1/sin 20° ≈ 2.92): at radius 2 side
    /// views clip a long animal's head and tail, and the fit would learn the clipped
    /// silhouette.
    pub fn for_fit(asset: &Path, output: &Path, size: u32) -> Self {
        Self {
            asset: asset.to_path_buf(),
            output: output.to_path_buf(),
            count: 96,
            holdout: 8,
            radius: 3.0,
            fov: 40.0,
            size,
            elevation: None,
            up: None,
            forward: None,
            frame: None,
            animation: None,
            lit: false,
            contact_sheet: false,
            quiet: false,
        }
    }
}

fn parse_band(s: &str) -> Result<(f32, f32), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or("expected MIN,MAX in degrees, e.g. -10,60")?;
    let a: f32 = a
        .trim()
        .parse()
        .map_err(|_| format!("{a:?} is not a number"))?;
    let b: f32 = b
        .trim()
        .parse()
        .map_err(|_| format!("{b:?} is not a number"))?;
    if !(-90.0..=90.0).contains(&a) || !(-90.0..=90.0).contains(&b) || a > b {
        return Err("the band must satisfy -90 <= MIN <= MAX <= 90".into());
    }
    Ok((a, b))
}

/// Where the contact sheet of dataset folder `out` goes.
fn sheet_path(out: &Path) -> PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".contact.png");
    out.with_file_name(name)
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.count == 0
        || a.size == 0
        || !(f32::EPSILON..180.0).contains(&a.fov)
        || a.radius.is_nan()
        || a.radius <= 1.0
    {
        bail!(
            "--count and --size must be positive, --fov in (0, 180) degrees and --radius above 1 (the asset fills the unit sphere)"
        );
    }
    if let (Some(u), Some(f)) = (a.up, a.forward)
        && u.axis == f.axis
    {
        bail!("--up {u} and --forward {f} must be different axes");
    }
    check_writable(&a.output)?;
    let opts = ImportOptions {
        frame: a.frame,
        animation: a.animation.clone(),
    };
    let asset = load_asset(&a.asset, &opts)?;
    let guess = guess_orientation(&asset);
    let up = a.up.unwrap_or(guess.up);
    let forward = match a.forward {
        Some(f) => f.vector(),
        None if up == guess.up => guess.forward,
        // A user-chosen up invalidates the guessed forward: take the guessed direction
        // made perpendicular, or any axis perpendicular to up.
        None => {
            let f = guess.forward - up.vector() * guess.forward.dot(up.vector());
            if f.length() > 0.3 {
                f.normalize()
            } else {
                SignedAxis::new((up.axis + 1) % 3, true).vector()
            }
        }
    };
    if forward.cross(up.vector()).length() < 1e-3 {
        bail!("--forward must not be parallel to the up axis {up}");
    }
    let m = normalized_from_asset(&asset.positions(), up.vector(), forward);
    let views = ViewSphere {
        count: a.count,
        radius: a.radius,
        fov_y_deg: a.fov,
        size: a.size,
        elevation_deg: a.elevation.unwrap_or((-90.0, 90.0)),
    };
    let render = MeshRenderOptions {
        lighting: if a.lit {
            Lighting::Lambert
        } else {
            Lighting::Unlit
        },
        ..Default::default()
    };
    let mut notes = serde_json::Map::new();
    notes.insert("up".into(), json!(up.to_string()));
    notes.insert("forward".into(), json!(forward.to_array()));
    notes.insert("up_guessed".into(), json!(a.up.is_none()));
    notes.insert("frame".into(), json!(a.frame));
    let spec = DatasetSpec {
        views,
        holdout: a.holdout,
        render,
        normalized_from_asset: m,
        notes,
    };
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(a.count as u64)
    }
    .with_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} views ({elapsed})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message("rendering");
    let start = std::time::Instant::now();
    let dir = write_dataset(&asset, &spec, &a.output, &|| bar.inc(1))?;
    bar.finish_and_clear();
    if !a.quiet {
        eprintln!(
            "wrote {} views ({}x{}) to {} in {:.2} s (up {up}, forward [{:.2}, {:.2}, {:.2}])",
            a.count,
            a.size,
            a.size,
            dir.display(),
            start.elapsed().as_secs_f64(),
            forward.x,
            forward.y,
            forward.z
        );
    }
    if a.contact_sheet {
        let content = transformed(&asset.content, m);
        let sheet = contact_sheet(&content, &views, 256, &render, &asset.path)?;
        let path = sheet_path(&dir);
        write_atomic(&path, &encode_png(&sheet, &path)?)?;
        if !a.quiet {
            eprintln!("wrote the contact sheet {}", path.display());
        }
    }
    Ok(())
}
