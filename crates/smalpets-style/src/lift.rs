//! Lifting edited views back onto the avatar: DGE's lifting step, with the edits made by
//! any tool (an image editor, a diffusion model on another machine) instead of by
//! diffusion here.
//!
//! [`write_views`] renders the avatar in its fitted pose as a views folder (the layout
//! of `smalpets views`: `images/r_XXXX.png`, straight-alpha RGBA, and nerfstudio's
//! `transforms.json`), normalised the way asset views are. The user edits some of the
//! images; [`lift`] then fits the Gaussians' colours (the SH DC term) and opacities to
//! the edited images, geometry frozen, so the edit lives on the surface and every other
//! view, the unedited ones included, shows it through the same Gaussians.
//!
//! The loss is squared error, so where two edited views disagree about a Gaussian its
//! colour is their (coverage-weighted) mean; and the view-dependent SH bands are not
//! optimised, so a disagreement cannot be baked in as colour that changes with the view
//! (the streaks DGE's epipolar injection exists to avoid). Images left unchanged are
//! skipped: an edit of one side is not pulled back by the views that merely glimpse it.

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use image::RgbaImage;
use rayon::prelude::*;
use smalpets_core::adam::{Adam, AdamConfig};
use smalpets_core::rng::{Rng, seeded};
use smalpets_fit::data::TrainData;
use smalpets_raster::{ImageGrads, Rasterizer, RenderOptions};
use smalpets_rig::avatar::Avatar;
use smalpets_splat::Gaussians;
use smalpets_views::cameras::ViewSphere;
use smalpets_views::dataset::{DatasetSpec, read_dataset, render_view, write_dataset};
use smalpets_views::import::{Asset, AssetContent};
use smalpets_views::mesh_render::MeshRenderOptions;
use smalpets_views::splat_render::transformed;

use crate::StyleError;

/// Radius of the sphere the avatar is scaled into before its views are rendered, with
/// the cameras of asset views (distance 2, 40° field of view) framing it with a margin.
const FIT_RADIUS: f32 = 0.62;

/// The views an avatar is rendered from for editing: a band from a little below the
/// body to well above it, since people edit what they can see of a pet.
const ELEVATION_DEG: (f32, f32) = (-20.0, 70.0);

/// How `lift` runs.
#[derive(Debug, Clone, PartialEq)]
pub struct LiftOptions {
    /// Optimisation steps (one edited view each).
    pub iterations: usize,
    /// Long side the edited images are trained at, pixels.
    pub size: u32,
    /// Adam learning rate of the DC colour (SH units).
    pub lr_colour: f32,
    /// Adam learning rate of the opacity logits; 0 keeps opacities.
    pub lr_opacity: f32,
    /// Use images identical to the avatar's own render as targets too.
    pub keep_unchanged: bool,
    pub seed: u64,
}

impl Default for LiftOptions {
    fn default() -> Self {
        Self {
            iterations: 600,
            size: 256,
            lr_colour: 0.02,
            lr_opacity: 0.01,
            keep_unchanged: false,
            seed: 0,
        }
    }
}

/// What a lift did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LiftReport {
    /// Edited views used.
    pub edited: Vec<String>,
    /// Views skipped as unchanged.
    pub unchanged: Vec<String>,
    pub iterations: usize,
    /// Mean PSNR (dB) of the avatar against the edited views, before and after.
    pub psnr_before: f32,
    pub psnr_after: f32,
}

/// The similarity taking the avatar's frame into the views' frame: its Gaussians'
/// bounding-box centre to the origin, the farthest to [`FIT_RADIUS`]; no rotation, so
/// the view-dependent colour needs no turning.
fn normalisation(g: &Gaussians) -> Mat4 {
    let pts: Vec<Vec3> = g.means.chunks_exact(3).map(Vec3::from_slice).collect();
    let (lo, hi) = pts.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(l, h), p| (l.min(*p), h.max(*p)),
    );
    let centre = 0.5 * (lo + hi);
    let reach = pts.iter().map(|p| p.distance(centre)).fold(1e-6, f32::max);
    Mat4::from_scale(Vec3::splat(FIT_RADIUS / reach)) * Mat4::from_translation(-centre)
}

/// Renders `avatar` (as fitted) from `count` views at `size` pixels into `dir` (which
/// must not exist or be empty), `holdout` of them listed as test views.
pub fn write_views(
    avatar: &Avatar,
    source: &Path,
    count: usize,
    holdout: usize,
    size: u32,
    dir: &Path,
    on_view: &(dyn Fn() + Sync),
) -> Result<PathBuf, StyleError> {
    let asset = Asset::splat(source.to_path_buf(), avatar.gaussians.clone());
    let mut notes = serde_json::Map::new();
    notes.insert("avatar".into(), source.display().to_string().into());
    let spec = DatasetSpec {
        views: ViewSphere {
            count,
            size,
            elevation_deg: ELEVATION_DEG,
            ..ViewSphere::default()
        },
        holdout,
        render: MeshRenderOptions::default(),
        normalized_from_asset: normalisation(&avatar.gaussians),
        notes,
    };
    Ok(write_dataset(&asset, &spec, dir, on_view)?)
}

/// Whether `edit` is `own` (the avatar's render through the same camera), up to PNG
/// rounding: the mean difference over the pixels either covers is under a level.
fn unchanged(edit: &RgbaImage, own: &RgbaImage) -> bool {
    let (mut diff, mut n) = (0u64, 0u64);
    for (a, b) in edit.pixels().zip(own.pixels()) {
        if a[3] < 128 && b[3] < 128 {
            continue;
        }
        diff += (0..4).map(|c| a[c].abs_diff(b[c]) as u64).sum::<u64>();
        n += 4;
    }
    n == 0 || diff < n
}

/// The avatar's Gaussians with colours and opacities fitted to the edited views in
/// `dir` (a folder [`write_views`] wrote, edited; or any nerfstudio views of the avatar
/// in its own frame). `on_step` hears each finished step and the total.
pub fn lift(
    avatar: &Avatar,
    dir: &Path,
    opts: &LiftOptions,
    on_step: &(dyn Fn(usize, usize) + Sync),
) -> Result<(Gaussians, LiftReport), StyleError> {
    let data = read_dataset(dir)?;
    let to_views = data.normalized_from_asset.unwrap_or(Mat4::IDENTITY);
    let own = transformed(&avatar.gaussians, to_views);
    let content = AssetContent::Splat(own.clone());
    let renders: Vec<RgbaImage> = data
        .cameras
        .par_iter()
        .map(|cam| render_view(&content, cam, &MeshRenderOptions::default(), dir))
        .collect::<Result<_, _>>()?;
    let mut report = LiftReport {
        edited: Vec::new(),
        unchanged: Vec::new(),
        iterations: opts.iterations,
        psnr_before: 0.0,
        psnr_after: 0.0,
    };
    let (mut cameras, mut images) = (Vec::new(), Vec::new());
    for (i, ((cam, img), mine)) in data
        .cameras
        .iter()
        .zip(&data.images)
        .zip(&renders)
        .enumerate()
    {
        let name = format!("view {i}");
        if !opts.keep_unchanged && unchanged(img, mine) {
            report.unchanged.push(name);
            continue;
        }
        let mut target = img.clone();
        // An editor that flattened the image onto a backdrop lost the outline: the
        // avatar's own coverage stands in for it.
        if target.pixels().all(|p| p[3] == 255) {
            for (t, m) in target.pixels_mut().zip(mine.pixels()) {
                t[3] = m[3];
            }
        }
        cameras.push(*cam);
        images.push(target);
        report.edited.push(name);
    }
    if cameras.is_empty() {
        return Err(StyleError::NothingEdited(dir.to_path_buf()));
    }
    let n = cameras.len();
    let views = TrainData::new(&cameras, &images, (0..n).collect(), Vec::new(), opts.size);

    let mut g = own;
    let c = g.coeffs();
    let mut dc: Vec<f32> = (0..g.len())
        .flat_map(|i| g.sh[3 * c * i..3 * c * i + 3].to_vec())
        .collect();
    let mut adam = Adam::new(
        AdamConfig::default(),
        &[(opts.lr_colour, dc.len()), (opts.lr_opacity, g.len())],
    );
    let mut raster = Rasterizer::default();
    let mut rng = seeded(opts.seed);
    let (mut target, mut v_rgb, mut v_alpha) = (Vec::new(), Vec::new(), Vec::new());
    let (mut v_dc, mut v_opacity) = (vec![0.0; dc.len()], vec![0.0; g.len()]);
    let psnr = |raster: &mut Rasterizer, g: &Gaussians| -> Result<f32, StyleError> {
        let mut total = 0.0;
        let mut gt = Vec::new();
        for v in &views.views {
            let out = raster.render(g, &v.camera, &RenderOptions::default())?;
            v.composite([0.0; 3], &mut gt);
            let mse = out
                .rgb
                .iter()
                .zip(&gt)
                .map(|(a, b)| (a.clamp(0.0, 1.0) - b).powi(2) as f64)
                .sum::<f64>()
                / gt.len() as f64;
            total += -10.0 * mse.max(1e-12).log10() as f32;
        }
        Ok(total / views.views.len() as f32)
    };
    report.psnr_before = psnr(&mut raster, &g)?;
    for it in 0..opts.iterations {
        let v = &views.views[it % n];
        let bg = [rng.random::<f32>(), rng.random(), rng.random()];
        let ropts = RenderOptions {
            background: bg,
            ..Default::default()
        };
        let out = raster.render_differentiable(&g, &v.camera, &ropts)?;
        v.composite(bg, &mut target);
        let px = out.alpha.len() as f32;
        v_rgb.clear();
        v_rgb.extend(out.rgb.iter().zip(&target).map(|(r, t)| 2.0 * (r - t) / px));
        v_alpha.clear();
        v_alpha.extend(
            out.alpha
                .iter()
                .zip(&v.alpha)
                .map(|(a, t)| 2.0 * (a - t) / px),
        );
        let grads = raster.backward(
            &g,
            &v.camera,
            &ImageGrads {
                v_rgb: &v_rgb,
                v_alpha: Some(&v_alpha),
                v_depth: None,
            },
        )?;
        for i in 0..g.len() {
            v_dc[3 * i..3 * i + 3].copy_from_slice(&grads.v_sh[3 * c * i..3 * c * i + 3]);
        }
        v_opacity.copy_from_slice(&grads.v_opacity_logits);
        adam.step(&mut [&mut dc, &mut g.opacity_logits], &[&v_dc, &v_opacity]);
        for i in 0..g.len() {
            g.sh[3 * c * i..3 * c * i + 3].copy_from_slice(&dc[3 * i..3 * i + 3]);
        }
        on_step(it + 1, opts.iterations);
    }
    report.psnr_after = psnr(&mut raster, &g)?;
    let mut out = avatar.gaussians.clone();
    out.sh.clone_from(&g.sh);
    out.opacity_logits.clone_from(&g.opacity_logits);
    Ok((out, report))
}
