//! [`Rasterizer`]: the stages wired together, with every buffer kept between calls so a
//! training loop allocates nothing after its first step.
//!
//! Forward: project (parallel over Gaussians) → bin (radix sort by depth, then a
//! counting sort by tile in parallel bands, see `tiles`) → composite (parallel over tiles) → untile into row-major images.
//! Backward: per tile back to front (parallel over tiles, one gradient record per
//! tile-Gaussian pair) → sum the records per Gaussian (in list order, in a fixed number
//! of parallel parts added in part order, so the result does not depend on the thread
//! count) → chain through the projection (parallel over Gaussians).

use crate::bwd::project::{GradSlots, project_vjp};
use crate::bwd::rasterize::{IsectGrad, TileGrads, backward_tile};
use crate::error::RasterError;
use crate::options::{GaussianGrads, ImageGrads, RenderOptions, RenderOutput};
use crate::project::{Splat2d, TileRect, View, is_visible, project_one};
use crate::rasterize::{TILE, TilePixels, forward_tile};
use crate::tiles::{TileBins, split_runs};
use rayon::prelude::*;
use smalpets_core::camera::Camera;
use smalpets_splat::Gaussians;

/// Parts the backward's per-Gaussian sums are split into, summed in parallel. Fixed, so
/// the gradients do not depend on the thread count; small, because each part costs a
/// zeroed copy of the sums (and the machine this is tuned for has two cores).
const SUM_PARTS: usize = 2;

/// Alpha below which expected depth is reported as 0 (and gets no gradient).
const DEPTH_ALPHA_MIN: f32 = 1e-6;

/// What `backward` must match.
#[derive(Debug, Clone, PartialEq)]
struct Saved {
    n: usize,
    camera: Camera,
    opts: RenderOptions,
    degree: usize,
}

/// A reusable CPU Gaussian-splat rasterizer (forward and backward).
///
/// ```
/// use smalpets_core::camera::{Camera, Intrinsics};
/// use smalpets_raster::{ImageGrads, Rasterizer, RenderOptions};
/// use smalpets_splat::Gaussians;
///
/// let mut g = Gaussians::new(0);
/// g.push([0.0, 0.0, 3.0], [-2.0; 3], [1.0, 0.0, 0.0, 0.0], 2.0, &[1.0, 0.5, 0.0]);
/// let cam = Camera::new(Intrinsics::from_fov_y(0.8, 32, 32), glam::Affine3A::IDENTITY);
/// let mut r = Rasterizer::default();
/// let out = r.render_differentiable(&g, &cam, &RenderOptions::default()).unwrap();
/// assert!(out.alpha[16 * 32 + 16] > 0.5);
/// let v_rgb = vec![1.0; out.rgb.len()];
/// let grads = r
///     .backward(&g, &cam, &ImageGrads { v_rgb: &v_rgb, v_alpha: None, v_depth: None })
///     .unwrap();
/// assert!(grads.v_opacity_logits[0] > 0.0);
/// ```
#[derive(Debug, Default)]
pub struct Rasterizer {
    splats: Vec<Splat2d>,
    rects: Vec<TileRect>,
    bins: TileBins,
    tiles: Vec<TilePixels>,
    output: RenderOutput,
    saved: Option<Saved>,
    isect_grads: Vec<IsectGrad>,
    sums: Vec<IsectGrad>,
    grads: GaussianGrads,
}

fn validate(g: &Gaussians, cam: &Camera, opts: &RenderOptions) -> Result<usize, RasterError> {
    let n = g.len();
    let checks = [
        ("means", g.means.len(), 3 * n),
        ("log_scales", g.log_scales.len(), 3 * n),
        ("quats", g.quats.len(), 4 * n),
        ("sh", g.sh.len(), 3 * g.coeffs() * n),
    ];
    for (field, got, want) in checks {
        if got != want {
            return Err(RasterError::BadGaussians {
                n,
                field,
                got,
                want,
            });
        }
    }
    let (width, height) = (cam.width(), cam.height());
    if width == 0 || height == 0 || width > 32768 || height > 32768 {
        return Err(RasterError::BadImageSize { width, height });
    }
    match opts.sh_degree {
        Some(d) if d > 3 => Err(RasterError::BadShDegree(d)),
        Some(d) => Ok(d.min(g.sh_degree)),
        None => Ok(g.sh_degree),
    }
}

impl Rasterizer {
    /// Renders a view for display only; keeps no state for [`Rasterizer::backward`].
    pub fn render(
        &mut self,
        g: &Gaussians,
        cam: &Camera,
        opts: &RenderOptions,
    ) -> Result<&RenderOutput, RasterError> {
        self.forward(g, cam, opts, false)
    }

    /// Renders a view and keeps what [`Rasterizer::backward`] needs (per-pixel final
    /// transmittance and last-drawn count, plus the binning).
    pub fn render_differentiable(
        &mut self,
        g: &Gaussians,
        cam: &Camera,
        opts: &RenderOptions,
    ) -> Result<&RenderOutput, RasterError> {
        self.forward(g, cam, opts, true)
    }

    /// The output of the last render.
    pub fn output(&self) -> &RenderOutput {
        &self.output
    }

    fn forward(
        &mut self,
        g: &Gaussians,
        cam: &Camera,
        opts: &RenderOptions,
        save: bool,
    ) -> Result<&RenderOutput, RasterError> {
        let degree = validate(g, cam, opts)?;
        self.saved = None;
        let view = View::new(cam);
        let n = g.len();
        self.splats.resize(n, Splat2d::default());
        self.rects.resize(n, [0; 4]);
        self.output.radii.resize(n, 0.0);
        self.splats
            .par_iter_mut()
            .zip(self.rects.par_iter_mut())
            .zip(self.output.radii.par_iter_mut())
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, ((s, t), r))| (*s, *t, *r) = project_one(g, i, &view, opts, degree));

        let (tx, ty) = (view.tiles_x as usize, view.tiles_y as usize);
        self.bins.build(&self.splats, &self.rects, tx, ty);
        self.tiles.resize(tx * ty, TilePixels::default());
        let bins = &self.bins;
        self.tiles.par_iter_mut().enumerate().for_each(|(t, tile)| {
            let (x0, y0) = ((t % tx * TILE) as u32, (t / tx * TILE) as u32);
            if save {
                forward_tile::<true>(bins.tile(t), x0, y0, tile);
            } else {
                forward_tile::<false>(bins.tile(t), x0, y0, tile);
            }
        });
        self.untile(&view, opts);
        if save {
            self.saved = Some(Saved {
                n,
                camera: *cam,
                opts: opts.clone(),
                degree,
            });
        }
        Ok(&self.output)
    }

    /// Tile-major pixel state → row-major images, compositing the background.
    fn untile(&mut self, view: &View, opts: &RenderOptions) {
        let (w, h) = (view.width as usize, view.height as usize);
        let tx = view.tiles_x as usize;
        let out = &mut self.output;
        out.width = view.width;
        out.height = view.height;
        out.rgb.resize(3 * w * h, 0.0);
        out.alpha.resize(w * h, 0.0);
        out.depth.resize(w * h, 0.0);
        let tiles = &self.tiles;
        let bg = opts.background;
        out.rgb
            .par_chunks_mut(3 * w)
            .zip(out.alpha.par_chunks_mut(w))
            .zip(out.depth.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, ((rgb, alpha), depth))| {
                let (row, trow) = (y % TILE, y / TILE);
                for x in 0..w {
                    let tile = &tiles[trow * tx + x / TILE];
                    let l = x % TILE;
                    let t = tile.t[row][l];
                    for c in 0..3 {
                        rgb[3 * x + c] = tile.rgb[c][row][l] + t * bg[c];
                    }
                    let a = 1.0 - t;
                    alpha[x] = a;
                    depth[x] = if a > DEPTH_ALPHA_MIN {
                        tile.depth[row][l] / a
                    } else {
                        0.0
                    };
                }
            });
        debug_assert!(h.div_ceil(TILE) * tx == tiles.len());
    }

    /// Gradients of a loss w.r.t. every parameter of `g`, given the loss gradients on
    /// the images of the last [`Rasterizer::render_differentiable`], which must have been
    /// called with the same Gaussians, camera and options. They are returned mutable so
    /// that a trainer adds its regularisers' gradients in place instead of copying them.
    pub fn backward(
        &mut self,
        g: &Gaussians,
        cam: &Camera,
        image_grads: &ImageGrads<'_>,
    ) -> Result<&mut GaussianGrads, RasterError> {
        let saved = match &self.saved {
            Some(s) if s.n == g.len() && s.camera == *cam => s.clone(),
            _ => return Err(RasterError::NoSavedState(g.len())),
        };
        let view = View::new(cam);
        let (w, h) = (view.width as usize, view.height as usize);
        let px = w * h;
        let check = |field, got: usize, want| {
            if got == want {
                Ok(())
            } else {
                Err(RasterError::BadImageGrads { field, got, want })
            }
        };
        check("v_rgb", image_grads.v_rgb.len(), 3 * px)?;
        if let Some(v) = image_grads.v_alpha {
            check("v_alpha", v.len(), px)?;
        }
        if let Some(v) = image_grads.v_depth {
            check("v_depth", v.len(), px)?;
        }

        let n = g.len();
        self.grads.resize(n, g.coeffs());
        // Every record is written by `backward_tile`.
        self.isect_grads.resize(self.bins.ids.len(), [0.0; 10]);
        let tx = view.tiles_x as usize;
        let (bins, output) = (&self.bins, &self.output);
        let bg = saved.opts.background;
        let runs = split_runs(&mut self.isect_grads, &bins.offsets);
        let v_bg_parts: Vec<[f32; 3]> = runs
            .into_par_iter()
            .zip(self.tiles.par_iter())
            .enumerate()
            .map(|(t, (run, tile))| {
                let (x0, y0) = (t % tx * TILE, t / tx * TILE);
                let mut tg = TileGrads::default();
                let mut v_bg = [0.0f32; 3];
                for row in 0..TILE.min(h.saturating_sub(y0)) {
                    for l in 0..TILE.min(w - x0) {
                        let p = (y0 + row) * w + x0 + l;
                        let t_final = tile.t[row][l];
                        let v: [f32; 3] = std::array::from_fn(|c| image_grads.v_rgb[3 * p + c]);
                        let mut v_a = image_grads.v_alpha.map_or(0.0, |a| a[p]);
                        let mut v_d = 0.0;
                        if let Some(vd) = image_grads.v_depth {
                            let a = output.alpha[p];
                            if a > DEPTH_ALPHA_MIN {
                                v_d = vd[p] / a;
                                v_a -= vd[p] * output.depth[p] / a;
                            }
                        }
                        let mut v_dot_bg = 0.0;
                        for c in 0..3 {
                            tg.v_rgb[c][row][l] = v[c];
                            v_bg[c] += t_final * v[c];
                            v_dot_bg += v[c] * bg[c];
                        }
                        tg.v_depth[row][l] = v_d;
                        tg.q[row][l] = t_final * (v_dot_bg - v_a);
                    }
                }
                if !run.is_empty() {
                    let list = bins.tile(t);
                    let (x0, y0) = (x0 as u32, y0 as u32);
                    if image_grads.v_depth.is_some() {
                        backward_tile::<true>(list, x0, y0, tile, &mut tg, run);
                    } else {
                        backward_tile::<false>(list, x0, y0, tile, &mut tg, run);
                    }
                }
                v_bg
            })
            .collect();
        for part in v_bg_parts {
            for c in 0..3 {
                self.grads.v_background[c] += part[c];
            }
        }

        // Per Gaussian, the sum of its records: the records are cut into `SUM_PARTS`
        // consecutive parts, each summed in list order into its own array, in parallel; the
        // parts are added in part order below.
        let records = self.isect_grads.len();
        self.sums.resize(SUM_PARTS * n, [0.0; 10]);
        let isect_grads = &self.isect_grads;
        self.sums
            .par_chunks_mut(n.max(1))
            .enumerate()
            .for_each(|(p, sums)| {
                sums.fill([0.0; 10]);
                let range = p * records / SUM_PARTS..(p + 1) * records / SUM_PARTS;
                for (&i, ig) in bins.ids[range.clone()].iter().zip(&isect_grads[range]) {
                    let s = &mut sums[i as usize];
                    for k in 0..10 {
                        s[k] += ig[k];
                    }
                }
            });

        let stride = 3 * g.coeffs();
        let gr = &mut self.grads;
        let (sums, rects) = (&self.sums, &self.rects);
        (
            gr.v_means.par_chunks_mut(3),
            gr.v_log_scales.par_chunks_mut(3),
            gr.v_quats.par_chunks_mut(4),
            gr.v_opacity_logits.par_iter_mut(),
            gr.v_sh.par_chunks_mut(stride),
            gr.v_cov3d.par_chunks_mut(6),
            gr.mean2d_grad_norm.par_iter_mut(),
        )
            .into_par_iter()
            .enumerate()
            .with_min_len(256)
            .for_each(
                |(
                    i,
                    (v_mean, v_log_scale, v_quat, v_opacity_logit, v_sh, v_cov3d, mean2d_grad_norm),
                )| {
                    // Zero first: culled Gaussians keep zeros, and SH bands above the active
                    // degree are not written by `project_vjp`.
                    for v in [
                        &mut *v_mean,
                        &mut *v_log_scale,
                        &mut *v_quat,
                        &mut *v_sh,
                        &mut *v_cov3d,
                    ] {
                        v.fill(0.0);
                    }
                    *v_opacity_logit = 0.0;
                    *mean2d_grad_norm = 0.0;
                    if !is_visible(&rects[i]) {
                        return;
                    }
                    let slots = GradSlots {
                        v_mean,
                        v_log_scale,
                        v_quat,
                        v_opacity_logit,
                        v_sh,
                        v_cov3d,
                        mean2d_grad_norm,
                    };
                    let mut sum = sums[i];
                    for part in 1..SUM_PARTS {
                        for (s, v) in sum.iter_mut().zip(&sums[part * n + i]) {
                            *s += v;
                        }
                    }
                    project_vjp(g, i, &view, &saved.opts, saved.degree, &sum, slots);
                },
            );
        Ok(&mut self.grads)
    }
}
