//! The differentiable silhouette of a mesh: one flat Gaussian bound to every face (the
//! Stage I construction of [`crate::bound`], barycentres fixed at the centroid),
//! drawn by the splat rasterizer, whose alpha is a smooth coverage image. Its backward
//! pass carries ∂L/∂alpha to ∂L/∂mean and ∂L/∂Σ of each splat and from there to the
//! face's three vertices, so any loss on the silhouette reaches the body parameters
//! through LBS.
//!
//! At the working resolutions (64–128 px) a face is about a pixel, so the splats
//! overlap many times over inside the body (alpha ≈ 1) and fall off over about a pixel
//! at the outline: the gradient lives on the outline, which is why the loss blurs
//! (see [`super::loss`]).

use crate::bound::{BoundGaussian, DEFAULT_EPSILON, bound_backward, bound_forward};
use crate::stage1::cov_grad_matrix;
use glam::Vec3;
use rayon::prelude::*;
use smalpets_core::camera::Camera;
use smalpets_raster::{EPS2D, ImageGrads, RasterError, Rasterizer, RenderOptions};
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::logit;

/// Opacity of every face splat: nearly opaque, so coverage saturates inside the body.
const OPACITY: f32 = 0.99;

/// Antialiased (Mip-Splatting) opacity: the low-pass filter widens sub-pixel splats,
/// and without the compensating opacity factor their union would spill about a pixel
/// beyond the mesh's outline.
const OPTIONS: RenderOptions = RenderOptions {
    background: [0.0; 3],
    eps2d: EPS2D,
    antialiased: true,
    sh_degree: None,
};

/// Reusable state of the soft silhouette renderer.
#[derive(Debug, Default)]
pub struct SoftSilhouette {
    raster: Rasterizer,
    geo: Vec<BoundGaussian>,
    cloud: Gaussians,
    zeros_rgb: Vec<f32>,
}

fn face_verts(verts: &[f32], f: [u32; 3]) -> [Vec3; 3] {
    f.map(|k| Vec3::from_slice(&verts[3 * k as usize..3 * k as usize + 3]))
}

impl SoftSilhouette {
    /// Renders the coverage (splat alpha) of the mesh (`verts` flat `V × 3`) through
    /// `camera`; returns it, `h × w`. Keeps what [`SoftSilhouette::backward`] needs.
    /// Inside the body it is about 0.9, not 1 (antialiased sub-pixel splats); measured
    /// on the built-in body, that costs less in the fit (a body placed within 1 % of
    /// its true depth) than lifting it by a tone curve, which widens the outline.
    pub fn render(
        &mut self,
        faces: &[[u32; 3]],
        verts: &[f32],
        camera: &Camera,
    ) -> Result<&[f32], RasterError> {
        self.geo = faces
            .par_iter()
            .map(|&f| bound_forward(face_verts(verts, f), [0.0; 3], DEFAULT_EPSILON))
            .collect();
        let g = &mut self.cloud;
        *g = Gaussians::new(0);
        let n = self.geo.len();
        g.means.reserve(3 * n);
        for b in &self.geo {
            let (q, ls) = b.frame.quat_log_scale();
            g.means.extend_from_slice(&b.mean.to_array());
            g.log_scales.extend_from_slice(&ls.to_array());
            g.quats.extend_from_slice(&[q.w, q.x, q.y, q.z]);
        }
        g.opacity_logits = vec![logit(OPACITY); n];
        g.sh = vec![0.0; 3 * n];
        let out = self
            .raster
            .render_differentiable(&self.cloud, camera, &OPTIONS)?;
        Ok(&out.alpha)
    }

    /// Adds ∂L/∂verts into `v_verts` given `v_alpha` = ∂L/∂alpha of the last render
    /// (same mesh and camera).
    pub fn backward(
        &mut self,
        faces: &[[u32; 3]],
        verts: &[f32],
        camera: &Camera,
        v_alpha: &[f32],
        v_verts: &mut [f32],
    ) -> Result<(), RasterError> {
        self.zeros_rgb.resize(3 * v_alpha.len(), 0.0);
        let grads = self.raster.backward(
            &self.cloud,
            camera,
            &ImageGrads {
                v_rgb: &self.zeros_rgb,
                v_alpha: Some(v_alpha),
                v_depth: None,
            },
        )?;
        let per_face: Vec<[Vec3; 3]> = (0..faces.len())
            .into_par_iter()
            .map(|i| {
                let v = face_verts(verts, faces[i]);
                let v_mean = Vec3::from_slice(&grads.v_means[3 * i..3 * i + 3]);
                let v_cov = cov_grad_matrix(&grads.v_cov3d[6 * i..6 * i + 6]);
                bound_backward(v, &self.geo[i], v_mean, v_cov).v
            })
            .collect();
        // Summed serially in face order, so a run is deterministic.
        for (f, g) in faces.iter().zip(&per_face) {
            for (k, &vi) in f.iter().enumerate() {
                for c in 0..3 {
                    v_verts[3 * vi as usize + c] += g[k][c];
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::camera::Intrinsics;

    /// A square facing the camera, meshed as a fine grid (faces about a pixel, as at the
    /// working resolutions): covers its own pixels, and moving its vertices right moves
    /// coverage right (the gradient has the right sign).
    #[test]
    fn covers_the_square_and_pulls_it_towards_the_target() {
        let (verts, faces) = crate::silhouette::test_square(12);
        let cam = Camera::new(
            Intrinsics::from_fov_y(0.8, 32, 32),
            glam::Affine3A::IDENTITY,
        );
        let mut s = SoftSilhouette::default();
        let alpha = s.render(&faces, &verts, &cam).unwrap().to_vec();
        // One layer of antialiased sub-pixel splats covers about 0.8 (see `render`).
        let centre = alpha[16 * 32 + 16];
        assert!(centre > 0.6, "the centre is covered: {centre}");
        assert!(alpha[0] < 0.01, "the corner is not");
        // Loss = −Σ alpha over the right half: moving right lowers it.
        let v_alpha: Vec<f32> = (0..32 * 32)
            .map(|i| if i % 32 >= 21 { -1.0 } else { 0.0 })
            .collect();
        let mut g = vec![0.0; verts.len()];
        s.backward(&faces, &verts, &cam, &v_alpha, &mut g).unwrap();
        let gx: f32 = g.chunks_exact(3).map(|v| v[0]).sum();
        assert!(gx < 0.0, "descending moves the square right: {gx}");
    }
}
