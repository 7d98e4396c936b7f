//! Stage I: Gaussians bound to mesh faces (paper §3, "Stage I: Bound Optimization").
//!
//! Each Gaussian belongs to one face and sits at p = Σ αᵢ vᵢ, with α the softmax of three
//! learnable logits, so it always stays inside its triangle. Its rotation and scale come
//! from the face alone: e0 the unit normal, e1 = (v1−c)/‖v1−c‖, e2 the Gram–Schmidt step of
//! v2−c, R = [e0|e1|e2] and S = [ε, ½‖t1‖, ½⟨t2,e2⟩]. The covariance Σ = R·diag(S²)·Rᵀ is
//! what the rasterizer sees, so the backward pass starts from ∂L/∂p and ∂L/∂Σ and ends
//! at the face vertices and the logits.

use glam::{Mat3, Quat, Vec3};

/// The paper's "small constant close to 0" thickness along the normal, relative to
/// nothing: in scene units (the object is normalised to the unit sphere).
pub const DEFAULT_EPSILON: f32 = 1e-4;

/// The part of a bound Gaussian that depends on its face alone, shared by every splat
/// on that face: computing (and differentiating) it once per face instead of once per
/// splat is what makes several splats per face cheap.
#[derive(Debug, Clone, Copy)]
pub struct FaceFrame {
    /// Columns e0 (normal), e1, e2.
    pub rotation: Mat3,
    pub scale: Vec3,
}

/// Geometry of one bound Gaussian and what its backward pass needs.
#[derive(Debug, Clone, Copy)]
pub struct BoundGaussian {
    pub mean: Vec3,
    pub frame: FaceFrame,
    /// Barycentric weights (softmax of the logits).
    pub bary: [f32; 3],
}

/// Softmax of three logits.
pub fn softmax3(a: [f32; 3]) -> [f32; 3] {
    let m = a[0].max(a[1]).max(a[2]);
    let e = a.map(|x| (x - m).exp());
    let s = e[0] + e[1] + e[2];
    e.map(|x| x / s)
}

/// The frame of face (v0, v1, v2) with thickness `epsilon` along its normal.
pub fn face_frame(v: [Vec3; 3], epsilon: f32) -> FaceFrame {
    let c = (v[0] + v[1] + v[2]) / 3.0;
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    let e0 = n / n.length().max(1e-20);
    let t1 = v[1] - c;
    let e1 = t1 / t1.length().max(1e-20);
    let t2 = v[2] - c;
    let t2p = t2 - t2.dot(e0) * e0 - t2.dot(e1) * e1;
    let l2 = t2p.length().max(1e-20);
    let e2 = t2p / l2;
    FaceFrame {
        rotation: Mat3::from_cols(e0, e1, e2),
        scale: Vec3::new(epsilon, 0.5 * t1.length(), 0.5 * t2.dot(e2)),
    }
}

/// The position Σ αᵢ vᵢ on face `v` and the weights α = softmax(`logits`).
pub fn bary_mean(v: [Vec3; 3], logits: [f32; 3]) -> (Vec3, [f32; 3]) {
    let bary = softmax3(logits);
    (bary[0] * v[0] + bary[1] * v[1] + bary[2] * v[2], bary)
}

/// Forward: the bound Gaussian on face (v0, v1, v2) with barycentric logits `logits`.
pub fn bound_forward(v: [Vec3; 3], logits: [f32; 3], epsilon: f32) -> BoundGaussian {
    let (mean, bary) = bary_mean(v, logits);
    BoundGaussian {
        mean,
        frame: face_frame(v, epsilon),
        bary,
    }
}

impl FaceFrame {
    /// Σ = R·diag(S²)·Rᵀ.
    pub fn covariance(&self) -> Mat3 {
        self.rotation * Mat3::from_diagonal(self.scale * self.scale) * self.rotation.transpose()
    }

    /// The same covariance as a unit quaternion and log-scales for the rasterizer.
    /// [e0|e1|e2] may be a reflection; flipping e2 leaves Σ unchanged and makes it a
    /// rotation.
    pub fn quat_log_scale(&self) -> (Quat, Vec3) {
        let mut r = self.rotation;
        if r.determinant() < 0.0 {
            r.z_axis = -r.z_axis;
        }
        (
            Quat::from_mat3(&r).normalize(),
            self.scale.abs().max(Vec3::splat(1e-12)).ln(),
        )
    }
}

/// Gradients of one bound Gaussian's inputs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BoundGrads {
    pub v: [Vec3; 3],
    pub logits: [f32; 3],
}

/// Backward of [`face_frame`]: from ∂L/∂Σ (`v_cov`, the gradient w.r.t. all nine
/// entries of the symmetric matrix, itself symmetric; for a face carrying several splats,
/// the sum of theirs) to the face vertices.
pub fn frame_backward(v: [Vec3; 3], f: &FaceFrame, v_cov: Mat3) -> [Vec3; 3] {
    let r = f.rotation;
    let s = f.scale;
    let d = Mat3::from_diagonal(s * s);
    // Σ = R D Rᵀ with symmetric G = ∂L/∂Σ: ∂L/∂R = 2 G R D, ∂L/∂S_i = 2 S_i (Rᵀ G R)_ii.
    let g_r = 2.0 * v_cov * r * d;
    let rgr = r.transpose() * v_cov * r;
    let g_s = 2.0 * s * Vec3::new(rgr.x_axis.x, rgr.y_axis.y, rgr.z_axis.z);
    let (mut ge0, mut ge1, ge2) = (g_r.x_axis, g_r.y_axis, g_r.z_axis);
    let (e0, e1, e2) = (r.x_axis, r.y_axis, r.z_axis);

    let c = (v[0] + v[1] + v[2]) / 3.0;
    let a = v[1] - v[0];
    let b = v[2] - v[0];
    let n = a.cross(b);
    let t1 = v[1] - c;
    let t2 = v[2] - c;
    let t2p = t2 - t2.dot(e0) * e0 - t2.dot(e1) * e1;
    let (ln, l1, l2) = (
        n.length().max(1e-20),
        t1.length().max(1e-20),
        t2p.length().max(1e-20),
    );

    // S1 = ½‖t1‖; S2 = ½⟨t2, e2⟩ = ½‖t2⊥‖ (t2 − t2⊥ is orthogonal to e2).
    let mut gt1 = 0.5 * g_s.y * e1;
    let mut gt2p = 0.5 * g_s.z * e2;
    gt2p += (ge2 - ge2.dot(e2) * e2) / l2;
    // t2⊥ = t2 − ⟨t2,e0⟩e0 − ⟨t2,e1⟩e1.
    let gt2 = gt2p - e0 * e0.dot(gt2p) - e1 * e1.dot(gt2p);
    ge0 -= t2.dot(e0) * gt2p + gt2p.dot(e0) * t2;
    ge1 -= t2.dot(e1) * gt2p + gt2p.dot(e1) * t2;
    gt1 += (ge1 - ge1.dot(e1) * e1) / l1;
    let gn = (ge0 - ge0.dot(e0) * e0) / ln;
    let ga = b.cross(gn);
    let gb = gn.cross(a);

    // c is the vertex mean and t1, t2 subtract it.
    let gc_each = -(gt1 + gt2) / 3.0;
    [gc_each - ga - gb, gc_each + ga + gt1, gc_each + gb + gt2]
}

/// Backward of [`bary_mean`]: from ∂L/∂mean to the face vertices and the logits.
pub fn mean_backward(v: [Vec3; 3], bary: [f32; 3], v_mean: Vec3) -> BoundGrads {
    let ga_bary: [f32; 3] = std::array::from_fn(|i| v_mean.dot(v[i]));
    let mean_ga: f32 = (0..3).map(|i| bary[i] * ga_bary[i]).sum();
    BoundGrads {
        v: bary.map(|b| b * v_mean),
        logits: std::array::from_fn(|i| bary[i] * (ga_bary[i] - mean_ga)),
    }
}

/// Backward of [`bound_forward`]: from ∂L/∂mean and ∂L/∂Σ to the face vertices and
/// logits.
pub fn bound_backward(v: [Vec3; 3], g: &BoundGaussian, v_mean: Vec3, v_cov: Mat3) -> BoundGrads {
    let mut out = mean_backward(v, g.bary, v_mean);
    for (o, f) in out.v.iter_mut().zip(frame_backward(v, &g.frame, v_cov)) {
        *o += f;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::rng::{Rng, seeded};

    fn loss(v: [Vec3; 3], logits: [f32; 3], wm: Vec3, wc: Mat3) -> f64 {
        let g = bound_forward(v, logits, 0.05);
        let cov = g.frame.covariance();
        let mut l = wm.dot(g.mean) as f64;
        for (a, b) in cov.to_cols_array().iter().zip(wc.to_cols_array()) {
            l += (a * b) as f64;
        }
        l
    }

    #[test]
    fn gradients_match_finite_differences() {
        // Random non-degenerate triangles of unit size, a random linear loss on the mean
        // and a random symmetric loss on Σ (so every path — normal, e1, the Gram–Schmidt
        // step, both scales and the barycentric softmax — carries gradient). f32 central
        // differences with h = 1e-3 on O(1) values are good to ~1e-3 relative.
        let mut r = seeded(11);
        let mut rv = || Vec3::new(r.random(), r.random(), r.random()) * 2.0 - Vec3::ONE;
        for _ in 0..20 {
            let v = [rv(), rv(), rv()];
            if (v[1] - v[0]).cross(v[2] - v[0]).length() < 0.3 {
                continue;
            }
            let logits = [rv().x, rv().y, rv().z];
            let wm = rv();
            let m = Mat3::from_cols(rv(), rv(), rv());
            let wc = m + m.transpose();
            let g = bound_forward(v, logits, 0.05);
            let an = bound_backward(v, &g, wm, wc);
            let h = 1e-3;
            let scale =
                an.v.iter()
                    .flat_map(|x| x.to_array())
                    .chain(an.logits)
                    .fold(0.0f32, |a, b| a.max(b.abs()));
            for i in 0..3 {
                for k in 0..3 {
                    let (mut vp, mut vm) = (v, v);
                    vp[i][k] += h;
                    vm[i][k] -= h;
                    let fd =
                        (loss(vp, logits, wm, wc) - loss(vm, logits, wm, wc)) / (2.0 * h as f64);
                    let err = (fd as f32 - an.v[i][k]).abs() / scale;
                    assert!(err < 2e-3, "vertex {i} axis {k}: fd {fd} vs {}", an.v[i][k]);
                }
                let (mut lp, mut lm) = (logits, logits);
                lp[i] += h;
                lm[i] -= h;
                let fd = (loss(v, lp, wm, wc) - loss(v, lm, wm, wc)) / (2.0 * h as f64);
                let err = (fd as f32 - an.logits[i]).abs() / scale;
                assert!(err < 2e-3, "logit {i}: fd {fd} vs {}", an.logits[i]);
            }
        }
    }

    #[test]
    fn frame_matches_the_paper() {
        let v = [
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.2, 0.8, 0.0),
        ];
        let g = bound_forward(v, [0.0; 3], DEFAULT_EPSILON);
        assert!(
            (g.frame.rotation.x_axis - Vec3::Z).length() < 1e-6,
            "e0 is the normal"
        );
        let c = (v[0] + v[1] + v[2]) / 3.0;
        assert!((g.frame.rotation.y_axis - (v[1] - c).normalize()).length() < 1e-6);
        assert!(g.frame.rotation.z_axis.dot(g.frame.rotation.y_axis).abs() < 1e-6);
        assert!((g.frame.scale.y - 0.5 * (v[1] - c).length()).abs() < 1e-6);
        assert!(
            (g.mean - c).length() < 1e-6,
            "equal logits put it at the centroid"
        );
        let (q, ls) = g.frame.quat_log_scale();
        let back = Mat3::from_quat(q)
            * Mat3::from_diagonal((2.0 * ls).exp())
            * Mat3::from_quat(q).transpose();
        let diff = (back - g.frame.covariance()).to_cols_array();
        assert!(diff.iter().all(|d| d.abs() < 1e-6));
    }
}
