//! The pseudo-ground-truth view dataset D_gt = {(I_j, E_j)}: the normalised asset
//! rendered from a [`ViewSphere`], written as `images/r_XXXX.png` (straight-alpha RGBA)
//! plus `transforms.json` (nerfstudio: every frame, `train/val/test_filenames`, and a
//! `smalpets` block with the normalisation and the held-out indices) and
//! `transforms_train.json` / `transforms_test.json` (Blender / NeRF-synthetic), so
//! nerfstudio, Brush and our trainer all read it. [`read_dataset`] reads it back.
//!
//! Views render in parallel (rayon, one view per task; each render is itself banded)
//! and are PNG-encoded in the same task with fast deflate, because encoding costs about
//! as much as rendering. Everything goes into a [`StagedDir`], renamed into place at
//! the end, so a failure leaves no partial folder.

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use image::RgbaImage;
use rayon::prelude::*;
use serde_json::{Value, json};
use smalpets_core::atomic::StagedDir;
use smalpets_core::camera::{Camera, Intrinsics};

use crate::cameras::{ViewSphere, holdout_indices};
use crate::error::ViewsError;
use crate::import::{Asset, AssetContent};
use crate::mesh_render::{MeshRenderOptions, render_mesh};

/// What to write.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetSpec {
    pub views: ViewSphere,
    /// How many views are held out for testing.
    pub holdout: usize,
    pub render: MeshRenderOptions,
    /// The similarity applied to the asset before rendering (see
    /// [`crate::orient::normalized_from_asset`]); recorded in transforms.json.
    pub normalized_from_asset: Mat4,
    /// Free-form provenance recorded under `smalpets` (e.g. the up/forward used).
    pub notes: serde_json::Map<String, Value>,
}

/// A dataset read back from disk.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// One camera per frame (OpenCV convention).
    pub cameras: Vec<Camera>,
    /// Straight-alpha RGBA, one per camera.
    pub images: Vec<RgbaImage>,
    pub train: Vec<usize>,
    pub test: Vec<usize>,
    /// The asset → normalised-frame similarity, when the dataset records it.
    pub normalized_from_asset: Option<Mat4>,
}

impl Dataset {
    /// The scene's up. A dataset smalpets made from an asset is in the SMAL world frame
    /// (z up, see [`crate::orient`]); for any other, the mean of the cameras' up
    /// directions, since people circle an object holding the camera level (the rule of
    /// nerfstudio's auto-orientation). +z when the cameras give no direction.
    pub fn up(&self) -> Vec3 {
        if self.normalized_from_asset.is_some() {
            return Vec3::Z;
        }
        self.cameras
            .iter()
            .map(|c| c.world_from_camera().transform_vector3(Vec3::NEG_Y))
            .sum::<Vec3>()
            .try_normalize()
            .unwrap_or(Vec3::Z)
    }
}

/// The file name of view `i`.
fn image_name(i: usize) -> String {
    format!("images/r_{i:04}.png")
}

/// Renders any asset content through a camera. Gaussian clouds go through the splat
/// rasterizer; meshes through [`render_mesh`]. `path` names the asset in errors.
pub fn render_view(
    content: &AssetContent,
    camera: &Camera,
    opts: &MeshRenderOptions,
    path: &Path,
) -> Result<RgbaImage, ViewsError> {
    match content {
        AssetContent::Mesh(m) => Ok(render_mesh(m, camera, opts)),
        AssetContent::Splat(g) => {
            crate::splat_render::render_splat(g, camera, opts).map_err(|problem| {
                ViewsError::malformed(path, format!("the splat rasterizer refused it: {problem}"))
            })
        }
    }
}

/// The asset's geometry moved by `m` (a similarity: rotation × uniform scale + shift).
pub fn transformed(content: &AssetContent, m: Mat4) -> AssetContent {
    match content {
        AssetContent::Mesh(mesh) => {
            let mut mesh = mesh.clone();
            mesh.transform(m);
            AssetContent::Mesh(mesh)
        }
        AssetContent::Splat(g) => AssetContent::Splat(crate::splat_render::transformed(g, m)),
    }
}

/// PNG bytes of an RGBA image with fast compression.
pub fn encode_png(img: &RgbaImage, path: &Path) -> Result<Vec<u8>, ViewsError> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut out = Vec::with_capacity(img.as_raw().len() / 4);
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Sub)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|source| ViewsError::Encode {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(out)
}

/// Writes `name` (relative to the dataset) into the staging folder `root`; an error
/// names it where it was to go, `dir`, not the hidden staging folder.
fn write_file(root: &Path, dir: &Path, name: &str, bytes: &[u8]) -> Result<(), ViewsError> {
    std::fs::write(root.join(name), bytes).map_err(|source| {
        ViewsError::Write(smalpets_core::atomic::WriteError::Io {
            path: dir.join(name),
            source,
        })
    })
}

fn rows(m: Mat4) -> Value {
    json!(
        (0..4)
            .map(|r| m.row(r).to_array().to_vec())
            .collect::<Vec<_>>()
    )
}

/// Renders and writes the dataset of `asset` into `dir` (which must not exist or be
/// empty). `on_view` is called once per finished view (from worker threads).
/// Returns the written folder.
pub fn write_dataset(
    asset: &Asset,
    spec: &DatasetSpec,
    dir: &Path,
    on_view: &(dyn Fn() + Sync),
) -> Result<PathBuf, ViewsError> {
    let staged = StagedDir::new(dir)?;
    let root = staged.path().to_path_buf();
    std::fs::create_dir(root.join("images")).map_err(|source| {
        ViewsError::Write(smalpets_core::atomic::WriteError::Io {
            path: dir.join("images"),
            source,
        })
    })?;
    let content = transformed(&asset.content, spec.normalized_from_asset);
    let cams = spec.views.cameras();
    cams.par_iter().enumerate().try_for_each(|(i, cam)| {
        let img = render_view(&content, cam, &spec.render, &asset.path)?;
        let name = image_name(i);
        write_file(&root, dir, &name, &encode_png(&img, &dir.join(&name))?)?;
        on_view();
        Ok::<(), ViewsError>(())
    })?;

    let test = holdout_indices(cams.len(), spec.holdout);
    let train: Vec<usize> = (0..cams.len()).filter(|i| !test.contains(i)).collect();
    let k = spec.views.intrinsics();
    let frame = |i: usize, with_ext: bool| {
        let name = image_name(i);
        let file_path = if with_ext {
            name
        } else {
            format!("./{}", name.trim_end_matches(".png"))
        };
        json!({ "file_path": file_path, "transform_matrix": rows(cams[i].to_nerfstudio()) })
    };
    let fov_x = 2.0 * (0.5 * k.width as f32 / k.fx).atan();
    let header = |frames: Vec<Value>| {
        json!({
            "camera_model": "OPENCV",
            "fl_x": k.fx, "fl_y": k.fy, "cx": k.cx, "cy": k.cy,
            "w": k.width, "h": k.height,
            "k1": 0.0, "k2": 0.0, "p1": 0.0, "p2": 0.0,
            "camera_angle_x": fov_x,
            "frames": frames,
        })
    };
    let names = |idx: &[usize]| idx.iter().map(|&i| image_name(i)).collect::<Vec<_>>();
    let mut smalpets = spec.notes.clone();
    smalpets.insert("version".into(), json!(1));
    smalpets.insert(
        "normalized_from_asset".into(),
        rows(spec.normalized_from_asset),
    );
    smalpets.insert("source".into(), json!(asset.path.display().to_string()));
    smalpets.insert("test_indices".into(), json!(test));
    smalpets.insert("radius".into(), json!(spec.views.radius));
    smalpets.insert("fov_y_deg".into(), json!(spec.views.fov_y_deg));
    let mut all = header((0..cams.len()).map(|i| frame(i, true)).collect());
    all["train_filenames"] = json!(names(&train));
    all["val_filenames"] = json!(names(&test));
    all["test_filenames"] = json!(names(&test));
    all["smalpets"] = Value::Object(smalpets);
    let files = [
        ("transforms.json", all),
        (
            "transforms_train.json",
            header(train.iter().map(|&i| frame(i, false)).collect()),
        ),
        (
            "transforms_test.json",
            header(test.iter().map(|&i| frame(i, false)).collect()),
        ),
    ];
    for (name, v) in files {
        let text = serde_json::to_string_pretty(&v).expect("JSON values serialise");
        write_file(&root, dir, name, text.as_bytes())?;
    }
    Ok(staged.commit()?)
}

/// The 4×4 matrix of a JSON array of 4 rows.
fn mat4_from_rows(v: &Value) -> Option<Mat4> {
    let rows = v.as_array().filter(|r| r.len() == 4)?;
    let mut m = [[0.0f32; 4]; 4];
    for (r, row) in rows.iter().enumerate() {
        let row = row.as_array().filter(|x| x.len() == 4)?;
        for (c, x) in row.iter().enumerate() {
            m[r][c] = x.as_f64()? as f32;
        }
    }
    Some(Mat4::from_cols_array_2d(&m).transpose())
}

/// Reads a dataset folder written by [`write_dataset`] (or any nerfstudio-style
/// `transforms.json` with global or per-frame pinhole intrinsics). The split comes from
/// `smalpets.test_indices`, else `test_filenames`, else everything is training data.
pub fn read_dataset(dir: impl AsRef<Path>) -> Result<Dataset, ViewsError> {
    let dir = dir.as_ref();
    let tpath = dir.join("transforms.json");
    let bad = |problem: String| ViewsError::Dataset {
        path: tpath.clone(),
        problem,
    };
    let text = std::fs::read_to_string(&tpath).map_err(|source| ViewsError::Read {
        path: tpath.clone(),
        source,
    })?;
    let v: Value = serde_json::from_str(&text).map_err(|e| bad(format!("invalid JSON: {e}")))?;
    let num = |o: &Value, key: &str| o.get(key).and_then(Value::as_f64).map(|x| x as f32);
    let intrinsics = |o: &Value| -> Option<Intrinsics> {
        let (w, h) = (num(o, "w")?, num(o, "h")?);
        let fx = num(o, "fl_x")
            .or_else(|| num(o, "camera_angle_x").map(|a| 0.5 * w / (0.5 * a).tan()))?;
        Some(Intrinsics {
            fx,
            fy: num(o, "fl_y").unwrap_or(fx),
            cx: num(o, "cx").unwrap_or(0.5 * w),
            cy: num(o, "cy").unwrap_or(0.5 * h),
            width: w as u32,
            height: h as u32,
        })
    };
    let global = intrinsics(&v);
    let frames = v
        .get("frames")
        .and_then(Value::as_array)
        .ok_or_else(|| bad("it has no \"frames\" list".into()))?;
    let mut cameras = Vec::with_capacity(frames.len());
    let mut files = Vec::with_capacity(frames.len());
    for (i, f) in frames.iter().enumerate() {
        let k = intrinsics(f)
            .or(global)
            .ok_or_else(|| bad(format!("frame {i} has no intrinsics (fl_x, w, h)")))?;
        let m = f
            .get("transform_matrix")
            .and_then(mat4_from_rows)
            .ok_or_else(|| bad(format!("frame {i} has no 4×4 transform_matrix")))?;
        cameras.push(Camera::from_nerfstudio(k, m));
        let fp = f
            .get("file_path")
            .and_then(Value::as_str)
            .ok_or_else(|| bad(format!("frame {i} has no file_path")))?;
        let mut p = dir.join(fp);
        if p.extension().is_none() {
            p.set_extension("png");
        }
        files.push((fp.to_string(), p));
    }
    let images = files
        .par_iter()
        .map(|(_, p)| {
            image::open(p)
                .map(|im| im.to_rgba8())
                .map_err(|e| ViewsError::Dataset {
                    path: p.clone(),
                    problem: format!("the image cannot be read: {e}"),
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    for (i, (img, cam)) in images.iter().zip(&cameras).enumerate() {
        if (img.width(), img.height()) != (cam.width(), cam.height()) {
            return Err(bad(format!(
                "frame {i}'s image size differs from its intrinsics"
            )));
        }
    }
    let sp = v.get("smalpets");
    let test: Vec<usize> = match sp
        .and_then(|s| s.get("test_indices"))
        .and_then(Value::as_array)
    {
        Some(a) => a
            .iter()
            .filter_map(Value::as_u64)
            .map(|x| x as usize)
            .filter(|&x| x < frames.len())
            .collect(),
        None => match v.get("test_filenames").and_then(Value::as_array) {
            Some(names) => files
                .iter()
                .enumerate()
                .filter(|(_, (fp, _))| names.iter().any(|n| n.as_str() == Some(fp)))
                .map(|(i, _)| i)
                .collect(),
            None => Vec::new(),
        },
    };
    let train = (0..frames.len()).filter(|i| !test.contains(i)).collect();
    Ok(Dataset {
        cameras,
        images,
        train,
        test,
        normalized_from_asset: sp
            .and_then(|s| s.get("normalized_from_asset"))
            .and_then(mat4_from_rows),
    })
}

/// The 8-view contact sheet: a ring of views at 20° elevation starting in front of the
/// asset (+x) and turning towards its left (+y), far enough to see the whole asset, 4 × 2 tiles of `tile` pixels over a light checkerboard (so transparency and
/// coverage show), first row front → right side → back → left side.
/// `content_normalized` is already in the normalised frame; `path` names it in errors.
pub fn contact_sheet(
    content_normalized: &AssetContent,
    views: &ViewSphere,
    tile: u32,
    opts: &MeshRenderOptions,
    path: &Path,
) -> Result<RgbaImage, ViewsError> {
    // Far enough that the whole unit sphere fits the frame, whatever the dataset radius.
    let fit = 1.05 / (0.5 * views.fov_y_deg.to_radians()).sin();
    let vs = ViewSphere {
        size: tile,
        radius: views.radius.max(fit),
        ..*views
    };
    let cams = vs.ring(8, 20.0);
    let tiles = cams
        .par_iter()
        .map(|c| render_view(content_normalized, c, opts, path))
        .collect::<Result<Vec<_>, _>>()?;
    let mut sheet = RgbaImage::from_fn(4 * tile, 2 * tile, |x, y| {
        let v = if ((x / 16) + (y / 16)) % 2 == 0 {
            200
        } else {
            235
        };
        image::Rgba([v, v, v, 255])
    });
    for (i, t) in tiles.iter().enumerate() {
        let (ox, oy) = ((i as u32 % 4) * tile, (i as u32 / 4) * tile);
        for (x, y, p) in t.enumerate_pixels() {
            let a = p[3] as u32;
            let dst = sheet.get_pixel_mut(ox + x, oy + y);
            for c in 0..3 {
                dst[c] = ((p[c] as u32 * a + dst[c] as u32 * (255 - a)) / 255) as u8;
            }
        }
    }
    Ok(sheet)
}

/// Width and height of the mask's bounding box as fractions of the frame (None when
/// nothing is covered): used by tests and reports to check that the animal fills a sensible part of each view.
pub fn mask_extent(img: &RgbaImage) -> Option<(f32, f32)> {
    let mut lo = (u32::MAX, u32::MAX);
    let mut hi = (0, 0);
    for (x, y, p) in img.enumerate_pixels() {
        if p[3] > 0 {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
    }
    (lo.0 <= hi.0).then(|| {
        (
            (hi.0 - lo.0 + 1) as f32 / img.width() as f32,
            (hi.1 - lo.1 + 1) as f32 / img.height() as f32,
        )
    })
}
