//! The photo painted onto the fitted body: per-vertex colours of the (subdivided) body
//! mesh.
//!
//! 1. **Projection**: a z-buffer of the posed mesh at the photo's resolution decides
//!    which vertices the camera sees; a seen vertex that faces the camera and lands
//!    inside the (slightly eroded, so the background at the outline does not bleed in)
//!    mask takes the photo's colour there.
//! 2. **Symmetry**: an unseen vertex whose mirror partner (SMAL's left/right map) was
//!    seen takes its colour — the far side of the animal looks like the near side.
//! 3. **Diffusion**: what is still unpainted (under the belly, between the legs) takes
//!    the mean of its painted neighbours, ring by ring, until every vertex has a colour.
//!
//! Colours are linear RGB (glTF's vertex colour space); the photo is sRGB.

use glam::Vec3;
use image::{GrayImage, RgbaImage};
use smalpets_core::camera::Camera;
use smalpets_views::colour::decode_u8;

/// Per-vertex colours and how each was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct VertexTexture {
    /// Linear RGB per vertex.
    pub colours: Vec<[f32; 3]>,
    /// How many vertices took their colour from the photo, from the mirror, by diffusion.
    pub seen: usize,
    pub mirrored: usize,
    pub diffused: usize,
}

/// A vertex faces the camera when cos(normal, view ray) exceeds this: grazing views
/// smear one photo pixel over much surface.
const MIN_FACING: f32 = 0.15;

/// Camera depth per pixel of the mesh (`f32::INFINITY` where it does not cover).
pub fn depth_buffer(verts: &[f32], faces: &[[u32; 3]], camera: &Camera) -> Vec<f32> {
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let mut z = vec![f32::INFINITY; w * h];
    let proj: Vec<Option<(f32, f32, f32)>> = verts
        .chunks_exact(3)
        .map(|p| camera.project(Vec3::from_slice(p)))
        .collect();
    for f in faces {
        let [Some(a), Some(b), Some(c)] = f.map(|i| proj[i as usize]) else {
            continue;
        };
        let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = a.0.min(b.0).min(c.0).floor().max(0.0) as usize;
        let y0 = a.1.min(b.1).min(c.1).floor().max(0.0) as usize;
        let x1 = (a.0.max(b.0).max(c.0).ceil() as usize).min(w);
        let y1 = (a.1.max(b.1).max(c.1).ceil() as usize).min(h);
        for y in y0..y1 {
            for x in x0..x1 {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let w0 = ((b.0 - px) * (c.1 - py) - (b.1 - py) * (c.0 - px)) / area;
                let w1 = ((c.0 - px) * (a.1 - py) - (c.1 - py) * (a.0 - px)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                // 1/z is linear in screen space.
                let d = 1.0 / (w0 / a.2 + w1 / b.2 + w2 / c.2);
                let k = y * w + x;
                if d < z[k] {
                    z[k] = d;
                }
            }
        }
    }
    z
}

/// The mask shrunk by `r` pixels (a pixel stays foreground if its whole square
/// neighbourhood is).
fn eroded(mask: &GrayImage, r: u32) -> GrayImage {
    let (w, h) = mask.dimensions();
    GrayImage::from_fn(w, h, |x, y| {
        let ok = (y.saturating_sub(r)..(y + r + 1).min(h)).all(|yy| {
            (x.saturating_sub(r)..(x + r + 1).min(w)).all(|xx| mask.get_pixel(xx, yy)[0] >= 128)
        });
        image::Luma([if ok { 255 } else { 0 }])
    })
}

/// Vertex normals (area-weighted) of a flat `V × 3` mesh.
fn normals(verts: &[f32], faces: &[[u32; 3]]) -> Vec<Vec3> {
    let p = |i: u32| Vec3::from_slice(&verts[3 * i as usize..3 * i as usize + 3]);
    let mut n = vec![Vec3::ZERO; verts.len() / 3];
    for f in faces {
        let fnrm = (p(f[1]) - p(f[0])).cross(p(f[2]) - p(f[0]));
        for &i in f {
            n[i as usize] += fnrm;
        }
    }
    n.iter().map(|v| v.normalize_or_zero()).collect()
}

/// Bilinear sample of the photo in linear RGB at pixel position (u, v).
fn sample(photo: &RgbaImage, u: f32, v: f32) -> [f32; 3] {
    let (w, h) = photo.dimensions();
    let (x, y) = ((u - 0.5).max(0.0), (v - 0.5).max(0.0));
    let (x0, y0) = ((x as u32).min(w - 1), (y as u32).min(h - 1));
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let mut out = [0.0; 3];
    for (xx, yy, wt) in [
        (x0, y0, (1.0 - fx) * (1.0 - fy)),
        (x1, y0, fx * (1.0 - fy)),
        (x0, y1, (1.0 - fx) * fy),
        (x1, y1, fx * fy),
    ] {
        let p = photo.get_pixel(xx, yy);
        for c in 0..3 {
            out[c] += wt * decode_u8(p[c]);
        }
    }
    out
}

/// Paints the posed mesh (`verts` in the camera's world space) from `photo`, masked by
/// `mask` (photo-sized), then fills the unseen vertices through `sym` (the mirror map,
/// when the model has one) and by diffusion over the mesh. Vertices of no face keep
/// grey only if the mesh has no painted vertex at all.
pub fn paint(
    verts: &[f32],
    faces: &[[u32; 3]],
    sym: Option<&[u32]>,
    camera: &Camera,
    photo: &RgbaImage,
    mask: &GrayImage,
) -> VertexTexture {
    let nv = verts.len() / 3;
    let zbuf = depth_buffer(verts, faces, camera);
    let inside = eroded(mask, (photo.width().max(photo.height()) / 256).max(1));
    let nrm = normals(verts, faces);
    let (w, h) = (camera.width(), camera.height());
    let mut colours = vec![[0.5f32; 3]; nv];
    let mut known = vec![false; nv];
    let mut seen = 0;
    for i in 0..nv {
        let p = Vec3::from_slice(&verts[3 * i..3 * i + 3]);
        let Some((u, v, d)) = camera.project(p) else {
            continue;
        };
        if u < 0.0 || v < 0.0 || u >= w as f32 || v >= h as f32 {
            continue;
        }
        let (x, y) = (u as u32, v as u32);
        let facing = nrm[i].dot(-p.normalize_or_zero());
        let z = zbuf[(y * w + x) as usize];
        // A vertex is on the visible surface when it is no more than 1 % of its depth
        // behind the nearest surface at its pixel.
        if facing > MIN_FACING && d <= z * 1.01 && inside.get_pixel(x, y)[0] > 0 {
            colours[i] = sample(photo, u, v);
            known[i] = true;
            seen += 1;
        }
    }
    let mut mirrored = 0;
    if let Some(sym) = sym {
        let seen_now = known.clone();
        for i in 0..nv {
            let j = sym[i] as usize;
            if !known[i] && seen_now[j] {
                colours[i] = colours[j];
                known[i] = true;
                mirrored += 1;
            }
        }
    }
    let diffused = diffuse(faces, &mut colours, &mut known);
    VertexTexture {
        colours,
        seen,
        mirrored,
        diffused,
    }
}

/// Fills every vertex not `known` with the mean of its known neighbours, one ring per
/// pass; returns how many were filled. Vertices in components with no known vertex
/// stay as they are.
fn diffuse(faces: &[[u32; 3]], colours: &mut [[f32; 3]], known: &mut [bool]) -> usize {
    let nv = colours.len();
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            nbrs[a as usize].push(b);
            nbrs[b as usize].push(a);
        }
    }
    let mut filled = 0;
    loop {
        let ring: Vec<(usize, [f32; 3])> = (0..nv)
            .filter(|&i| !known[i])
            .filter_map(|i| {
                let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
                for &j in &nbrs[i] {
                    if known[j as usize] {
                        for c in 0..3 {
                            sum[c] += colours[j as usize][c];
                        }
                        n += 1.0;
                    }
                }
                (n > 0.0).then(|| (i, sum.map(|s| s / n)))
            })
            .collect();
        if ring.is_empty() {
            return filled;
        }
        filled += ring.len();
        for (i, c) in ring {
            colours[i] = c;
            known[i] = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::photo_camera;
    use smalpets_smal::{BodyParams, Lbs};

    /// The built-in body seen from its right side, painted from a photo that is red
    /// wherever the mask is: every vertex gets a colour, the near side from the photo,
    /// most of the far side through the mirror, the rest by diffusion — and all red.
    #[test]
    fn symmetry_and_diffusion_paint_every_vertex() {
        let model = smalpets_smal::quadruped::builtin();
        let params = BodyParams {
            global_orient: crate::silhouette_fit::hypotheses::axis_angle(
                crate::silhouette_fit::hypotheses::orientation(0.0),
            ),
            transl: [0.0, 0.0, 3.0],
            ..BodyParams::zeros(model)
        };
        let verts = Lbs::new().forward(model, &params).unwrap().verts.clone();
        let cam = photo_camera(96, 96);
        let zbuf = depth_buffer(&verts, &model.faces, &cam);
        let mask = GrayImage::from_fn(96, 96, |x, y| {
            image::Luma([if zbuf[(y * 96 + x) as usize].is_finite() {
                255
            } else {
                0
            }])
        });
        let photo = RgbaImage::from_pixel(96, 96, image::Rgba([255, 0, 0, 255]));
        let t = paint(
            &verts,
            &model.faces,
            model.sym_idx.as_deref(),
            &cam,
            &photo,
            &mask,
        );
        let nv = model.num_verts();
        assert_eq!(
            t.seen + t.mirrored + t.diffused,
            nv,
            "every vertex is painted"
        );
        assert!(t.seen > nv / 10, "the near side is seen: {}", t.seen);
        assert!(
            t.mirrored > t.seen / 2,
            "the far side mirrors it: {}",
            t.mirrored
        );
        assert!(t.colours.iter().all(|c| c[0] > 0.99 && c[1] < 0.01));
    }
}
