//! A small synthetic avatar on the built-in quadruped (no fit needed) and a leg-swing
//! clip, shared by the export tests.

#![allow(dead_code)] // each test file uses its own part of this

use glam::Vec3;
use smalpets_core::rng::{Rng, seeded};
use smalpets_export::Clip;
use smalpets_rig::avatar::{Avatar, ModelId};
use smalpets_rig::skinning::FaceSkinning;
use smalpets_smal::{BodyModel, BodyParams, Lbs};
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::{logit, rgb_to_sh_dc};

pub fn model() -> &'static BodyModel {
    smalpets_smal::quadruped::builtin()
}

/// The display colour the synthetic coat has at a point: a red ramp along the body,
/// constant green and blue.
pub fn coat(p: Vec3) -> Vec3 {
    Vec3::new((0.3 + 0.5 * (p.x + 0.5)).clamp(0.0, 1.0), 0.4, 0.25)
}

/// The avatar's fitted parameters: a shape, a slight pose and a global similarity.
pub fn fitted_params(model: &BodyModel) -> BodyParams {
    let mut p = BodyParams::zeros(model);
    p.betas[0] = 0.3;
    p.betas[1] = -0.2;
    let j = model.joint_index("Neck").unwrap();
    p.pose[3 * j + 1] = -0.2;
    p.global_orient = [0.0, 0.0, 0.3];
    p.transl = [0.1, -0.2, 0.05];
    p.scale = 1.2;
    let mut r = seeded(5);
    p.offsets = Some(
        (0..3 * model.num_verts())
            .map(|_| 0.002 * (r.random::<f32>() - 0.5))
            .collect(),
    );
    p
}

/// `per_face` Gaussians on every face of the fitted body, coloured by [`coat`], bound
/// by the paper's face skinning.
pub fn avatar(per_face: usize) -> Avatar {
    let model = model();
    let params = fitted_params(model);
    let verts = Lbs::new().forward(model, &params).unwrap().verts.clone();
    let mut r = seeded(7);
    let mut g = Gaussians::new(1);
    let v = |i: u32| Vec3::from_slice(&verts[3 * i as usize..3 * i as usize + 3]);
    for f in &model.faces {
        for _ in 0..per_face {
            let (mut a, mut b) = (r.random::<f32>(), r.random::<f32>());
            if a + b > 1.0 {
                (a, b) = (1.0 - a, 1.0 - b);
            }
            let p = v(f[0]) + a * (v(f[1]) - v(f[0])) + b * (v(f[2]) - v(f[0]));
            let c = coat(p);
            let mut sh = [0.0; 12];
            sh[..3].copy_from_slice(&[rgb_to_sh_dc(c.x), rgb_to_sh_dc(c.y), rgb_to_sh_dc(c.z)]);
            sh[3..]
                .iter_mut()
                .for_each(|s| *s = 0.05 * (r.random::<f32>() - 0.5));
            g.push(
                p.to_array(),
                [-5.0, -5.0, -6.0],
                [0.9, 0.1, 0.3, -0.2],
                logit(0.8),
                &sh,
            );
        }
    }
    let skinning = FaceSkinning::bake(&verts, &model.faces, &g, 10);
    Avatar {
        model: ModelId::of(model),
        params,
        rest_verts: verts,
        faces: model.faces.clone(),
        gaussians: g,
        skinning,
        up: [0.0, 0.0, 1.0],
        train_pixel: None,
        posture: "stand".into(),
        provenance: "{\"source\":\"synthetic test avatar\"}".into(),
    }
}

/// A leg swing with a tail wag and root motion, starting from the avatar's pose.
pub fn leg_swing(model: &BodyModel, base: &BodyParams, frames: usize) -> Clip {
    let leg = model.joint_index("LLeg1").unwrap();
    let back = model.joint_index("RLegBack1").unwrap();
    let tail = model.joint_index("Tail1").unwrap();
    let frames = (0..frames)
        .map(|k| {
            let t = k as f32 / frames as f32 * std::f32::consts::TAU;
            let mut p = base.clone();
            p.pose[3 * leg + 1] = 0.7 * t.sin();
            p.pose[3 * back + 1] = -0.5 * t.sin();
            p.pose[3 * tail + 2] = 0.6 * (2.0 * t).sin();
            p.pose[3 * tail] = 0.2;
            p.transl[0] += 0.05 * k as f32;
            p.global_orient[2] += 0.1 * t.sin();
            p
        })
        .collect();
    Clip {
        name: "leg swing".into(),
        fps: 12.0,
        frames,
    }
}
