//! Pinhole cameras in one internal convention.
//!
//! **Internal convention (OpenCV):** camera space has +x right, +y down, +z forward (the
//! viewing direction); a world point `p` maps to camera space as `camera_from_world * p`
//! and projects to pixel `(fx·x/z + cx, fy·y/z + cy)`, pixel centres at half-integers
//! (pixel (0,0) covers [0,1)²). World space is right-handed; the SMAL frame has +z up.
//!
//! nerfstudio / Blender `transforms.json` store `transform_matrix` = world_from_camera in
//! **OpenGL** axes (+x right, +y up, +z backward); [`Camera::from_nerfstudio`] and
//! [`Camera::to_nerfstudio`] convert by flipping the camera's y and z axes.

use glam::{Affine3A, Mat3, Mat4, Vec3};

/// Pinhole intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    pub width: u32,
    pub height: u32,
}

impl Intrinsics {
    /// Square-pixel intrinsics from a vertical field of view, principal point centred.
    pub fn from_fov_y(fov_y_rad: f32, width: u32, height: u32) -> Self {
        Self::from_focal(0.5 * height as f32 / (0.5 * fov_y_rad).tan(), width, height)
    }

    /// Square-pixel intrinsics of focal length `f` pixels, principal point centred.
    pub fn from_focal(f: f32, width: u32, height: u32) -> Self {
        Self {
            fx: f,
            fy: f,
            cx: 0.5 * width as f32,
            cy: 0.5 * height as f32,
            width,
            height,
        }
    }

    /// Vertical field of view in radians.
    pub fn fov_y_rad(&self) -> f32 {
        2.0 * (0.5 * self.height as f32 / self.fy).atan()
    }

    /// The camera of the `w × h` window at `(x, y)` of this camera's image (the principal
    /// point moves, the focal lengths stay): a crop, to be [`Intrinsics::resized`] after.
    pub fn cropped(&self, x: u32, y: u32, w: u32, h: u32) -> Self {
        Self {
            cx: self.cx - x as f32,
            cy: self.cy - y as f32,
            width: w,
            height: h,
            ..*self
        }
    }

    /// The same camera at another resolution (focal lengths and centre scale along).
    pub fn resized(&self, width: u32, height: u32) -> Self {
        let sx = width as f32 / self.width as f32;
        let sy = height as f32 / self.height as f32;
        Self {
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: self.cx * sx,
            cy: self.cy * sy,
            width,
            height,
        }
    }
}

/// The size of a `w × h` picture scaled so that its longer side has `long_side` pixels,
/// each side rounded and at least 1: how every training view, score and crop is sized.
pub fn scaled_to_long_side(w: u32, h: u32, long_side: u32) -> (u32, u32) {
    let s = long_side as f32 / w.max(h).max(1) as f32;
    (
        ((w as f32 * s).round() as u32).max(1),
        ((h as f32 * s).round() as u32).max(1),
    )
}

/// A pinhole camera: intrinsics, a rigid world→camera pose (OpenCV axes) and a near plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub intrinsics: Intrinsics,
    /// Rigid transform taking world points into camera space (OpenCV axes).
    pub camera_from_world: Affine3A,
    /// Points closer than this (camera z) are not drawn.
    pub near: f32,
}

/// OpenCV ↔ OpenGL camera axes: flip y and z (its own inverse).
const CV_FROM_GL: Mat3 = Mat3::from_cols(Vec3::X, Vec3::NEG_Y, Vec3::NEG_Z);

impl Camera {
    pub const DEFAULT_NEAR: f32 = 0.01;

    pub fn new(intrinsics: Intrinsics, camera_from_world: Affine3A) -> Self {
        Self {
            intrinsics,
            camera_from_world,
            near: Self::DEFAULT_NEAR,
        }
    }

    /// A camera at `eye` looking at `target`, with `up` pointing up in the image.
    pub fn look_at(intrinsics: Intrinsics, eye: Vec3, target: Vec3, up: Vec3) -> Self {
        let fwd = (target - eye).normalize();
        let right = fwd.cross(up).normalize();
        let down = fwd.cross(right);
        // Rows of the rotation are the camera axes in world coordinates.
        let rot_world_from_cam = Mat3::from_cols(right, down, fwd);
        let world_from_camera = Affine3A::from_mat3_translation(rot_world_from_cam, eye);
        Self::new(intrinsics, world_from_camera.inverse())
    }

    pub fn world_from_camera(&self) -> Affine3A {
        self.camera_from_world.inverse()
    }

    /// Camera centre in world space.
    pub fn position(&self) -> Vec3 {
        self.world_from_camera().translation.into()
    }

    pub fn width(&self) -> u32 {
        self.intrinsics.width
    }

    pub fn height(&self) -> u32 {
        self.intrinsics.height
    }

    /// Projects a world point to pixel coordinates and camera depth (None behind `near`).
    pub fn project(&self, p_in_world: Vec3) -> Option<(f32, f32, f32)> {
        let p = self.camera_from_world.transform_point3(p_in_world);
        if p.z < self.near {
            return None;
        }
        let k = &self.intrinsics;
        Some((k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy, p.z))
    }

    /// How wide one pixel is at world point `p` (world units; None behind `near`).
    pub fn pixel_size_at(&self, p_in_world: Vec3) -> Option<f32> {
        let z = self.camera_from_world.transform_point3(p_in_world).z;
        (z >= self.near).then(|| z / self.intrinsics.fx)
    }

    /// The OpenCV world_from_camera 4×4 matrix (the COLMAP/OpenCV convention).
    pub fn to_opencv_world_from_camera(&self) -> Mat4 {
        Mat4::from(self.world_from_camera())
    }

    /// From an OpenCV world_from_camera matrix.
    pub fn from_opencv_world_from_camera(intrinsics: Intrinsics, world_from_camera: Mat4) -> Self {
        Self::new(intrinsics, Affine3A::from_mat4(world_from_camera).inverse())
    }

    /// The nerfstudio / Blender `transform_matrix` (world_from_camera, OpenGL axes).
    pub fn to_nerfstudio(&self) -> Mat4 {
        let w = self.world_from_camera();
        Mat4::from(Affine3A::from_mat3_translation(
            Mat3::from(w.matrix3) * CV_FROM_GL,
            w.translation.into(),
        ))
    }

    /// From a nerfstudio / Blender `transform_matrix` (world_from_camera, OpenGL axes).
    pub fn from_nerfstudio(intrinsics: Intrinsics, transform_matrix: Mat4) -> Self {
        let a = Affine3A::from_mat4(transform_matrix);
        let world_from_camera = Affine3A::from_mat3_translation(
            Mat3::from(a.matrix3) * CV_FROM_GL,
            a.translation.into(),
        );
        Self::new(intrinsics, world_from_camera.inverse())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_side_scaling_keeps_the_aspect_and_never_reaches_zero() {
        assert_eq!(scaled_to_long_side(640, 480, 128), (128, 96));
        assert_eq!(scaled_to_long_side(480, 640, 128), (96, 128));
        assert_eq!(scaled_to_long_side(3, 1000, 10), (1, 10));
    }

    fn cam() -> Camera {
        Camera::look_at(
            Intrinsics::from_fov_y(40f32.to_radians(), 64, 48),
            Vec3::new(2.0, 0.5, 0.3),
            Vec3::ZERO,
            Vec3::Z,
        )
    }

    #[test]
    fn look_at_centres_target_and_keeps_up_up() {
        let c = cam();
        let (u, v, z) = c.project(Vec3::ZERO).unwrap();
        assert!((u - 32.0).abs() < 1e-4 && (v - 24.0).abs() < 1e-4 && z > 0.0);
        // A point above the target appears higher in the image (smaller v).
        let (_, v_up, _) = c.project(Vec3::new(0.0, 0.0, 0.1)).unwrap();
        assert!(v_up < v);
    }

    #[test]
    fn nerfstudio_round_trip_and_axes() {
        let c = cam();
        let m = c.to_nerfstudio();
        let back = Camera::from_nerfstudio(c.intrinsics, m);
        let d = Mat4::from(back.camera_from_world) - Mat4::from(c.camera_from_world);
        assert!(d.to_cols_array().iter().all(|x| x.abs() < 1e-5));
        // OpenGL cameras look down their -z axis.
        let look_gl = -m.z_axis.truncate();
        let look_cv = Mat4::from(c.world_from_camera()).z_axis.truncate();
        assert!((look_gl - look_cv).length() < 1e-5);
    }

    #[test]
    fn fov_round_trip() {
        let k = Intrinsics::from_fov_y(0.7, 100, 80);
        assert!((k.fov_y_rad() - 0.7).abs() < 1e-6);
    }
}
