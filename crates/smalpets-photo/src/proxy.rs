//! The textured proxy: the fitted body, subdivided and painted from the photo
//! ([`crate::texture`]) — the stand-in for an image-to-3D asset, handed to the normal
//! pipeline (views → fit → avatar) like any imported mesh. It stands in the photo's
//! level world (SMAL axes: z against gravity as the camera's assumed pitch has it, x
//! along the body's heading), not in the body's root frame: the root of a sitting or
//! lying body is pitched and rolled, and the avatar's turntable and animations would
//! stand on that tilt.
//!
//! With `canonical`, the proxy is re-posed to the neutral standing pose (θ = 0, β and
//! offsets kept) before it is handed on, so an avatar made from a sitting or lying
//! photo starts its animations from a clean rest pose (the paper's optional input
//! normalisation). Colours travel with the vertices, so the re-posed body keeps the
//! texture painted in the photo's pose.

use glam::{Affine3A, Quat, Vec3};
use image::{GrayImage, RgbaImage};
use smalpets_core::camera::Camera;
use smalpets_smal::{BodyModel, BodyParams, Lbs};

use crate::PhotoError;
use crate::silhouette_fit::BodyFit;
use crate::silhouette_fit::hypotheses::orientation;
use crate::subdivide::Subdivision;
use crate::texture::{VertexTexture, paint};

/// The proxy mesh and where the photo camera sees it from.
#[derive(Debug, Clone)]
pub struct Proxy {
    /// Vertices in the body model's frame, flat `V × 3`.
    pub verts: Vec<f32>,
    pub faces: Vec<[u32; 3]>,
    /// Linear RGBA per vertex.
    pub colours: Vec<[f32; 4]>,
    /// Photo camera space from the proxy's frame (exact for the fitted pose; for a
    /// canonical proxy, the frame it stands in).
    pub camera_from_proxy: Affine3A,
    /// The parameters `verts` were posed with before subdivision (the body's tilt in the
    /// level frame as its global orientation; no shift or scale): the body a fit on the
    /// proxy can start from ([`moved`] takes it into another frame).
    pub params: BodyParams,
    pub texture: VertexTexture,
}

/// `p` with its global transform composed after the similarity `m` (rotation, uniform
/// scale, shift): the body LBS then poses is `m` applied to the body of `p`.
pub fn moved(p: &BodyParams, m: Affine3A) -> BodyParams {
    let (scale, rot, shift) = m.to_scale_rotation_translation();
    let r0 = Quat::from_scaled_axis(Vec3::from(p.global_orient));
    BodyParams {
        global_orient: (rot * r0).to_scaled_axis().to_array(),
        scale: scale.x * p.scale,
        transl: (scale.x * (rot * Vec3::from(p.transl)) + shift).to_array(),
        ..p.clone()
    }
}

/// Builds the proxy of `fit` (seen by `camera` in `photo`, foreground `mask`), with
/// `levels` rounds of subdivision.
pub fn build_proxy(
    model: &BodyModel,
    fit: &BodyFit,
    camera: &Camera,
    photo: &RgbaImage,
    mask: &GrayImage,
    canonical: bool,
    levels: usize,
) -> Result<Proxy, PhotoError> {
    let sub = Subdivision::new(&model.faces, model.num_verts(), levels);
    let posed = sub.apply(&fit.verts, 3);
    let sym = model.sym_idx.as_deref().map(|s| sub.symmetry(s));
    let texture = paint(&posed, &sub.faces, sym.as_deref(), camera, photo, mask);
    let (camera_from_level, tilt) = level_frame(&fit.params);
    let local = BodyParams {
        global_orient: if canonical {
            [0.0; 3]
        } else {
            tilt.to_scaled_axis().to_array()
        },
        transl: [0.0; 3],
        scale: 1.0,
        pose: if canonical {
            vec![0.0; fit.params.pose.len()]
        } else {
            fit.params.pose.clone()
        },
        ..fit.params.clone()
    };
    let verts = sub.apply(&Lbs::new().forward(model, &local)?.verts, 3);
    Ok(Proxy {
        verts,
        faces: sub.faces,
        colours: texture
            .colours
            .iter()
            .map(|c| [c[0], c[1], c[2], 1.0])
            .collect(),
        camera_from_proxy: Affine3A::from_scale_rotation_translation(
            Vec3::splat(fit.params.scale),
            camera_from_level,
            Vec3::from(fit.params.transl),
        ),
        params: local,
        texture,
    })
}

/// The rotations that split the fitted body's camera-from-body rotation R into
/// (camera from level frame) · (tilt): the level frame is the photo's world under the
/// assumed camera pitch, turned about its up to the body's heading, so the tilt keeps
/// only pitch and roll.
fn level_frame(p: &BodyParams) -> (Quat, Quat) {
    let camera_from_world = Quat::from_mat3(&orientation(0.0));
    let world_from_body =
        camera_from_world.inverse() * Quat::from_scaled_axis(Vec3::from(p.global_orient));
    let fwd = world_from_body * Vec3::X;
    let heading = Quat::from_rotation_z(fwd.y.atan2(fwd.x));
    (
        camera_from_world * heading,
        (heading.inverse() * world_from_body).normalize(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_smal::Lbs;

    /// A body turned, moved, scaled and bent at one joint: nothing about it is special.
    fn bent_and_placed(model: &BodyModel) -> BodyParams {
        let mut p = BodyParams {
            global_orient: [0.3, -1.2, 0.4],
            transl: [0.5, -0.2, 3.0],
            scale: 1.3,
            ..BodyParams::zeros(model)
        };
        p.pose[3 * 5 + 1] = 0.7;
        p
    }

    #[test]
    fn the_level_frame_and_tilt_give_back_the_fitted_body_and_keep_no_heading() {
        let model = smalpets_smal::quadruped::builtin();
        let p = bent_and_placed(model);
        let (camera_from_level, tilt) = level_frame(&p);
        let local = BodyParams {
            global_orient: tilt.to_scaled_axis().to_array(),
            transl: [0.0; 3],
            scale: 1.0,
            ..p.clone()
        };
        let m = Affine3A::from_scale_rotation_translation(
            Vec3::splat(p.scale),
            camera_from_level,
            Vec3::from(p.transl),
        );
        let fitted = Lbs::new().forward(model, &p).unwrap().verts.clone();
        let level = Lbs::new().forward(model, &local).unwrap().verts.clone();
        for i in [0, 100, 2000] {
            let a = m.transform_point3(Vec3::from_slice(&level[3 * i..3 * i + 3]));
            assert!((a - Vec3::from_slice(&fitted[3 * i..3 * i + 3])).length() < 1e-4);
        }
        // The tilt turns forward only up or down, and the level frame's up is the
        // photo's up (−y in the image) under the camera's pitch.
        let fwd = tilt * Vec3::X;
        assert!(fwd.y.abs() < 1e-5 && fwd.x > 0.0, "{fwd}");
        let up = camera_from_level * Vec3::Z;
        let pitch = crate::silhouette_fit::hypotheses::CAMERA_PITCH_DEG.to_radians();
        assert!(
            up.x.abs() < 1e-5 && (up.y + pitch.cos()).abs() < 1e-5,
            "{up}"
        );
    }

    #[test]
    fn a_moved_body_is_the_body_moved() {
        let model = smalpets_smal::quadruped::builtin();
        let p = bent_and_placed(model);
        let m = Affine3A::from_scale_rotation_translation(
            Vec3::splat(0.4),
            Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2) * Quat::from_rotation_z(0.5),
            Vec3::new(0.1, 2.0, -0.3),
        );
        let body = Lbs::new().forward(model, &p).unwrap().verts.clone();
        let moved_body = Lbs::new()
            .forward(model, &moved(&p, m))
            .unwrap()
            .verts
            .clone();
        for i in [0, 100, 2000] {
            let a = m.transform_point3(Vec3::from_slice(&body[3 * i..3 * i + 3]));
            assert!((a - Vec3::from_slice(&moved_body[3 * i..3 * i + 3])).length() < 1e-4);
        }
    }
}
