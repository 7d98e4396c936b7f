//! A shaded picture of a body mesh from a three-quarter front-left view (the side of
//! the SMAL "L" legs), framed to fit, through the views crate's mesh rasterizer. Used by
//! `smalpets model pose -o x.png` and by `smalpets demo`.

use std::path::Path;

use anyhow::Context;
use glam::Vec3;
use image::RgbaImage;
use smalpets_core::camera::{Camera, Intrinsics};
use smalpets_views::{Lighting, Mesh, MeshRenderOptions, render_mesh};

/// Body colour (linear RGBA): a warm, fur-like tan.
const BODY_COLOUR: [f32; 4] = [0.62, 0.45, 0.3, 1.0];
/// Backdrop (sRGB).
const BACKGROUND: [u8; 4] = [236, 236, 232, 255];

/// Renders `verts` (V × 3, SMAL frame) at `size` × `size` pixels.
pub fn render_body(verts: &[f32], faces: &[[u32; 3]], size: u32) -> RgbaImage {
    let pos: Vec<Vec3> = verts.chunks_exact(3).map(Vec3::from_slice).collect();
    let cam = frame(&pos, size);
    let mesh = Mesh::from_triangles(pos, faces.to_vec(), BODY_COLOUR);
    let opts = MeshRenderOptions {
        lighting: Lighting::Lambert,
        supersample: 2,
        background: BACKGROUND,
    };
    render_mesh(&mesh, &cam, &opts)
}

/// A camera from the front-left three-quarter view that fits `pos` into the picture.
fn frame(pos: &[Vec3], size: u32) -> Camera {
    frame_view(pos, size, Vec3::new(0.6, 1.0, 0.32).normalize(), Vec3::Z)
}

/// A camera looking along `-view` (unit, from the target towards the eye) with `up`
/// up, that fits `pos` into the picture: starting from the bounding sphere, the target
/// and distance are corrected three times from where the points actually project
/// (perspective makes near parts loom larger).
pub fn frame_view(pos: &[Vec3], size: u32, view: Vec3, up: Vec3) -> Camera {
    let (lo, hi) = pos.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(l, h), p| (l.min(*p), h.max(*p)),
    );
    let mut target = (lo + hi) * 0.5;
    let fov = 30f32.to_radians();
    let intrinsics = Intrinsics::from_fov_y(fov, size, size);
    let mut dist = (hi - lo).length().max(1e-6) / (fov * 0.5).tan() * 0.6;
    let look =
        |target: Vec3, dist: f32| Camera::look_at(intrinsics, target + dist * view, target, up);
    for _ in 0..3 {
        let cam = look(target, dist);
        let (mut u0, mut u1, mut v0, mut v1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
        for p in pos {
            if let Some((u, v, _)) = cam.project(*p) {
                (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
            }
        }
        let half = size as f32 * 0.5;
        let fwd = -view;
        let right = fwd.cross(up).normalize();
        let down = fwd.cross(right);
        let world_per_px = dist / intrinsics.fx;
        target +=
            world_per_px * ((0.5 * (u0 + u1) - half) * right + (0.5 * (v0 + v1) - half) * down);
        let fill = ((u1 - u0).max(v1 - v0) / size as f32).max(1e-3);
        dist *= fill / 0.9;
    }
    look(target, dist)
}

/// Encodes `img` as PNG and writes it atomically.
pub fn write_png(path: &Path, img: &RgbaImage) -> anyhow::Result<()> {
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .context("cannot encode the PNG")?;
    Ok(smalpets_core::atomic::write_atomic(path, &bytes)?)
}
