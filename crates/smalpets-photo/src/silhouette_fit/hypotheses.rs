//! Starting points of the silhouette fit: which way the animal faces, and where it is.
//!
//! A single silhouette is ambiguous (left/right, front/back, near/far), and gradient
//! descent from one start falls into the nearest explanation. So the fit starts from
//! several headings about the vertical axis — side views facing right and left, the
//! four three-quarter views, and the front view — under a camera looking down 10°
//! (how people photograph pets), runs a short coarse fit from each, and keeps the one
//! whose silhouette matches best.
//!
//! Pets are photographed sitting and lying as often as standing, and a standing body
//! explains a sitting silhouette only by a wrong view (e.g. end-on from behind). So
//! each heading is tried in three starting poses: standing (θ = 0) and the final poses
//! of the motion library's `sit` and `lie_down`; the pose prior then pulls θ towards
//! the starting pose it came from, not towards standing.
//!
//! Placement: the body's rest shape, turned, is put on the ray through the mask's
//! bounding-box centre, at the depth where its projected bounding box has the mask's
//! bounding-box area.

use glam::{Mat3, Quat, Vec3};
use smalpets_core::camera::Camera;

/// Headings (degrees about the animal's up axis; 0 = side view, facing image right;
/// 180 = facing left; −90 = facing the camera).
pub const HEADINGS_DEG: [f32; 7] = [0.0, 180.0, 45.0, 135.0, -45.0, -135.0, -90.0];

/// How far the camera looks down on the animal.
pub const CAMERA_PITCH_DEG: f32 = 10.0;

/// Starting poses: postures of [`smalpets_rig::motion::posture`] (the rest pose and the
/// held end poses of the library's `sit` and `lie_down`).
pub const START_POSES: [&str; 3] = ["stand", "sit", "lie_down"];

/// Camera-from-SMAL rotation of a heading: SMAL's up (+z) to the image's up (−y),
/// forward (+x) to image right at heading 0, then turned by the heading about up and
/// tilted by the camera pitch.
pub fn orientation(heading_deg: f32) -> Mat3 {
    let smal_to_camera = Mat3::from_cols(Vec3::X, Vec3::Z, Vec3::NEG_Y);
    Mat3::from_rotation_x(CAMERA_PITCH_DEG.to_radians())
        * smal_to_camera
        * Mat3::from_rotation_z(heading_deg.to_radians())
}

/// The scene's up (against gravity) in camera space: image up, tilted by the camera pitch.
pub fn scene_up() -> Vec3 {
    orientation(0.0) * Vec3::Z
}

/// Axis-angle of a rotation matrix.
pub fn axis_angle(r: Mat3) -> [f32; 3] {
    let (axis, angle) = Quat::from_mat3(&r).normalize().to_axis_angle();
    (axis * angle).to_array()
}

/// Translation (camera space) that puts `rest` (the unposed body, flat `V × 3`),
/// turned by `rotation`, over the mask's bounding box `bbox` in `camera`.
pub fn placement(
    rest: &[f32],
    rotation: Mat3,
    camera: &Camera,
    bbox: (f32, f32, f32, f32),
) -> Vec3 {
    let (lo, hi) = rest
        .chunks_exact(3)
        .map(|p| rotation * Vec3::from_slice(p))
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), p| {
            (l.min(p), h.max(p))
        });
    let k = &camera.intrinsics;
    let (bw, bh) = ((bbox.2 - bbox.0).max(1.0), (bbox.3 - bbox.1).max(1.0));
    let extent = hi - lo;
    let depth = k.fx * ((extent.x * extent.y) / (bw * bh)).sqrt();
    let (u, v) = (0.5 * (bbox.0 + bbox.2), 0.5 * (bbox.1 + bbox.3));
    let on_ray = Vec3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0) * depth;
    on_ray - 0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headings_point_where_they_say() {
        let pitchless =
            |h: f32| Mat3::from_rotation_x(-CAMERA_PITCH_DEG.to_radians()) * orientation(h);
        assert!(
            (pitchless(0.0) * Vec3::X - Vec3::X).length() < 1e-6,
            "faces right"
        );
        assert!(
            (pitchless(180.0) * Vec3::X + Vec3::X).length() < 1e-6,
            "faces left"
        );
        assert!(
            (pitchless(-90.0) * Vec3::X + Vec3::Z).length() < 1e-6,
            "faces the camera"
        );
        assert!(
            (pitchless(45.0) * Vec3::Z + Vec3::Y).length() < 1e-6,
            "up is up"
        );
        let r = orientation(135.0);
        let back = Mat3::from_quat(Quat::from_scaled_axis(Vec3::from(axis_angle(r))));
        assert!((back - r).to_cols_array().iter().all(|d| d.abs() < 1e-5));
    }
}
