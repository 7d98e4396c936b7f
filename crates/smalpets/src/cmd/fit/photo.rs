//! `smalpets fit --image PHOTO`: the weight-free stand-in for image-to-3D (DESIGN.md
//! "What replaces the GPU generative models"). The photo's foreground, a SMAL body
//! fitted to its silhouette, the photo painted onto that body as `proxy.glb`; the fit
//! then continues on the proxy as `smalpets fit --asset proxy.glb` would, except that
//! the proxy's up and forward axes are known, not guessed (a sitting or lying body
//! fools the guess). At
//! the end the avatar is rendered back through the photo's camera and scored against
//! the photo.
//!
//! Extra outputs: `mask.png` (the foreground), `fit.png` (the fitted body over the
//! photo, the mask's outline in red), `proxy.glb`, `photo_view.png` (photo | avatar at
//! the input camera), `turntable.png` (eight views around the avatar) and the `photo`
//! object of `report.json`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use glam::{Affine3A, Mat4, Quat, Vec3};
use image::{GrayImage, RgbaImage};
use serde_json::{Value, json};
use smalpets_core::camera::{Camera, Intrinsics};
use smalpets_photo::camera::{at_resolution, photo_camera};
use smalpets_photo::keypoints::read_keypoints;
use smalpets_photo::overlay::{fit_overlay, mask_iou, score_view};
use smalpets_photo::proxy::{Proxy, build_proxy};
use smalpets_photo::segment::{Rect, foreground};
use smalpets_photo::silhouette_fit::{FitSchedule, fit_body};
use smalpets_raster::{Rasterizer, RenderOptions};
use smalpets_smal::BodyModel;
use smalpets_splat::Gaussians;
use smalpets_views::orient::SignedAxis;
use smalpets_views::{Lighting, Mesh, MeshRenderOptions, render_mesh};

use crate::cmd::model::mesh_out::write_coloured_glb;
use crate::cmd::model::render::write_png;

/// The proxy GLB's axes after import: the SMAL frame (z up, x forward) under the GLB
/// writer's −90° node rotation about x, i.e. glTF's +y up and +x forward.
pub const PROXY_UP: SignedAxis = SignedAxis::new(1, true);
pub const PROXY_FORWARD: SignedAxis = SignedAxis::new(0, true);

/// Subdivision levels of the proxy: two bring the built-in body's faces to about a
/// pixel of a 500 px photo.
const PROXY_LEVELS: usize = 2;
/// Longest side of the renders that score the avatar against the photo.
const SCORE_SIZE: u32 = 512;

/// The photo input of `smalpets fit`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PhotoArgs {
    /// A photo of one animal (PNG with alpha, or any photo with --mask, or a photo for
    /// automatic segmentation): a textured body proxy is made from it first.
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// The animal's mask for --image, of the photo's size: grey (≥ 128 = animal), or a
    /// cut-out whose alpha is the mask.
    #[arg(long, requires = "image")]
    pub mask: Option<PathBuf>,
    /// A rectangle x,y,w,h (pixels) around the animal, seeding automatic segmentation.
    #[arg(long, requires = "image", value_parser = parse_rect)]
    pub rect: Option<Rect>,
    /// 2D keypoints for --image (StanfordExtra / SMALify JSON), extra terms of the body fit.
    #[arg(long, requires = "image")]
    pub keypoints: Option<PathBuf>,
    /// Re-pose the body fitted to --image to the neutral standing pose before texturing
    /// and training (animations then start from a clean rest pose).
    #[arg(long, requires = "image")]
    pub canonical: bool,
}

fn parse_rect(s: &str) -> Result<Rect, String> {
    s.parse()
        .map_err(|e: smalpets_photo::PhotoError| e.to_string())
}

/// What the photo stage made, kept for scoring the avatar at the end.
pub struct Prepared {
    /// The textured proxy asset the fit continues on.
    pub proxy_path: PathBuf,
    camera: Camera,
    photo: RgbaImage,
    mask: GrayImage,
    proxy: Proxy,
    canonical: bool,
    report: Value,
}

fn read_image(path: &Path, what: &str) -> anyhow::Result<image::DynamicImage> {
    image::ImageReader::open(path)
        .with_context(|| format!("{}: cannot open the {what}", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("{}: cannot read the {what}", path.display()))?
        .decode()
        .map_err(|e| {
            anyhow::anyhow!(
                "{}: the {what} is not a readable image ({e})",
                path.display()
            )
        })
}

/// A mask image as grey levels: its alpha channel when it has a real one (a cut-out,
/// as background removers write), else its brightness.
fn mask_of(img: image::DynamicImage) -> GrayImage {
    if img.color().has_alpha() {
        let rgba = img.to_rgba8();
        if rgba.pixels().any(|p| p[3] != 255) {
            return GrayImage::from_fn(rgba.width(), rgba.height(), |x, y| {
                image::Luma([rgba.get_pixel(x, y)[3]])
            });
        }
    }
    img.to_luma8()
}

/// Foreground, body fit, texture and proxy of `a.image`, written into `root`.
pub fn prepare(
    a: &PhotoArgs,
    model: &BodyModel,
    family: &str,
    preset: smalpets_fit::options::Preset,
    root: &Path,
    quiet: bool,
) -> anyhow::Result<Prepared> {
    let path = a.image.as_ref().expect("prepare is called with --image");
    let start = Instant::now();
    let photo = read_image(path, "photo")?.to_rgba8();
    let given = match &a.mask {
        Some(m) => Some(mask_of(read_image(m, "mask")?)),
        None => None,
    };
    let fg = foreground(&photo, given.as_ref(), a.rect, path)?;
    let mask = fg.mask;
    write_png(
        &root.join("mask.png"),
        &image::DynamicImage::ImageLuma8(mask.clone()).to_rgba8(),
    )?;
    let keypoints = match &a.keypoints {
        Some(k) => read_keypoints(k, model)?,
        None => Vec::new(),
    };
    let segment_s = start.elapsed().as_secs_f64();

    let t = Instant::now();
    let camera = photo_camera(photo.width(), photo.height());
    let family_opt = model.family(family).map(|_| family);
    let schedule = FitSchedule::for_preset(preset);
    let fit = fit_body(model, &camera, &mask, family_opt, &keypoints, &schedule)?;
    let fit_s = t.elapsed().as_secs_f64();

    let score_cam = at_resolution(&camera, SCORE_SIZE.min(photo.width().max(photo.height())));
    let (_, small_mask) = resized(&photo, &mask, &score_cam);
    let body_img = render_body(&fit.verts, &model.faces, &camera);
    let body_small = render_body(&fit.verts, &model.faces, &score_cam);
    let alpha: Vec<f32> = body_small.pixels().map(|p| p[3] as f32 / 255.0).collect();
    let body_iou = mask_iou(&alpha, &small_mask);
    write_png(
        &root.join("fit.png"),
        &fit_overlay(&photo, &mask, &body_img),
    )?;

    let t = Instant::now();
    let proxy = build_proxy(
        model,
        &fit,
        &camera,
        &photo,
        &mask,
        a.canonical,
        PROXY_LEVELS,
    )?;
    let proxy_path = root.join("proxy.glb");
    write_coloured_glb(&proxy_path, &proxy.verts, &proxy.faces, &proxy.colours)?;
    let texture_s = t.elapsed().as_secs_f64();
    if !quiet {
        eprintln!(
            "photo: {:?} foreground, body fit IoU {body_iou:.3} (heading {}°, from {}) in {fit_s:.1} s; proxy of {} vertices ({} seen, {} mirrored, {} diffused)",
            fg.method,
            fit.heading_deg,
            fit.start_pose,
            proxy.verts.len() / 3,
            proxy.texture.seen,
            proxy.texture.mirrored,
            proxy.texture.diffused
        );
    }
    let report = json!({
        "image": path.display().to_string(),
        "foreground": format!("{:?}", fg.method),
        "mask_fraction": mask.pixels().filter(|p| p[0] >= 128).count() as f64 / (mask.width() * mask.height()) as f64,
        "iou": body_iou,
        "fit_iou_coverage": fit.iou,
        "heading_deg": fit.heading_deg,
        "start_pose": fit.start_pose,
        "hypotheses": fit.hypotheses,
        "schedule": schedule,
        "keypoints": keypoints.len(),
        "canonical": a.canonical,
        "params": fit.params,
        "texture": {
            "vertices": proxy.verts.len() / 3,
            "seen": proxy.texture.seen,
            "mirrored": proxy.texture.mirrored,
            "diffused": proxy.texture.diffused,
        },
        "times_s": { "foreground": segment_s, "body_fit": fit_s, "texture": texture_s },
    });
    Ok(Prepared {
        proxy_path,
        camera,
        photo,
        mask,
        proxy,
        canonical: a.canonical,
        report,
    })
}

/// The photo and mask at the size of `camera`.
fn resized(photo: &RgbaImage, mask: &GrayImage, camera: &Camera) -> (RgbaImage, GrayImage) {
    let (w, h) = (camera.width(), camera.height());
    let f = image::imageops::FilterType::Triangle;
    let p = image::imageops::resize(photo, w, h, f);
    let m = image::imageops::resize(mask, w, h, f);
    (p, m)
}

/// The posed body (camera space) shaded over transparency, through `camera`.
fn render_body(verts: &[f32], faces: &[[u32; 3]], camera: &Camera) -> RgbaImage {
    let pos: Vec<Vec3> = verts.chunks_exact(3).map(Vec3::from_slice).collect();
    let mesh = Mesh::from_triangles(pos, faces.to_vec(), [0.2, 0.45, 0.9, 1.0]);
    let opts = MeshRenderOptions {
        lighting: Lighting::Lambert,
        ..Default::default()
    };
    render_mesh(&mesh, camera, &opts)
}

/// Scores the avatar's Gaussians (`avatar`, in the dataset's normalised frame) at the
/// photo's camera, writes `photo_view.png` and `turntable.png`, and returns the
/// `photo` object of report.json.
pub fn finish(
    prep: Prepared,
    normalized_from_asset: Option<Mat4>,
    avatar: &Gaussians,
    root: &Path,
) -> anyhow::Result<Value> {
    let mut report = prep.report;
    let m = normalized_from_asset
        .context("the proxy's views dataset does not record its normalisation")?;
    // The GLB writer turns the SMAL frame into glTF's y-up by a −90° node rotation
    // about x; the views step then normalises the imported asset by `m`.
    let asset_from_proxy = Affine3A::from_quat(Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2));
    let camera_from_normalized = prep.proxy.camera_from_proxy
        * asset_from_proxy.inverse()
        * Affine3A::from_mat4(m.inverse());
    let size = SCORE_SIZE.min(prep.photo.width().max(prep.photo.height()));
    let cam = Camera {
        camera_from_world: camera_from_normalized,
        ..at_resolution(&prep.camera, size)
    };
    let (photo, mask) = resized(&prep.photo, &prep.mask, &cam);
    let mut raster = Rasterizer::default();
    let out = raster.render(avatar, &cam, &RenderOptions::default())?;
    let score = score_view(&out.rgb, &out.alpha, &photo, &mask);
    let (w, h) = (cam.width(), cam.height());
    let mut sheet = RgbaImage::from_pixel(2 * w, h, image::Rgba([255; 4]));
    image::imageops::overlay(&mut sheet, &photo, 0, 0);
    image::imageops::overlay(
        &mut sheet,
        &over_white(&out.rgb, &out.alpha, w, h),
        w as i64,
        0,
    );
    write_png(&root.join("photo_view.png"), &sheet)?;
    write_png(
        &root.join("turntable.png"),
        &turntable(avatar, &mut raster, 8, 192)?,
    )?;
    report["avatar_at_input_view"] = if prep.canonical {
        json!({ "skipped": "--canonical re-poses the avatar, so it no longer matches the photo's pose" })
    } else {
        json!(score)
    };
    Ok(report)
}

fn over_white(rgb: &[f32], alpha: &[f32], w: u32, h: u32) -> RgbaImage {
    RgbaImage::from_fn(w, h, |x, y| {
        let i = (y * w + x) as usize;
        let c =
            |k: usize| ((rgb[3 * i + k] + 1.0 - alpha[i]).clamp(0.0, 1.0) * 255.0).round() as u8;
        image::Rgba([c(0), c(1), c(2), 255])
    })
}

/// `count` views around the avatar (normalised frame: z up, unit sphere) at 15°
/// elevation, side by side.
fn turntable(
    g: &Gaussians,
    raster: &mut Rasterizer,
    count: u32,
    size: u32,
) -> anyhow::Result<RgbaImage> {
    let k = Intrinsics::from_fov_y(40f32.to_radians(), size, size);
    let mut strip = RgbaImage::from_pixel(count * size, size, image::Rgba([255; 4]));
    let el = 15f32.to_radians();
    for i in 0..count {
        let az = i as f32 / count as f32 * std::f32::consts::TAU;
        let eye = 3.0 * Vec3::new(az.cos() * el.cos(), az.sin() * el.cos(), el.sin());
        let cam = Camera::look_at(k, eye, Vec3::ZERO, Vec3::Z);
        let out = raster.render(g, &cam, &RenderOptions::default())?;
        let img = over_white(&out.rgb, &out.alpha, size, size);
        image::imageops::overlay(&mut strip, &img, (i * size) as i64, 0);
    }
    Ok(strip)
}
