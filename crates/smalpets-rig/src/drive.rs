//! Driving an avatar: body parameters (through LBS) or a posed body mesh in, posed
//! Gaussians out, by the face-based skinning of paper §3.
//!
//! The avatar's skinning was baked on its fitted body mesh, so posing with the fitted
//! parameters reproduces its Gaussians; any other parameters (a pose, a motion frame)
//! move the mesh, the mesh's per-face frames move the Gaussians. A [`Driver`] keeps
//! the LBS cache, the face frames and the output cloud between frames, so animating
//! allocates nothing per frame.

use glam::{Mat3, Quat, Vec3};
use smalpets_core::rng::{Rng, seeded};
use smalpets_smal::{BodyModel, BodyParams, Lbs};
use smalpets_splat::Gaussians;

use crate::avatar::{Avatar, ModelId};
use crate::error::RigError;
use crate::skinning::{DEFAULT_K, FaceFrames, FaceSkinning};

/// Poses one avatar frame after frame.
#[derive(Debug)]
pub struct Driver<'a> {
    model: &'a BodyModel,
    avatar: &'a Avatar,
    lbs: Lbs,
    frames: FaceFrames,
    verts: Vec<f32>,
    out: Gaussians,
}

impl<'a> Driver<'a> {
    /// A driver for `avatar` on `model`; the avatar's body mesh must have the model's
    /// topology (check the model's identity with [`Avatar::check_model`] first).
    pub fn new(model: &'a BodyModel, avatar: &'a Avatar) -> Result<Self, RigError> {
        if avatar.faces != model.faces || avatar.rest_verts.len() != 3 * model.num_verts() {
            return Err(RigError::AvatarModel {
                model: model.name.clone(),
                verts: avatar.rest_verts.len() / 3,
                faces: avatar.faces.len(),
                model_verts: model.num_verts(),
                model_faces: model.num_faces(),
            });
        }
        Ok(Self {
            model,
            avatar,
            lbs: Lbs::new(),
            frames: FaceFrames::default(),
            verts: avatar.rest_verts.clone(),
            out: avatar.gaussians.clone(),
        })
    }

    pub fn avatar(&self) -> &Avatar {
        self.avatar
    }

    pub fn model(&self) -> &BodyModel {
        self.model
    }

    /// The Gaussians for the body posed by `params` (LBS, then face skinning).
    pub fn pose(&mut self, params: &BodyParams) -> Result<&Gaussians, RigError> {
        let posed = self.lbs.forward(self.model, params)?;
        self.verts.clone_from(&posed.verts);
        self.deform();
        Ok(&self.out)
    }

    /// The Gaussians for a body mesh given directly (`V × 3`, the body's topology, in
    /// the avatar's world frame).
    pub fn mesh(&mut self, verts: &[f32]) -> Result<&Gaussians, RigError> {
        if verts.len() != self.avatar.rest_verts.len() {
            return Err(RigError::Topology {
                path: "(mesh)".into(),
                got: verts.len() / 3,
                want: self.avatar.rest_verts.len() / 3,
            });
        }
        self.verts.clear();
        self.verts.extend_from_slice(verts);
        self.deform();
        Ok(&self.out)
    }

    /// The body mesh of the last [`Driver::pose`] or [`Driver::mesh`].
    pub fn verts(&self) -> &[f32] {
        &self.verts
    }

    /// The Gaussians of the last frame.
    pub fn gaussians(&self) -> &Gaussians {
        &self.out
    }

    fn deform(&mut self) {
        self.frames.update(&self.verts, &self.avatar.faces);
        self.avatar
            .skinning
            .deform(&self.avatar.gaussians, &self.frames, &mut self.out);
    }
}

/// An avatar without a fit: `n` flat Gaussians sampled uniformly over the surface of
/// `model` posed by `params`, lying in the surface, coloured from tan (belly) to
/// dark brown (back), bound by the paper's skinning. The quickest avatar to animate
/// (tests, previews of motions on a bare model).
pub fn surface_avatar(
    model: &BodyModel,
    params: &BodyParams,
    n: usize,
    seed: u64,
) -> Result<Avatar, RigError> {
    let verts = Lbs::new().forward(model, params)?.verts.clone();
    let v = |i: u32| Vec3::from_slice(&verts[3 * i as usize..3 * i as usize + 3]);
    let areas: Vec<f32> = model
        .faces
        .iter()
        .map(|f| 0.5 * (v(f[1]) - v(f[0])).cross(v(f[2]) - v(f[0])).length())
        .collect();
    let total: f32 = areas.iter().sum();
    let mut cumulative = Vec::with_capacity(areas.len());
    let mut acc = 0.0;
    for a in &areas {
        acc += a;
        cumulative.push(acc);
    }
    let (lo, hi) = verts
        .chunks_exact(3)
        .fold((f32::MAX, f32::MIN), |(l, h), p| (l.min(p[2]), h.max(p[2])));
    let radius = (total / n.max(1) as f32).sqrt() * 0.6;
    let mut rng = seeded(seed);
    let mut g = Gaussians::new(0);
    for _ in 0..n {
        let pick = rng.random::<f32>() * total;
        let k = cumulative
            .partition_point(|&c| c < pick)
            .min(areas.len() - 1);
        let f = model.faces[k];
        let (mut a, mut b) = (rng.random::<f32>(), rng.random::<f32>());
        if a + b > 1.0 {
            (a, b) = (1.0 - a, 1.0 - b);
        }
        let (p0, p1, p2) = (v(f[0]), v(f[1]), v(f[2]));
        let p = p0 + a * (p1 - p0) + b * (p2 - p0);
        let x = (p1 - p0).normalize_or(Vec3::X);
        let z = (p1 - p0).cross(p2 - p0).normalize_or(Vec3::Z);
        let q = Quat::from_mat3(&Mat3::from_cols(x, z.cross(x), z)).normalize();
        let t = ((p.z - lo) / (hi - lo).max(1e-6)).clamp(0.0, 1.0);
        let rgb = [0.8 - 0.55 * t, 0.6 - 0.45 * t, 0.4 - 0.32 * t]
            .map(smalpets_splat::gaussians::rgb_to_sh_dc);
        g.push(
            p.to_array(),
            [radius.ln(), radius.ln(), (0.25 * radius).ln()],
            [q.w, q.x, q.y, q.z],
            3.0,
            &rgb,
        );
    }
    let skinning = FaceSkinning::bake(&verts, &model.faces, &g, DEFAULT_K);
    Ok(Avatar {
        model: ModelId::of(model),
        params: params.clone(),
        rest_verts: verts,
        faces: model.faces.clone(),
        gaussians: g,
        skinning,
        up: [0.0, 0.0, 1.0],
        train_pixel: None,
        posture: "stand".into(),
        provenance: format!("{{\"source\":\"surface_avatar\",\"seed\":{seed}}}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_smal::quadruped;

    #[test]
    fn the_fitted_parameters_reproduce_the_avatar_and_a_pose_moves_it() {
        let m = quadruped::builtin();
        let mut base = BodyParams::zeros(m);
        base.betas[..m.family("dog").unwrap().mean.len()]
            .copy_from_slice(&m.family("dog").unwrap().mean);
        base.scale = 1.3;
        base.transl = [0.2, -0.1, 0.05];
        let av = surface_avatar(m, &base, 400, 1).unwrap();
        let mut d = Driver::new(m, &av).unwrap();
        let g = d.pose(&base).unwrap();
        let diff = g
            .means
            .iter()
            .zip(&av.gaussians.means)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(diff < 1e-4, "rest pose moved Gaussians by {diff}");
        let mut bent = base.clone();
        bent.pose[3 * m.joint_index("Head").unwrap() + 2] = 0.8;
        let moved = d.pose(&bent).unwrap().means.clone();
        let far = moved
            .iter()
            .zip(&av.gaussians.means)
            .filter(|(a, b)| (*a - *b).abs() > 1e-3)
            .count();
        assert!(
            far > 0 && far < moved.len() / 2,
            "the head turn moved {far} coordinates"
        );

        let other =
            smalpets_smal::synthetic::synthetic_model(smalpets_smal::synthetic::SyntheticSpec {
                verts: 50,
                betas: 2,
                influences: 2,
                posedirs: false,
                seed: 0,
            });
        let e = Driver::new(&other, &av).unwrap_err().to_string();
        assert!(e.contains("is not the topology of body model"), "{e}");
    }
}
