//! What callers hand the rasterizer and what it hands back: options, images, gradients.

/// How to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Colour behind all Gaussians (linear RGB); it is composited with the final
    /// transmittance and receives a gradient.
    pub background: [f32; 3],
    /// Low-pass filter added to the screen-space covariance diagonal, in px² (3DGS: 0.3).
    pub eps2d: f32,
    /// Mip-Splatting style antialiasing: the opacity is multiplied by
    /// `sqrt(det Σ₂ᴰ / det(Σ₂ᴰ + eps2d·I))`, so the low-pass filter does not make small
    /// Gaussians brighter.
    pub antialiased: bool,
    /// Use SH bands up to this degree only (progressive SH training); `None` = all the
    /// cloud has. Higher than the cloud's degree is capped at the cloud's degree.
    pub sh_degree: Option<usize>,
}

/// The screen-space low-pass filter Gaussians are trained with, px² (3DGS's).
pub const EPS2D: f32 = 0.3;

/// The low-pass filter (px²) that draws each Gaussian with the footprint it was trained
/// with, when pixels are `render_pixel` wide at the subject where training pixels were
/// `train_pixel` wide (both in world units): rendered finer than it was trained, a
/// Gaussian smaller than a training pixel, which training only ever saw blurred to one
/// by the filter, shows as a speck (a coat of dark and light dots at 4× the training
/// size). Coarser renders keep [`EPS2D`] in their own pixels.
pub fn eps2d_for(train_pixel: f32, render_pixel: f32) -> f32 {
    let ratio = if render_pixel > 0.0 && train_pixel.is_finite() {
        (train_pixel / render_pixel).max(1.0)
    } else {
        1.0
    };
    EPS2D * ratio * ratio
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            background: [0.0; 3],
            eps2d: EPS2D,
            antialiased: false,
            sh_degree: None,
        }
    }
}

/// One rendered view. Images are row-major, `width × height` pixels, pixel (x, y) at
/// index `y·width + x` (RGB interleaved: `rgb[3·(y·width + x) + c]`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RenderOutput {
    pub width: u32,
    pub height: u32,
    /// Composited colour, background included.
    pub rgb: Vec<f32>,
    /// Accumulated opacity `1 − T_final` (the silhouette).
    pub alpha: Vec<f32>,
    /// Expected camera depth of the visible surface, `Σ wᵢ zᵢ / alpha` (0 where
    /// alpha < 1e-6); zᵢ is the camera-space z of Gaussian i's mean.
    pub depth: Vec<f32>,
    /// Per Gaussian: screen half-extent in px of its drawn support (the larger of the x
    /// and y half-widths), 0 where the Gaussian is culled. Densification prunes on it.
    pub radii: Vec<f32>,
}

/// Gradients of a scalar loss with respect to the images of the last differentiable
/// render, in the layouts of [`RenderOutput`]. Missing alpha / depth gradients are zero.
#[derive(Debug, Clone, Copy)]
pub struct ImageGrads<'a> {
    pub v_rgb: &'a [f32],
    pub v_alpha: Option<&'a [f32]>,
    pub v_depth: Option<&'a [f32]>,
}

/// Gradients of the loss for every parameter of the cloud, in the layouts of
/// [`smalpets_splat::Gaussians`], plus quantities trainers need.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GaussianGrads {
    pub v_means: Vec<f32>,
    pub v_log_scales: Vec<f32>,
    /// With respect to the raw (unnormalised) quaternions as stored.
    pub v_quats: Vec<f32>,
    pub v_opacity_logits: Vec<f32>,
    /// Every SH coefficient, same layout as `Gaussians::sh` (zero above the active degree).
    pub v_sh: Vec<f32>,
    pub v_background: [f32; 3],
    /// With respect to each world-space 3D covariance Σ, six unique values per Gaussian in
    /// the order (xx, xy, xz, yy, yz, zz). Each off-diagonal value is the derivative with
    /// respect to the one parameter that fills both symmetric entries, so for a full
    /// symmetric matrix gradient G, G_xy = G_yx = v_cov3d_xy / 2. Trainers that build
    /// Σ = R S² Rᵀ themselves chain through this (it is what `v_log_scales` and `v_quats`
    /// are computed from).
    pub v_cov3d: Vec<f32>,
    /// |∂L/∂mean2d| in pixels per Gaussian (the screen-space position-gradient norm that
    /// 3DGS densification accumulates; 3DGS uses NDC units: multiply by 2/width etc.).
    pub mean2d_grad_norm: Vec<f32>,
}

impl GaussianGrads {
    /// Sizes the buffers for `n` Gaussians with `coeffs` SH coefficients per channel.
    /// Contents are left as they are: the backward pass writes every slot.
    pub(crate) fn resize(&mut self, n: usize, coeffs: usize) {
        self.v_means.resize(3 * n, 0.0);
        self.v_log_scales.resize(3 * n, 0.0);
        self.v_quats.resize(4 * n, 0.0);
        self.v_opacity_logits.resize(n, 0.0);
        self.v_sh.resize(3 * coeffs * n, 0.0);
        self.v_cov3d.resize(6 * n, 0.0);
        self.mean2d_grad_norm.resize(n, 0.0);
        self.v_background = [0.0; 3];
    }
}
