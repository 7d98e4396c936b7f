//! One photometric step shared by both stages: render a view differentiably, compare it
//! with the ground truth composited over the step's background, and backpropagate.
//!
//! The loss is L_rgb = (1−λ)·L1 + λ·(1−SSIM) plus an optional silhouette term
//! w·mean((α − α_gt)²). A random background per step (drawn by the caller) makes the
//! Gaussians' coverage, not their colour against one fixed backdrop, match the masks.

use smalpets_raster::{GaussianGrads, ImageGrads, RasterError, Rasterizer, RenderOptions};
use smalpets_splat::Gaussians;

use crate::data::View;
use crate::image_loss::{ImageShape, SsimScratch, photometric, psnr, ssim};
use crate::sh_bands;

/// Reusable buffers of the photometric step.
#[derive(Default)]
pub struct PhotoStep {
    pub raster: Rasterizer,
    ssim: SsimScratch,
    gt: Vec<f32>,
    v_rgb: Vec<f32>,
    v_alpha: Vec<f32>,
    v_sh_dc: Vec<f32>,
    v_sh_rest: Vec<f32>,
}

/// The gradients of one step: the rasterizer's, to which a stage adds its regularisers'
/// in place, and the SH gradient split into the bands both stages' optimisers hold.
pub struct StepGrads<'a> {
    pub splat: &'a mut GaussianGrads,
    pub v_sh_dc: &'a [f32],
    pub v_sh_rest: &'a [f32],
}

/// The loss values of one step.
#[derive(Debug, Clone, Copy, Default)]
pub struct PhotoLoss {
    pub rgb: f32,
    pub mask: f32,
}

/// Held-out quality of a set of views.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Quality {
    pub psnr: f32,
    pub ssim: f32,
}

impl PhotoStep {
    /// Renders `g` in `view`, evaluates the loss and returns the gradients.
    pub fn run(
        &mut self,
        g: &Gaussians,
        view: &View,
        opts: &RenderOptions,
        dssim: f32,
        mask_weight: f32,
    ) -> Result<(PhotoLoss, StepGrads<'_>), RasterError> {
        let out = self.raster.render_differentiable(g, &view.camera, opts)?;
        let shape = ImageShape {
            width: out.width as usize,
            height: out.height as usize,
            channels: 3,
        };
        view.composite(opts.background, &mut self.gt);
        self.v_rgb.resize(out.rgb.len(), 0.0);
        let rgb = photometric(
            shape,
            &out.rgb,
            &self.gt,
            dssim,
            Some(&mut self.v_rgb),
            &mut self.ssim,
        );
        let n = out.alpha.len() as f32;
        self.v_alpha.resize(out.alpha.len(), 0.0);
        let mut mask = 0.0f64;
        for ((va, &a), &t) in self.v_alpha.iter_mut().zip(&out.alpha).zip(&view.alpha) {
            let d = a - t;
            mask += (d * d) as f64;
            *va = mask_weight * 2.0 * d / n;
        }
        let grads = self.raster.backward(
            g,
            &view.camera,
            &ImageGrads {
                v_rgb: &self.v_rgb,
                v_alpha: (mask_weight > 0.0).then_some(&self.v_alpha[..]),
                v_depth: None,
            },
        )?;
        sh_bands::split(
            &grads.v_sh,
            g.sh_degree,
            &mut self.v_sh_dc,
            &mut self.v_sh_rest,
        );
        Ok((
            PhotoLoss {
                rgb,
                mask: (mask / n as f64) as f32,
            },
            StepGrads {
                splat: grads,
                v_sh_dc: &self.v_sh_dc,
                v_sh_rest: &self.v_sh_rest,
            },
        ))
    }

    /// Mean PSNR and SSIM of `g` over `views` against the ground truth, both composited
    /// over `opts.background`.
    pub fn evaluate(
        &mut self,
        g: &Gaussians,
        views: &[&View],
        opts: &RenderOptions,
    ) -> Result<Quality, RasterError> {
        let mut q = Quality::default();
        for view in views {
            let out = self.raster.render(g, &view.camera, opts)?;
            view.composite(opts.background, &mut self.gt);
            let shape = ImageShape {
                width: out.width as usize,
                height: out.height as usize,
                channels: 3,
            };
            let rgb: Vec<f32> = out.rgb.iter().map(|v| v.clamp(0.0, 1.0)).collect();
            q.psnr += psnr(&rgb, &self.gt);
            q.ssim += ssim(shape, &rgb, &self.gt, None, &mut self.ssim);
        }
        let n = views.len().max(1) as f32;
        q.psnr /= n;
        q.ssim /= n;
        Ok(q)
    }
}
