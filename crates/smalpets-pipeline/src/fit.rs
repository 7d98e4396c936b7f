//! The whole fit (DESIGN.md "Pipeline"): an asset, a views folder or a photo in, an
//! avatar folder out, in named steps: `photo` (for a photo: its foreground, body and
//! textured proxy), `views` (the asset's pseudo-ground-truth dataset), `fit`
//! (registration, Stage I, Stage II), `bake` (face skinning and the avatar file),
//! `check` (every library motion against the animation bounds) and `outputs` (report,
//! previews, turntable, body mesh).
//!
//! The output folder is staged under a temporary name and renamed when complete, so a
//! failed or cancelled fit leaves nothing, and a folder that exists is a finished avatar.
//!
//! Folder contents: `avatar.safetensors` (Gaussians + face skinning + fitted body),
//! `report.json` (registration, per-stage held-out PSNR/SSIM, curves, times, options),
//! `preview.png` (ground truth | Stage I | Stage II on held-out views), `body_fit.png`
//! (the fitted body over held-out views, each mask's outline in red), `body.glb` (the
//! fitted SMAL mesh), `turntable.gif` and, for an asset, the rendered `views/` dataset;
//! a photo adds the files of [`crate::photo`].

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use image::RgbaImage;
use serde_json::json;
use smalpets_core::atomic::StagedDir;
use smalpets_fit::data::TrainData;
use smalpets_fit::fit::{BodyStart, CheckpointSpec, FitOutcome, fit_from};
use smalpets_fit::options::FitOptions;
use smalpets_fit::register::StartPose;
use smalpets_raster::{Rasterizer, RenderOptions};
use smalpets_rig::avatar::{Avatar, ModelId};
use smalpets_rig::motion::{POSTURES, posture, start_pose};
use smalpets_rig::skinning::FaceSkinning;
use smalpets_smal::BodyModel;
use smalpets_splat::Gaussians;

use crate::events::{Cancel, Cancelled, Event, Events};
use crate::generators::{Generator, expect_output};
use crate::mesh_out::{MeshFormat, write_mesh};
use crate::phases::PhaseClock;
use crate::photo::{self, PhotoInput};
use crate::picture::write_png;
use crate::views::{ViewsSpec, render_views};

/// `turntable.gif`: two seconds circling the avatar, small enough to post or embed.
const TURNTABLE_SIZE: u32 = 256;
const TURNTABLE_FRAMES: usize = 48;
const TURNTABLE_FPS: f32 = 24.0;

/// Iterations between a fit's checkpoints, unless the request says otherwise.
pub const CHECKPOINT_EVERY: usize = 500;

/// What a fit starts from.
#[derive(Debug, Clone)]
pub enum FitInput {
    /// A 3D asset (.glb, .gltf, .obj, .ply, 3DGS .ply): its views are rendered first.
    Asset(PathBuf),
    /// A views folder (`smalpets views`, or any nerfstudio transforms.json).
    Views(PathBuf),
    /// One photo: a textured body proxy is made from it first.
    Photo(PhotoInput),
    /// One photo turned into a 3D asset by the user's own image-to-3D generator
    /// ([`crate::generators`]); the fit goes on with that asset.
    Generated {
        image: PathBuf,
        generator: Generator,
    },
}

impl FitInput {
    /// The file or folder it names.
    pub fn path(&self) -> &Path {
        match self {
            FitInput::Asset(p) | FitInput::Views(p) => p,
            FitInput::Photo(p) => &p.image,
            FitInput::Generated { image, .. } => image,
        }
    }
}

/// Everything a fit needs to know.
#[derive(Debug, Clone)]
pub struct FitRequest {
    pub input: FitInput,
    /// Shape family: its prior guides registration and the fit (cat, dog, horse, ...).
    pub family: String,
    pub options: FitOptions,
    /// Output folder (must not exist, or be empty).
    pub output: PathBuf,
    /// Save the fit's state every this-many iterations beside the output (0: never).
    pub checkpoint_every: usize,
    /// Continue from the checkpoint a killed fit left (same inputs and options).
    pub resume: bool,
    /// Where the body model came from, for the report.
    pub model_source: String,
}

/// What a finished fit wrote, in numbers a front end shows.
#[derive(Debug, Clone)]
pub struct FitSummary {
    /// The avatar folder.
    pub output: PathBuf,
    pub stage1_psnr: f32,
    pub stage2_psnr: f32,
    pub gaussians: usize,
    /// Registration found no convincing body, or a motion exceeded the animation bounds.
    pub poor_fit: bool,
    /// The whole `report.json`.
    pub report: serde_json::Value,
}

/// Runs the image-to-3D `generator` on `image` into `root/generated.EXT` (GLB unless the
/// config names another format) and checks that the asset it wrote can be read.
fn generate_asset(
    image: &Path,
    generator: &Generator,
    root: &Path,
    on: Events,
    cancel: &Cancel,
) -> anyhow::Result<PathBuf> {
    if !image.is_file() {
        bail!("{}: no such photo", image.display());
    }
    let image = std::path::absolute(image)
        .with_context(|| format!("{}: cannot resolve the path", image.display()))?;
    let name = format!("generated.{}", generator.ext.as_deref().unwrap_or("glb"));
    let out = root.join(&name);
    generator.run(
        &[
            ("input", &image.to_string_lossy()),
            ("output", &out.to_string_lossy()),
        ],
        root,
        on,
        cancel,
    )?;
    expect_output(generator, &out).map_err(|e| {
        anyhow::anyhow!(
            "{}",
            e.to_string().replace(&out.display().to_string(), &name)
        )
    })?;
    smalpets_views::load_asset(&out, &smalpets_views::ImportOptions::default()).map_err(|e| {
        anyhow::anyhow!(
            "generator `{}` wrote {name}, which is not a readable 3D asset: {}",
            generator.name,
            e.to_string().replace(&out.display().to_string(), &name)
        )
    })?;
    Ok(out)
}

/// The checkpoint of a fit into `output`: beside it, since the output folder itself only
/// appears when the fit is complete.
pub fn checkpoint_path(output: &Path) -> PathBuf {
    let mut name = output.file_name().unwrap_or_default().to_os_string();
    name.push(".checkpoint");
    output.with_file_name(name)
}

/// Runs the fit `req` describes on `model`, telling `on` what happens, until done or
/// `cancel` is raised (then the error is [`Cancelled`] and no folder is left).
pub fn fit_avatar(
    model: &BodyModel,
    req: &FitRequest,
    on: Events,
    cancel: &Cancel,
) -> anyhow::Result<FitSummary> {
    let opts = &req.options;
    opts.validate(model.num_joints())?;
    if model.family(&req.family).is_none() && !model.families.is_empty() {
        let known: Vec<&str> = model.families.iter().map(|f| f.name.as_str()).collect();
        bail!(
            "--family {}: the body model has no such family (it has {})",
            req.family,
            known.join(", ")
        );
    }
    let staged = StagedDir::new(&req.output)?;
    let root = staged.path().to_path_buf();
    let mut clock = PhaseClock::new();

    let photo = match &req.input {
        FitInput::Photo(p) => {
            clock.step("photo", on);
            Some(photo::prepare(
                p,
                model,
                &req.family,
                opts.preset,
                &root,
                on,
            )?)
        }
        _ => None,
    };
    cancel.check()?;
    let asset = match (&photo, &req.input) {
        (Some(p), _) => Some(p.proxy_path.clone()),
        (None, FitInput::Asset(a)) => Some(a.clone()),
        (None, FitInput::Generated { image, generator }) => {
            clock.step("generate", on);
            Some(generate_asset(image, generator, &root, on, cancel)?)
        }
        _ => None,
    };
    let views_dir = match (&asset, &req.input) {
        (Some(asset), _) => {
            clock.step("views", on);
            let dir = root.join("views");
            let mut views =
                ViewsSpec::for_fit(asset, &dir, opts.views_oversample * opts.image_size);
            if photo.is_some() {
                // The proxy is written in the body model's frame: no guessing needed.
                (views.up, views.forward) = (Some(photo::PROXY_UP), Some(photo::PROXY_FORWARD));
            }
            render_views(&views, on)?
        }
        (None, FitInput::Views(v)) => v.clone(),
        (None, _) => unreachable!("an asset or a photo gives an asset"),
    };
    cancel.check()?;
    let mut ds = smalpets_views::read_dataset(&views_dir)?;
    // The photo with the normalisation of its proxy's dataset: what maps the photo's
    // camera and body into the dataset's frame.
    let photo_in_dataset = photo.as_ref().zip(ds.normalized_from_asset);
    if let Some((p, m)) = photo_in_dataset {
        let (camera, image) = p.input_view(m);
        ds.cameras.push(camera);
        ds.images.push(image);
        let i = ds.cameras.len() - 1;
        ds.train
            .extend(std::iter::repeat_n(i, photo::PHOTO_VIEW_WEIGHT));
    }
    let data = TrainData::new(
        &ds.cameras,
        &ds.images,
        ds.train.clone(),
        ds.test.clone(),
        opts.image_size,
    );
    if data.views.iter().all(|v| v.alpha.iter().all(|&x| x < 0.5)) {
        bail!(
            "{}: no view shows any foreground (every mask is empty), so there is no animal to fit",
            views_dir.display()
        );
    }

    let checkpoint = CheckpointSpec {
        path: checkpoint_path(&req.output),
        every: req.checkpoint_every,
        resume: req.resume,
    };
    // Said once the checkpoint has been read (at the first progress event), so a bad
    // checkpoint gives the error alone.
    let mut announce = req.resume && checkpoint.path.exists();
    // A photo's proxy is the body fitted to the photo: the fit keeps that body. Other
    // assets are registered from standing, mid-stride, sitting and lying starts.
    let start = match photo_in_dataset {
        Some((p, m)) => BodyStart::Known(p.initial_body(m)),
        None => BodyStart::Search {
            poses: POSTURES
                .iter()
                .filter_map(|&name| {
                    let pose = start_pose(model, name)?;
                    Some(StartPose {
                        name: name.into(),
                        pose,
                    })
                })
                .collect(),
            up: Some(ds.up().to_array()),
        },
    };
    clock.step("fit", on);
    let out = fit_from(
        model,
        &data,
        opts,
        Some(&req.family),
        &start,
        Some(&checkpoint),
        &mut |p| {
            if std::mem::take(&mut announce) {
                on(Event::Note(format!(
                    "resuming from {}",
                    checkpoint.path.display()
                )));
            }
            on(Event::Train(p));
            if cancel.is_cancelled() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    )
    .map_err(|e| match e {
        smalpets_fit::FitError::Cancelled => anyhow::Error::new(Cancelled),
        e => e.into(),
    })?;
    // What the registered body is doing, read off its geometry as the avatar's posture
    // is (the fit crate knows no postures and names the start nearest by joint angle).
    let mut reg = out.report.registration.clone();
    if let Some(p) = posture::classify(model, &reg.params, ds.up()) {
        reg.pose = p.to_string();
    }
    let reg = &reg;
    {
        on(Event::Note(format!(
            "registration: orientation {:?} from the {} pose, found {}, silhouette IoU {:.3}{}",
            reg.orientation,
            reg.start_pose,
            reg.pose,
            reg.iou,
            if reg.poor_fit {
                " — POOR FIT: is this a quadruped? check preview.png"
            } else {
                ""
            }
        )));
    }

    let hug = &out.report.hug;
    if hug.iters > 0 {
        on(Event::Note(format!(
            "body drawn onto the Gaussians: {:.1}% of them farther than 0.02 body lengths, {:.1}% before",
            100.0 * hug.beyond_002_after,
            100.0 * hug.beyond_002_before,
        )));
    }
    cancel.check()?;
    clock.step("bake", on);
    let skinning = FaceSkinning::bake(&out.verts, &model.faces, &out.stage2, opts.skinning_k);
    let binding = smalpets_rig::quality::binding_report(
        &skinning,
        model,
        &out.verts,
        &out.stage2,
        opts.densify.max_body_distance,
    );
    let input = req.input.path().display().to_string();
    let mut report = json!({
        "input": input,
        "model": { "name": model.name, "hash": ModelId::of(model).hash, "source": req.model_source },
        "family": req.family,
        "registration": reg,
        "stages": {
            "stage1": out.report.stage1,
            "stage2": out.report.stage2,
        },
        "final_body_iou": out.report.final_body_iou,
        "hug": out.report.hug,
        "unseen": out.report.unseen,
        "binding": binding,
        "options": opts,
    });
    // What the fitted body is doing, read off its geometry (a body started lying can
    // end walking); the start pose where the model lacks the leg joints to tell.
    let up = ds.up();
    let posture = match posture::classify(model, &out.params, up) {
        Some(p) => p.to_string(),
        None => match &photo {
            Some(p) => p.posture.clone(),
            None if POSTURES.contains(&reg.pose.as_str()) => reg.pose.clone(),
            None => "stand".into(),
        },
    };
    report["posture"] = json!({
        "name": posture,
        "stance": posture::stance(model, &out.params, up),
    });
    let avatar = Avatar {
        model: ModelId::of(model),
        params: out.params.clone(),
        rest_verts: out.verts.clone(),
        faces: model.faces.clone(),
        gaussians: out.stage2.clone(),
        skinning,
        up: up.to_array(),
        train_pixel: data.pixel_size_at(glam::Vec3::from(out.stage2.centroid())),
        posture: posture.clone(),
        provenance: json!({ "input": input, "preset": opts.preset, "seed": opts.seed }).to_string(),
    };
    avatar.save(&root.join("avatar.safetensors"))?;
    // The fit's memory high-water mark (training is over; the preview adds little).
    report["peak_rss_mb"] = json!(smalpets_core::stats::peak_rss_mb());
    if let Some(p) = photo {
        report["photo"] = photo::finish(
            p,
            ds.normalized_from_asset,
            &out.stage2,
            opts.image_size,
            &root,
        )?;
    }
    cancel.check()?;
    // The guard is part of the fit: an avatar whose motions tear is not a finished one.
    clock.step("check", on);
    let check = smalpets_rig::quality::check_library(model, &avatar)?;
    let failing = smalpets_rig::quality::failing(&check);
    report["animation_check"] = smalpets_rig::quality::check_report(&check);
    let poor_fit = reg.poor_fit || !failing.is_empty();
    report["poor_fit"] = json!(poor_fit);
    if !failing.is_empty() {
        on(Event::Warning(format!(
            "POOR FIT: motions {} exceed the animation bounds (see report.json \"animation_check\" and body_fit.png)",
            failing.join(", ")
        )));
    }
    clock.step("outputs", on);
    write_png(&root.join("preview.png"), &preview(&data, &out)?)?;
    write_png(
        &root.join("body_fit.png"),
        &body_sheet(&data, &out.verts, &model.faces),
    )?;
    crate::playback::write_turntable(
        &mut smalpets_rig::drive::Driver::new(model, &avatar)?,
        &avatar,
        TURNTABLE_SIZE,
        TURNTABLE_FRAMES,
        TURNTABLE_FPS,
        &root.join("turntable.gif"),
        on,
    )?;
    write_mesh(
        &root.join("body.glb"),
        MeshFormat::Glb,
        &out.verts,
        &model.faces,
    )?;
    // Written last, so that it holds the time every step took, its own writing aside.
    report["seconds"] = clock.finish(&[
        (
            "registration",
            (reg.seconds_search + reg.seconds_body_fit) as f64,
        ),
        ("stage1", out.report.stage1.seconds as f64),
        ("stage2", out.report.stage2.seconds as f64),
    ]);
    let text = serde_json::to_string_pretty(&report).expect("report serialises");
    smalpets_core::atomic::write_atomic(root.join("report.json"), text.as_bytes())?;
    let dest = staged.commit()?;
    if checkpoint.path.exists() {
        std::fs::remove_file(&checkpoint.path).with_context(|| {
            format!(
                "cannot remove the finished fit's checkpoint {}",
                checkpoint.path.display()
            )
        })?;
    }
    let s = &out.report;
    let summary = FitSummary {
        output: dest,
        stage1_psnr: s.stage1.heldout.psnr,
        stage2_psnr: s.stage2.heldout.psnr,
        gaussians: s.stage2.gaussians,
        poor_fit,
        report,
    };
    on(Event::Note(format!(
        "held-out PSNR: Stage I {:.2} dB, Stage II {:.2} dB ({} Gaussians); wrote {}",
        summary.stage1_psnr,
        summary.stage2_psnr,
        summary.gaussians,
        summary.output.display()
    )));
    Ok(summary)
}

/// The fitted body over up to eight held-out views, the mask's outline in red: where
/// a leg, the tail or an ear leaves its outline, the avatar will tear there in motion.
fn body_sheet(data: &TrainData, verts: &[f32], faces: &[[u32; 3]]) -> RgbaImage {
    let views = data.test_views();
    let views = &views[..views.len().min(8)];
    let (w, h) = (views[0].camera.width(), views[0].camera.height());
    let mesh = smalpets_views::Mesh::from_triangles(
        verts.chunks_exact(3).map(glam::Vec3::from_slice).collect(),
        faces.to_vec(),
        [0.15, 0.45, 0.95, 1.0],
    );
    let opts = smalpets_views::MeshRenderOptions {
        lighting: smalpets_views::Lighting::Lambert,
        ..Default::default()
    };
    let cols = views.len().min(4) as u32;
    let rows = (views.len() as u32).div_ceil(cols);
    let mut sheet = RgbaImage::from_pixel(cols * w, rows * h, image::Rgba([255; 4]));
    let mut gt = Vec::new();
    for (i, v) in views.iter().enumerate() {
        v.composite([1.0; 3], &mut gt);
        let byte = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
        let photo = RgbaImage::from_fn(w, h, |x, y| {
            let k = 3 * (y * w + x) as usize;
            image::Rgba([byte(gt[k]), byte(gt[k + 1]), byte(gt[k + 2]), 255])
        });
        let mask = image::GrayImage::from_fn(w, h, |x, y| {
            image::Luma([byte(v.alpha[(y * w + x) as usize])])
        });
        let body = smalpets_views::render_mesh(&mesh, &v.camera, &opts);
        let tile = smalpets_photo::overlay::fit_overlay(&photo, &mask, &body);
        let (x0, y0) = ((i as u32 % cols) * w, (i as u32 / cols) * h);
        image::imageops::overlay(&mut sheet, &tile, i64::from(x0), i64::from(y0));
    }
    let zoom = 256u32.div_ceil(w).max(1);
    image::imageops::resize(
        &sheet,
        zoom * sheet.width(),
        zoom * sheet.height(),
        image::imageops::FilterType::Nearest,
    )
}

/// Ground truth | Stage I | Stage II for up to four held-out views, over white, titled
/// with each stage's held-out PSNR.
fn preview(data: &TrainData, out: &FitOutcome) -> anyhow::Result<RgbaImage> {
    let views = data.test_views();
    let views = &views[..views.len().min(4)];
    let (w, h) = (views[0].camera.width(), views[0].camera.height());
    let mut sheet = RgbaImage::from_pixel(3 * w, h * views.len() as u32, image::Rgba([255; 4]));
    let opts = RenderOptions {
        background: [1.0; 3],
        ..Default::default()
    };
    let mut raster = Rasterizer::default();
    let mut gt = Vec::new();
    for (row, v) in views.iter().enumerate() {
        v.composite([1.0; 3], &mut gt);
        paste(&mut sheet, &gt, w, 0, row as u32 * h);
        for (col, g) in [&out.stage1, &out.stage2].into_iter().enumerate() {
            let img = render_rgb(&mut raster, g, v, &opts)?;
            paste(&mut sheet, &img, w, (col as u32 + 1) * w, row as u32 * h);
        }
    }
    // Small training views (the fast preset's 64 px) are blown up to be seen and titled.
    let zoom = 128u32.div_ceil(w).max(1);
    let sheet = image::imageops::resize(
        &sheet,
        zoom * sheet.width(),
        zoom * sheet.height(),
        image::imageops::FilterType::Nearest,
    );
    let (s1, s2) = (&out.report.stage1.heldout, &out.report.stage2.heldout);
    Ok(crate::caption::titled(
        &sheet,
        &[
            "held-out view",
            &format!("Stage I {:.1}dB", s1.psnr),
            &format!("Stage II {:.1}dB", s2.psnr),
        ],
    ))
}

fn render_rgb(
    raster: &mut Rasterizer,
    g: &Gaussians,
    v: &smalpets_fit::data::View,
    opts: &RenderOptions,
) -> anyhow::Result<Vec<f32>> {
    Ok(raster.render(g, &v.camera, opts)?.rgb.clone())
}

fn paste(sheet: &mut RgbaImage, rgb: &[f32], w: u32, x0: u32, y0: u32) {
    for (i, px) in rgb.chunks_exact(3).enumerate() {
        let (x, y) = (i as u32 % w, i as u32 / w);
        let c = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        sheet.put_pixel(
            x0 + x,
            y0 + y,
            image::Rgba([c(px[0]), c(px[1]), c(px[2]), 255]),
        );
    }
}
