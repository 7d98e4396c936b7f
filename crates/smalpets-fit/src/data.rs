//! The training views: a dataset's cameras and images at the training resolution,
//! stored premultiplied so any background can be composited per step.
//!
//! Images are resized premultiplied (a straight-alpha resize would bleed the
//! background colour of transparent pixels into the animal's outline), and values are
//! the PNGs' sRGB bytes / 255, the space 3DGS trains in.

use image::RgbaImage;
use smalpets_core::camera::{Camera, scaled_to_long_side};

/// One training view.
#[derive(Debug, Clone)]
pub struct View {
    pub camera: Camera,
    /// Premultiplied RGB, `h × w × 3`.
    pub rgb_premul: Vec<f32>,
    /// Coverage, `h × w`.
    pub alpha: Vec<f32>,
}

impl View {
    /// The image composited over `background`, written into `out` (`h × w × 3`).
    pub fn composite(&self, background: [f32; 3], out: &mut Vec<f32>) {
        out.resize(self.rgb_premul.len(), 0.0);
        for (p, (&a, px)) in self
            .alpha
            .iter()
            .zip(self.rgb_premul.chunks_exact(3))
            .enumerate()
        {
            for c in 0..3 {
                out[3 * p + c] = px[c] + (1.0 - a) * background[c];
            }
        }
    }
}

/// All views of a dataset at one resolution, split into training and held-out views.
#[derive(Debug, Clone)]
pub struct TrainData {
    pub views: Vec<View>,
    pub train: Vec<usize>,
    pub test: Vec<usize>,
}

impl TrainData {
    /// Resizes every image (and its camera) so the longer side is `size` pixels.
    pub fn new(
        cameras: &[Camera],
        images: &[RgbaImage],
        train: Vec<usize>,
        test: Vec<usize>,
        size: u32,
    ) -> Self {
        let views = cameras
            .iter()
            .zip(images)
            .map(|(cam, img)| {
                let (w, h) = img.dimensions();
                let (nw, nh) = scaled_to_long_side(w, h, size);
                let mut pm = img.clone();
                for p in pm.pixels_mut() {
                    let a = p[3] as u32;
                    for c in 0..3 {
                        p[c] = ((p[c] as u32 * a + 127) / 255) as u8;
                    }
                }
                let small = if (nw, nh) == (w, h) {
                    pm
                } else {
                    image::imageops::resize(&pm, nw, nh, image::imageops::FilterType::Triangle)
                };
                let mut camera = *cam;
                camera.intrinsics = cam.intrinsics.resized(nw, nh);
                let n = (nw * nh) as usize;
                let mut rgb_premul = Vec::with_capacity(3 * n);
                let mut alpha = Vec::with_capacity(n);
                for p in small.pixels() {
                    rgb_premul.extend(p.0[..3].iter().map(|&v| v as f32 / 255.0));
                    alpha.push(p[3] as f32 / 255.0);
                }
                View {
                    camera,
                    rgb_premul,
                    alpha,
                }
            })
            .collect();
        Self { views, train, test }
    }
}

impl TrainData {
    /// The scene extent of 3DGS: 1.1 × the largest camera distance from the origin
    /// (the centre the views look at); density control measures sizes against it.
    pub fn extent(&self) -> f32 {
        1.1 * self
            .views
            .iter()
            .map(|v| v.camera.position().length())
            .fold(0.0, f32::max)
    }

    /// The training views' indices, each once (a view can be listed several times to
    /// weigh it).
    /// The median over the training views of how wide a pixel is at `p` (world units):
    /// the footprint the Gaussians there were trained at.
    pub fn pixel_size_at(&self, p: glam::Vec3) -> Option<f32> {
        let mut sizes: Vec<f32> = self
            .train_indices()
            .iter()
            .filter_map(|&i| self.views[i].camera.pixel_size_at(p))
            .collect();
        sizes.sort_by(f32::total_cmp);
        sizes.get(sizes.len() / 2).copied()
    }

    pub fn train_indices(&self) -> Vec<usize> {
        let mut seen = vec![false; self.views.len()];
        self.train
            .iter()
            .copied()
            .filter(|&i| !std::mem::replace(&mut seen[i], true))
            .collect()
    }

    /// The held-out views (all views when none are held out).
    pub fn test_views(&self) -> Vec<&View> {
        let idx = if self.test.is_empty() {
            &self.train
        } else {
            &self.test
        };
        idx.iter().map(|&i| &self.views[i]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::camera::Intrinsics;

    #[test]
    fn resize_keeps_premultiplied_colour_and_scales_the_camera() {
        let mut img = RgbaImage::new(8, 8);
        for (x, _, p) in img.enumerate_pixels_mut() {
            // Left half opaque red, right half transparent "green" that must not bleed.
            *p = if x < 4 {
                image::Rgba([255, 0, 0, 255])
            } else {
                image::Rgba([0, 255, 0, 0])
            };
        }
        let cam = Camera::look_at(
            Intrinsics::from_fov_y(0.7, 8, 8),
            glam::Vec3::new(2.0, 0.0, 0.0),
            glam::Vec3::ZERO,
            glam::Vec3::Z,
        );
        let d = TrainData::new(&[cam], &[img], vec![0], vec![], 4);
        let v = &d.views[0];
        assert_eq!(v.camera.width(), 4);
        assert!((v.camera.intrinsics.fy - cam.intrinsics.fy / 2.0).abs() < 1e-5);
        assert!(
            v.rgb_premul.chunks(3).all(|p| p[1] == 0.0),
            "no green bleeds in"
        );
        let mut out = Vec::new();
        v.composite([1.0, 1.0, 1.0], &mut out);
        assert_eq!(&out[..3], &[1.0, 0.0, 0.0]);
        assert_eq!(&out[9..12], &[1.0, 1.0, 1.0]);
    }
}
