//! The photo's camera, guessed: a photo carries no calibration we can trust, so the
//! focal length is that of a 50 mm lens on a 36 mm-wide full frame (the "normal" lens
//! most phone and camera photos are close to, about 40° across the long side), the
//! principal point is the image centre and the camera sits at the world origin looking
//! down +z (OpenCV axes). Depth then stands in for scale: the body is placed at the
//! distance where it covers the mask (see [`crate::silhouette_fit`]).

use glam::Affine3A;
use smalpets_core::camera::{Camera, Intrinsics, scaled_to_long_side};

/// Focal length over sensor width of the assumed lens (50 mm on 36 mm).
pub const FOCAL_OVER_LONG_SIDE: f32 = 50.0 / 36.0;

/// Intrinsics of a `width × height` photo under the 50 mm-equivalent guess.
pub fn guess_intrinsics(width: u32, height: u32) -> Intrinsics {
    Intrinsics::from_focal(
        FOCAL_OVER_LONG_SIDE * width.max(height) as f32,
        width,
        height,
    )
}

/// The photo's camera: the guessed intrinsics at the world origin (world = camera space).
pub fn photo_camera(width: u32, height: u32) -> Camera {
    Camera::new(guess_intrinsics(width, height), Affine3A::IDENTITY)
}

/// The same camera at a working resolution whose longer side is `long_side` pixels.
pub fn at_resolution(camera: &Camera, long_side: u32) -> Camera {
    let (nw, nh) = scaled_to_long_side(camera.width(), camera.height(), long_side);
    Camera {
        intrinsics: camera.intrinsics.resized(nw, nh),
        ..*camera
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifty_mm_is_about_forty_degrees_across() {
        let k = guess_intrinsics(600, 400);
        let fov_x = 2.0 * (0.5 * 600.0 / k.fx).atan();
        assert!((fov_x.to_degrees() - 39.6).abs() < 0.1);
        let small = at_resolution(&photo_camera(600, 400), 120);
        assert_eq!((small.width(), small.height()), (120, 80));
        assert!((small.intrinsics.fx - k.fx / 5.0).abs() < 1e-3);
    }
}
