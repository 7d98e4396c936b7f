//! The hard silhouette of a mesh: which pixel centres some triangle covers. Not
//! differentiable, but far cheaper than the splat silhouette ([`super::render`]): the
//! body fit's leg search (336 poses × 16 views at 128 px) took 44 s with the splat
//! silhouette and under 2 s with this, which makes it the score of discrete searches.

use glam::Vec2;
use smalpets_core::camera::Camera;

/// Fills `out` (`h × w`, 1 covered, 0 not) with the coverage of the mesh (`verts` flat
/// `V × 3`) through `camera`. Both windings count; a triangle with a vertex behind the
/// camera is skipped (the body is always in front of the asset's cameras).
pub fn coverage(faces: &[[u32; 3]], verts: &[f32], camera: &Camera, out: &mut Vec<f32>) {
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    out.clear();
    out.resize(w * h, 0.0);
    let px: Vec<Option<Vec2>> = verts
        .chunks_exact(3)
        .map(|v| {
            camera
                .project(glam::Vec3::from_slice(v))
                .map(|(x, y, _)| Vec2::new(x, y))
        })
        .collect();
    for f in faces {
        let (Some(a), Some(b), Some(c)) = (px[f[0] as usize], px[f[1] as usize], px[f[2] as usize])
        else {
            continue;
        };
        let area = (b - a).perp_dot(c - a);
        if area == 0.0 {
            continue;
        }
        let lo = a.min(b).min(c);
        let hi = a.max(b).max(c);
        // Pixel (i, j) has its centre at (i + ½, j + ½).
        let x0 = (lo.x - 0.5).ceil().max(0.0) as usize;
        let y0 = (lo.y - 0.5).ceil().max(0.0) as usize;
        let x1 = ((hi.x - 0.5).floor() as isize).min(w as isize - 1);
        let y1 = ((hi.y - 0.5).floor() as isize).min(h as isize - 1);
        if x1 < x0 as isize || y1 < y0 as isize {
            continue;
        }
        let s = area.signum();
        for j in y0..=y1 as usize {
            for i in x0..=x1 as usize {
                let p = Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
                let inside = s * (b - a).perp_dot(p - a) >= 0.0
                    && s * (c - b).perp_dot(p - b) >= 0.0
                    && s * (a - c).perp_dot(p - c) >= 0.0;
                if inside {
                    out[j * w + i] = 1.0;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::camera::Intrinsics;

    /// A quad facing the camera covers the pixels whose centres it holds, and the hard
    /// coverage agrees with the splat silhouette thresholded at ½ (measured: the same
    /// 144 pixels).
    #[test]
    fn a_square_covers_its_pixels_as_the_splat_silhouette_does() {
        let (verts, faces) = crate::silhouette::test_square(12);
        let cam = Camera::new(
            Intrinsics::from_fov_y(0.8, 32, 32),
            glam::Affine3A::IDENTITY,
        );
        let mut hard = Vec::new();
        coverage(&faces, &verts, &cam, &mut hard);
        // The square spans ±0.5 at depth 3: ±fy/6 pixels about the centre.
        let half = cam.intrinsics.fy / 6.0;
        let inside = |i: usize| {
            let (x, y) = ((i % 32) as f32 + 0.5 - 16.0, (i / 32) as f32 + 0.5 - 16.0);
            x.abs() < half && y.abs() < half
        };
        for (i, &c) in hard.iter().enumerate() {
            assert_eq!(c == 1.0, inside(i), "pixel {i}");
        }
        let mut soft = crate::silhouette::SoftSilhouette::default();
        let alpha = soft.render(&faces, &verts, &cam).unwrap();
        let iou = crate::silhouette::hard_iou(alpha, &hard);
        assert!(iou > 0.97, "hard and splat silhouettes agree: IoU {iou}");
    }
}
