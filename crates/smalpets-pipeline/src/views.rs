//! The pseudo-ground-truth multi-view dataset of an asset (DESIGN.md "Views"): the asset
//! imported, turned into the body model's frame (its up and forward given or guessed),
//! scaled into the unit sphere and rendered from cameras spread over a sphere, written as
//! a nerfstudio `transforms.json` folder.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::bail;
use serde_json::json;
use smalpets_core::atomic::{check_writable, write_atomic};
use smalpets_views::dataset::{contact_sheet, encode_png, transformed};
use smalpets_views::orient::{SignedAxis, guess_orientation, normalized_from_asset};
use smalpets_views::{
    DatasetSpec, ImportOptions, Lighting, MeshRenderOptions, ViewSphere, load_asset, write_dataset,
};

use crate::events::{Event, Events};

/// What to render (the flags of `smalpets views`, which name them in errors).
#[derive(Debug, Clone)]
pub struct ViewsSpec {
    pub asset: PathBuf,
    /// Output folder (must not exist, or be empty).
    pub output: PathBuf,
    pub count: usize,
    /// Views held out for testing (spread evenly).
    pub holdout: usize,
    /// Camera distance from the centre (the asset fills the unit sphere).
    pub radius: f32,
    /// Vertical field of view, degrees.
    pub fov: f32,
    /// Image width and height, pixels.
    pub size: u32,
    /// Camera elevations MIN, MAX (degrees); all of them when absent.
    pub elevation: Option<(f32, f32)>,
    /// The asset's up axis and facing; guessed from the geometry when absent.
    pub up: Option<SignedAxis>,
    pub forward: Option<SignedAxis>,
    /// A skinned glTF posed at this animation frame (time N/30 s), of this animation.
    pub frame: Option<u32>,
    pub animation: Option<String>,
    /// Lambert shading instead of unlit albedo.
    pub lit: bool,
    /// Also an 8-view contact sheet beside the dataset (OUTPUT.contact.png).
    pub contact_sheet: bool,
}

impl ViewsSpec {
    /// The dataset of `asset` at `size`² that a fit renders: DESIGN.md's 96 views (8 held
    /// out) and 40° FoV, but with the cameras at radius 3 instead of 2, where the whole
    /// unit sphere fits the frame (1/sin 20° ≈ 2.92): at radius 2 side views clip a long
    /// animal's head and tail, and the fit would learn the clipped silhouette.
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
        }
    }
}

/// Where the contact sheet of dataset folder `out` goes.
fn sheet_path(out: &Path) -> PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".contact.png");
    out.with_file_name(name)
}

/// Renders the dataset `s` describes; returns its folder.
pub fn render_views(s: &ViewsSpec, on: Events) -> anyhow::Result<PathBuf> {
    if s.count == 0
        || s.size == 0
        || !(f32::EPSILON..180.0).contains(&s.fov)
        || s.radius.is_nan()
        || s.radius <= 1.0
    {
        bail!(
            "--count and --size must be positive, --fov in (0, 180) degrees and --radius above 1 (the asset fills the unit sphere)"
        );
    }
    if let (Some(u), Some(f)) = (s.up, s.forward)
        && u.axis == f.axis
    {
        bail!("--up {u} and --forward {f} must be different axes");
    }
    check_writable(&s.output)?;
    let opts = ImportOptions {
        frame: s.frame,
        animation: s.animation.clone(),
    };
    let asset = load_asset(&s.asset, &opts)?;
    let guess = guess_orientation(&asset);
    let up = s.up.unwrap_or(guess.up);
    let forward = match s.forward {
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
        count: s.count,
        radius: s.radius,
        fov_y_deg: s.fov,
        size: s.size,
        elevation_deg: s.elevation.unwrap_or((-90.0, 90.0)),
    };
    let render = MeshRenderOptions {
        lighting: if s.lit {
            Lighting::Lambert
        } else {
            Lighting::Unlit
        },
        ..Default::default()
    };
    let mut notes = serde_json::Map::new();
    notes.insert("up".into(), json!(up.to_string()));
    notes.insert("forward".into(), json!(forward.to_array()));
    notes.insert("up_guessed".into(), json!(s.up.is_none()));
    notes.insert("frame".into(), json!(s.frame));
    let spec = DatasetSpec {
        views,
        holdout: s.holdout,
        render,
        normalized_from_asset: m,
        notes,
    };
    let start = std::time::Instant::now();
    let done = AtomicUsize::new(0);
    let dir = write_dataset(&asset, &spec, &s.output, &|| {
        let done = done.fetch_add(1, Ordering::Relaxed) + 1;
        on(Event::Tick {
            step: "views",
            done,
            total: s.count,
        });
    })?;
    on(Event::Note(format!(
        "wrote {} views ({}x{}) to {} in {:.2} s (up {up}, forward [{:.2}, {:.2}, {:.2}])",
        s.count,
        s.size,
        s.size,
        dir.display(),
        start.elapsed().as_secs_f64(),
        forward.x,
        forward.y,
        forward.z
    )));
    if s.contact_sheet {
        let content = transformed(&asset.content, m);
        let sheet = contact_sheet(&content, &views, 256, &render, &asset.path)?;
        let path = sheet_path(&dir);
        write_atomic(&path, &encode_png(&sheet, &path)?)?;
        on(Event::Note(format!(
            "wrote the contact sheet {}",
            path.display()
        )));
    }
    Ok(dir)
}
