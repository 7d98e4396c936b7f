//! `smalpets fit --image PHOTO`: the weight-free stand-in for image-to-3D (DESIGN.md
//! "What replaces the GPU generative models"). The photo's foreground, a SMAL body
//! fitted to its silhouette, the photo painted onto that body as `proxy.glb`; the fit
//! then continues on the proxy as `smalpets fit --asset proxy.glb` would, except that
//! the proxy's up and forward axes are known, not guessed (a sitting or lying body
//! fools the guess), and its body is known too: the fit keeps the photo's body
//! ([`Prepared::initial_body`]) instead of registering one, and the photo itself joins
//! the proxy's views as one more training view ([`Prepared::input_view`]). At the end
//! the avatar and the proxy are rendered back through the photo's camera and scored
//! against the photo (a training view, so this scores how well the avatar reproduces
//! the photo, not how it generalises: the held-out views of the report do that).
//!
//! Extra outputs: `mask.png` (the foreground), `fit.png` (the fitted body over the
//! photo, the mask's outline in red), `proxy.glb`, `photo_view.png` (photo | proxy |
//! avatar at the input camera, in the animal's box) and the `photo` object of
//! `report.json`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use glam::{Affine3A, Mat4, Quat, Vec3};
use image::{GrayImage, RgbaImage};
use serde_json::{Value, json};
use smalpets_core::camera::{Camera, scaled_to_long_side};
use smalpets_models::SaliencyNet;
use smalpets_models::detect::Detector;
use smalpets_models::store::HOW_TO_INSTALL;
use smalpets_photo::camera::{animal_box, at_resolution, cropped, photo_camera};
use smalpets_photo::keypoints::read_keypoints;
use smalpets_photo::overlay::{fit_overlay, mask_iou, score_view};
use smalpets_photo::proxy::{Proxy, build_proxy, moved};
use smalpets_photo::segment::{Foreground, ForegroundMethod, Rect, foreground};
use smalpets_photo::silhouette_fit::{FitSchedule, fit_body};
use smalpets_raster::{Rasterizer, RenderOptions};
use smalpets_smal::{BodyModel, BodyParams};
use smalpets_splat::Gaussians;
use smalpets_views::dataset::{render_view, transformed};
use smalpets_views::orient::SignedAxis;
use smalpets_views::{AssetContent, Lighting, Mesh, MeshRenderOptions, load_asset, render_mesh};

use crate::events::{Event, Events};
use crate::mesh_out::write_coloured_glb;
use crate::picture::write_png;

/// The proxy GLB's axes after import: the SMAL frame (z up, x forward) under the GLB
/// writer's −90° node rotation about x, i.e. glTF's +y up and +x forward.
pub const PROXY_UP: SignedAxis = SignedAxis::new(1, true);
pub const PROXY_FORWARD: SignedAxis = SignedAxis::new(0, true);

/// Subdivision levels of the proxy: two bring the built-in body's faces to about a
/// pixel of a 500 px photo.
const PROXY_LEVELS: usize = 2;
/// How many of the training views' draws the photo's own view gets: 8 beside the
/// proxy's 88 training views, so about one step in twelve learns from the photo.
pub const PHOTO_VIEW_WEIGHT: usize = 8;
/// Longest side of the body-fit score (whole photo) and of `photo_view.png` (the animal's box).
const SCORE_SIZE: u32 = 512;

/// A photo to fit, and what is known of it (`smalpets fit --image` and its flags).
#[derive(Debug, Clone, Default)]
pub struct PhotoInput {
    /// A photo of one animal (PNG with alpha, or any photo with a mask, or a photo for
    /// automatic segmentation).
    pub image: PathBuf,
    /// The animal's mask, of the photo's size: grey (≥ 128 = animal), or a cut-out
    /// whose alpha is the mask.
    pub mask: Option<PathBuf>,
    /// A rectangle around the animal, seeding automatic segmentation.
    pub rect: Option<Rect>,
    /// 2D keypoints (StanfordExtra / SMALify JSON), extra terms of the body fit.
    pub keypoints: Option<PathBuf>,
    /// The salient-object model (ONNX); default: the installed one, else the graph cut alone.
    pub seg_model: Option<PathBuf>,
    /// Re-pose the photo's body to the neutral standing pose before texturing.
    pub canonical: bool,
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
    /// The posture the photo's body was fitted in (`stand` when `--canonical`
    /// re-posed it).
    pub posture: String,
    report: Value,
}

pub fn read_image(path: &Path, what: &str) -> anyhow::Result<image::DynamicImage> {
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
pub fn mask_of(img: image::DynamicImage) -> GrayImage {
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
    a: &PhotoInput,
    model: &BodyModel,
    family: &str,
    preset: smalpets_fit::options::Preset,
    root: &Path,
    on: Events,
) -> anyhow::Result<Prepared> {
    let path = &a.image;
    let start = Instant::now();
    let (photo, fg) = segmented(
        path,
        "photo",
        a.mask.as_deref(),
        a.rect,
        a.seg_model.as_deref(),
    )?;
    // Said after the photo passed its checks, so a bad photo still fails in one line.
    if matches!(fg.method, ForegroundMethod::Auto { learned: false, .. }) {
        on(Event::Note(format!("photo: {HOW_TO_INSTALL}")));
    }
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
    on(Event::Note(format!(
        "photo: foreground from {}, body fit IoU {body_iou:.3} (heading {}°, from {}) in {fit_s:.1} s; proxy of {} vertices ({} seen, {} mirrored, {} diffused)",
        fg.method.label(),
        fit.heading_deg,
        fit.start_pose,
        proxy.verts.len() / 3,
        proxy.texture.seen,
        proxy.texture.mirrored,
        proxy.texture.diffused
    )));
    if matches!(fg.method, ForegroundMethod::Auto { rect: false, .. }) {
        on(Event::Note(
            "photo: the foreground was found automatically; if the red outline in fit.png is not the animal, pass --rect x,y,w,h around it or --mask".into(),
        ));
    }
    let report = json!({
        "image": path.display().to_string(),
        "foreground": fg.method.label(),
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
        posture: if a.canonical {
            "stand".into()
        } else {
            fit.start_pose.clone()
        },
        report,
    })
}

/// The photo at `path` (named `what` in errors) and its foreground: the mask file when
/// given, else automatic segmentation inside `rect` with the `seg_model` network (or
/// the installed one).
pub fn segmented(
    path: &Path,
    what: &str,
    mask: Option<&Path>,
    rect: Option<Rect>,
    seg_model: Option<&Path>,
) -> anyhow::Result<(RgbaImage, Foreground)> {
    let photo = read_image(path, what)?.to_rgba8();
    let given = match mask {
        Some(m) => Some(mask_of(read_image(m, "mask")?)),
        None => None,
    };
    let (nets, detector) = if given.is_none() {
        (saliency_nets(seg_model)?, Detector::installed()?)
    } else {
        (Vec::new(), None)
    };
    let fg = foreground(&photo, given.as_ref(), rect, &nets, detector.as_ref(), path)?;
    Ok((photo, fg))
}

/// The salient-object networks automatic segmentation fuses with its graph cut: the file
/// given, else every installed model of the ensemble; empty when there is none.
pub fn saliency_nets(file: Option<&Path>) -> anyhow::Result<Vec<SaliencyNet>> {
    if let Some(f) = file {
        return Ok(vec![SaliencyNet::from_file(f)?]);
    }
    Ok(SaliencyNet::ensemble()?)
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

/// The GLB writer turns the SMAL frame into glTF's y-up by a −90° node rotation about
/// x; the views step imports the proxy with it applied.
fn asset_from_proxy() -> Affine3A {
    Affine3A::from_quat(Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2))
}

impl Prepared {
    /// The body the proxy was made from, in the frame of its views dataset
    /// (`normalized_from_asset`, recorded by the views step): the body the fit on the
    /// proxy keeps, instead of registering one from scratch.
    pub fn initial_body(&self, normalized_from_asset: Mat4) -> BodyParams {
        let m = Affine3A::from_mat4(normalized_from_asset) * asset_from_proxy();
        moved(&self.proxy.params, m)
    }

    /// The photo's camera pose in the views dataset's frame (the views step normalised
    /// the imported proxy by `normalized_from_asset`).
    fn camera_from_normalized(&self, normalized_from_asset: Mat4) -> Affine3A {
        self.proxy.camera_from_proxy
            * asset_from_proxy().inverse()
            * Affine3A::from_mat4(normalized_from_asset.inverse())
    }

    /// The animal's box in the photo: what the input view sees and is scored in.
    fn animal_box(&self) -> (u32, u32, u32, u32) {
        animal_box(&self.mask, BOX_MARGIN)
    }

    /// The photo itself as a training view: cropped to the animal's box, the mask as its
    /// alpha, through the photo's camera in the dataset's frame. The proxy's views
    /// teach the avatar its shape all round; this one teaches it the animal's real look
    /// from the one viewpoint a photo has, which the proxy only approximates.
    pub fn input_view(&self, normalized_from_asset: Mat4) -> (Camera, RgbaImage) {
        let bx = self.animal_box();
        let cam = Camera {
            camera_from_world: self.camera_from_normalized(normalized_from_asset),
            ..cropped(&self.camera, bx, (bx.2, bx.3))
        };
        let (x0, y0, w, h) = bx;
        let img = RgbaImage::from_fn(w, h, |x, y| {
            let [r, g, b, _] = self.photo.get_pixel(x0 + x, y0 + y).0;
            image::Rgba([r, g, b, self.mask.get_pixel(x0 + x, y0 + y)[0]])
        });
        (cam, img)
    }
}

/// Margin of the animal's box around the mask, as a share of the mask's size per side.
const BOX_MARGIN: f32 = 0.1;

/// The photo, the proxy and the avatar through the photo's camera, cropped to the
/// animal's box and scaled so its long side has `long_side` pixels: the photo and mask
/// cropped and resized, the two renders as premultiplied RGB and coverage.
struct InputView {
    photo: RgbaImage,
    mask: GrayImage,
    proxy: (Vec<f32>, Vec<f32>),
    avatar: (Vec<f32>, Vec<f32>),
}

impl InputView {
    fn render(
        prep: &Prepared,
        proxy: &AssetContent,
        avatar: &Gaussians,
        camera_from_normalized: Affine3A,
        long_side: u32,
        raster: &mut Rasterizer,
    ) -> anyhow::Result<Self> {
        let bx @ (x0, y0, cw, ch) = prep.animal_box();
        let (w, h) = scaled_to_long_side(cw, ch, long_side);
        let cam = Camera {
            camera_from_world: camera_from_normalized,
            ..cropped(&prep.camera, bx, (w, h))
        };
        let f = image::imageops::FilterType::Triangle;
        let photo = image::imageops::crop_imm(&prep.photo, x0, y0, cw, ch).to_image();
        let photo = image::imageops::resize(&photo, w, h, f);
        let mask = image::imageops::crop_imm(&prep.mask, x0, y0, cw, ch).to_image();
        let mask = image::imageops::resize(&mask, w, h, f);
        let img = render_view(proxy, &cam, &MeshRenderOptions::default(), &prep.proxy_path)?;
        let alpha = |p: &image::Rgba<u8>| p[3] as f32 / 255.0;
        let proxy = (
            img.pixels()
                .flat_map(|p| [0, 1, 2].map(|c| p[c] as f32 / 255.0 * alpha(p)))
                .collect(),
            img.pixels().map(alpha).collect(),
        );
        let out = raster.render(avatar, &cam, &RenderOptions::default())?;
        Ok(Self {
            photo,
            mask,
            proxy,
            avatar: (out.rgb.clone(), out.alpha.clone()),
        })
    }

    /// Photo | proxy | avatar, over white, titled.
    fn sheet(&self) -> RgbaImage {
        let (w, h) = self.photo.dimensions();
        let mut sheet = RgbaImage::from_pixel(3 * w, h, image::Rgba([255; 4]));
        image::imageops::overlay(&mut sheet, &self.photo, 0, 0);
        for (k, (rgb, alpha)) in [&self.proxy, &self.avatar].into_iter().enumerate() {
            let img = over_white(rgb, alpha, w, h);
            image::imageops::overlay(&mut sheet, &img, (k as i64 + 1) * w as i64, 0);
        }
        crate::caption::titled(&sheet, &["photo", "proxy", "avatar"])
    }
}

/// Scores the avatar's Gaussians (`avatar`, in the dataset's normalised frame) and the
/// proxy (as the views step imported it) at the photo's camera, in the animal's box at
/// `train_size` pixels (the long side of the avatar's training views, which the animal
/// fills about as it fills its box: the resolution its Gaussians were made for; a
/// small animal in a large photo is not scored on a handful of pixels). Writes
/// `photo_view.png` (the same box at 512 px), and returns the
/// `photo` object of report.json.
pub fn finish(
    prep: Prepared,
    normalized_from_asset: Option<Mat4>,
    avatar: &Gaussians,
    train_size: u32,
    root: &Path,
) -> anyhow::Result<Value> {
    let m = normalized_from_asset
        .context("the proxy's views dataset does not record its normalisation")?;
    let camera_from_normalized = prep.camera_from_normalized(m);
    let proxy = transformed(
        &load_asset(&prep.proxy_path, &Default::default())?.content,
        m,
    );
    let mut raster = Rasterizer::default();
    let mut at = |size: u32| {
        InputView::render(
            &prep,
            &proxy,
            avatar,
            camera_from_normalized,
            size,
            &mut raster,
        )
    };
    let scored = at(train_size)?;
    write_png(&root.join("photo_view.png"), &at(SCORE_SIZE)?.sheet())?;
    write_avatar_mask(&prep, avatar, camera_from_normalized, &mut raster, root)?;
    let score = |(rgb, alpha): &(Vec<f32>, Vec<f32>)| {
        json!(score_view(rgb, alpha, &scored.photo, &scored.mask))
    };
    let bx = prep.animal_box();
    let mut report = prep.report;
    (
        report["avatar_at_input_view"],
        report["proxy_at_input_view"],
    ) = if prep.canonical {
        let skip = json!({ "skipped": "--canonical re-poses the avatar, so it no longer matches the photo's pose" });
        (skip.clone(), skip)
    } else {
        (score(&scored.avatar), score(&scored.proxy))
    };
    report["input_view_box"] = json!({
        "box": bx,
        "scored_size": [scored.photo.width(), scored.photo.height()],
        "training_view_weight": PHOTO_VIEW_WEIGHT,
    });
    Ok(report)
}

/// `avatar_mask.png`: the avatar's silhouette (coverage ≥ ½) through the photo's own
/// camera at the photo's size, for scoring the avatar against a mask drawn by a person
/// rather than against the program's own.
fn write_avatar_mask(
    prep: &Prepared,
    avatar: &Gaussians,
    camera_from_normalized: Affine3A,
    raster: &mut Rasterizer,
    root: &Path,
) -> anyhow::Result<()> {
    let cam = Camera {
        camera_from_world: camera_from_normalized,
        ..prep.camera
    };
    let out = raster.render(avatar, &cam, &RenderOptions::default())?;
    let (w, h) = (cam.width(), cam.height());
    let mask = GrayImage::from_fn(w, h, |x, y| {
        image::Luma([if out.alpha[(y * w + x) as usize] >= 0.5 {
            255
        } else {
            0
        }])
    });
    write_png(
        &root.join("avatar_mask.png"),
        &image::DynamicImage::ImageLuma8(mask).to_rgba8(),
    )
}

fn over_white(rgb: &[f32], alpha: &[f32], w: u32, h: u32) -> RgbaImage {
    RgbaImage::from_fn(w, h, |x, y| {
        let i = (y * w + x) as usize;
        let c =
            |k: usize| ((rgb[3 * i + k] + 1.0 - alpha[i]).clamp(0.0, 1.0) * 255.0).round() as u8;
        image::Rgba([c(0), c(1), c(2), 255])
    })
}
