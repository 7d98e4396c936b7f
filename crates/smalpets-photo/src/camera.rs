//! The photo's camera, guessed: a photo carries no calibration we can trust, so the
//! focal length is that of a 50 mm lens on a 36 mm-wide full frame (the "normal" lens
//! most phone and camera photos are close to, about 40° across the long side), the
//! principal point is the image centre and the camera sits at the world origin looking
//! down +z (OpenCV axes). Depth then stands in for scale: the body is placed at the
//! distance where it covers the mask (see [`crate::silhouette_fit`]).

use crate::mask_box::bounding_box;
use glam::Affine3A;
use image::GrayImage;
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

/// The animal's box in a photo, `(x, y, w, h)`: the bounding box of `mask` (values
/// ≥ 128) grown by `margin` of its size on each side, within the photo; the whole photo
/// when the mask is empty.
pub fn animal_box(mask: &GrayImage, margin: f32) -> (u32, u32, u32, u32) {
    let (w, h) = mask.dimensions();
    let Some((x0, y0, x1, y1)) = bounding_box(mask.pixels().map(|p| p[0] >= 128), w as usize)
    else {
        return (0, 0, w, h);
    };
    let (x0, y0, x1, y1) = (x0 as u32, y0 as u32, x1 as u32, y1 as u32);
    let grow = |n: u32| (n as f32 * margin).round() as u32;
    let (mx, my) = (grow(x1 - x0), grow(y1 - y0));
    let (x0, y0) = (x0.saturating_sub(mx), y0.saturating_sub(my));
    let (x1, y1) = ((x1 + mx).min(w), (y1 + my).min(h));
    (x0, y0, x1 - x0, y1 - y0)
}

/// `camera` seeing only the box `(x, y, w, h)` of its image, at `size` pixels; its pose
/// is unchanged.
pub fn cropped(camera: &Camera, (x, y, w, h): (u32, u32, u32, u32), size: (u32, u32)) -> Camera {
    Camera {
        intrinsics: camera
            .intrinsics
            .cropped(x, y, w, h)
            .resized(size.0, size.1),
        ..*camera
    }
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

    #[test]
    fn the_animal_box_grows_within_the_photo_and_its_camera_sees_the_same_points() {
        let mask = GrayImage::from_fn(40, 30, |x, y| {
            image::Luma([if (10..20).contains(&x) && (5..15).contains(&y) {
                255
            } else {
                0
            }])
        });
        let bx = animal_box(&mask, 0.5);
        assert_eq!(
            bx,
            (5, 0, 20, 20),
            "grown by 5 px a side, clipped at the top"
        );
        assert_eq!(animal_box(&GrayImage::new(40, 30), 0.5), (0, 0, 40, 30));
        let photo = photo_camera(40, 30);
        let boxed = cropped(&photo, bx, (40, 40));
        let p = glam::Vec3::new(0.1, -0.05, 2.0);
        let (u, v, _) = photo.project(p).unwrap();
        let (bu, bv, _) = boxed.project(p).unwrap();
        assert!((bu - 2.0 * (u - 5.0)).abs() < 1e-4 && (bv - 2.0 * v).abs() < 1e-4);
    }
}
