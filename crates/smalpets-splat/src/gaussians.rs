//! The Gaussian cloud, stored as structure-of-arrays so the rasterizer streams each
//! attribute and the optimiser updates every parameter array with one flat loop.

/// Number of SH coefficients (per colour channel) for a degree.
pub const fn sh_coeffs(degree: usize) -> usize {
    (degree + 1) * (degree + 1)
}

/// N Gaussians in optimiser parameterisation. All arrays are f32 and flat:
/// `means[3i..3i+3]`, `log_scales[3i..]`, `quats[4i..4i+4]` as (w, x, y, z) (not
/// necessarily normalised: consumers normalise), `opacity_logits[i]`, and
/// `sh[i * 3 * C + 3 * k + c]` for SH coefficient k of channel c, C = `sh_coeffs(sh_degree)`
/// (the DC term is k = 0; the layout keeps one coefficient's RGB together).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Gaussians {
    pub means: Vec<f32>,
    pub log_scales: Vec<f32>,
    pub quats: Vec<f32>,
    pub opacity_logits: Vec<f32>,
    pub sh: Vec<f32>,
    pub sh_degree: usize,
}

impl Gaussians {
    /// An empty cloud of the given SH degree (0–3).
    pub fn new(sh_degree: usize) -> Self {
        assert!(sh_degree <= 3, "SH degree {sh_degree} is above 3");
        Self {
            sh_degree,
            ..Default::default()
        }
    }

    pub fn len(&self) -> usize {
        self.opacity_logits.len()
    }

    pub fn is_empty(&self) -> bool {
        self.opacity_logits.is_empty()
    }

    /// SH coefficients per channel.
    pub fn coeffs(&self) -> usize {
        sh_coeffs(self.sh_degree)
    }

    /// The mean of the means (the origin for an empty cloud).
    pub fn centroid(&self) -> [f32; 3] {
        let mut sum = [0.0f64; 3];
        for m in self.means.chunks_exact(3) {
            for c in 0..3 {
                sum[c] += m[c] as f64;
            }
        }
        let n = self.len().max(1) as f64;
        sum.map(|s| (s / n) as f32)
    }

    /// Appends one Gaussian; `sh` holds `3 × coeffs()` values in the layout above.
    pub fn push(
        &mut self,
        mean: [f32; 3],
        log_scale: [f32; 3],
        quat_wxyz: [f32; 4],
        opacity_logit: f32,
        sh: &[f32],
    ) {
        assert_eq!(
            sh.len(),
            3 * self.coeffs(),
            "SH length does not match degree"
        );
        self.means.extend_from_slice(&mean);
        self.log_scales.extend_from_slice(&log_scale);
        self.quats.extend_from_slice(&quat_wxyz);
        self.opacity_logits.push(opacity_logit);
        self.sh.extend_from_slice(sh);
    }
}

/// The SH band-0 constant: colour = SH_C0 · dc + 0.5.
pub const SH_C0: f32 = 0.282_094_8;

/// DC coefficient for a linear RGB colour in [0, 1] (the inverse of the 3DGS convention).
pub fn rgb_to_sh_dc(rgb: f32) -> f32 {
    (rgb - 0.5) / SH_C0
}

/// The logistic function, which maps opacity logits to opacities.
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// The inverse of [`sigmoid`].
pub fn logit(p: f32) -> f32 {
    (p / (1.0 - p)).ln()
}
