//! What a pose fit to an avatar's picture learns from the avatar's Gaussians, beyond
//! its body: the rim by which they reach past the body's outline (fur, the splats'
//! footprints), by which the body's silhouette is dilated before it is compared with an
//! outline the Gaussians drew (so that the Gaussians, not the bare body, meet it;
//! eroding the outline instead thinned a leg of a 128 px target to a pixel and lost
//! it), and their colours, which tell apart what one outline cannot: a body facing
//! three-quarters towards the camera from its mirror image facing away.

use image::RgbaImage;
use smalpets_core::camera::Camera;
use smalpets_fit::silhouette::coverage;
use smalpets_raster::{Rasterizer, RenderOptions};
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::Driver;
use smalpets_smal::{BodyModel, BodyParams};

use crate::PhotoError;

/// How far (pixels at `camera`) the avatar's Gaussians, posed by `params`, reach past its
/// body's outline on average: the area they cover beyond the body's, over the body's
/// outline length; 0 where they cover less.
pub fn rim_px(
    model: &BodyModel,
    avatar: &Avatar,
    params: &BodyParams,
    camera: &Camera,
) -> Result<f32, PhotoError> {
    let mut driver = Driver::new(model, avatar)?;
    let g = driver.pose(params)?;
    let mut raster = Rasterizer::default();
    let out = raster.render(g, camera, &RenderOptions::default())?;
    let splats = out.alpha.iter().filter(|&&a| a >= 0.5).count();
    let mut body = Vec::new();
    coverage(&model.faces, driver.verts(), camera, &mut body);
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let on = |x: usize, y: usize| body[y * w + x] >= 0.5;
    let (mut area, mut outline) = (0usize, 0usize);
    for y in 0..h {
        for x in 0..w {
            if !on(x, y) {
                continue;
            }
            area += 1;
            let edge = x == 0
                || y == 0
                || x + 1 == w
                || y + 1 == h
                || !on(x - 1, y)
                || !on(x + 1, y)
                || !on(x, y - 1)
                || !on(x, y + 1);
            outline += edge as usize;
        }
    }
    Ok((splats as f32 - area as f32).max(0.0) / outline.max(1) as f32)
}

/// The mean absolute colour difference (0–1 per channel) between the avatar's
/// Gaussians posed by `params` and seen through `camera`, and `photo` (at the camera's
/// size), over the pixels both the render and `mask` (≥ ½) cover; 1 where they share
/// none.
pub fn colour_error(
    model: &BodyModel,
    avatar: &Avatar,
    params: &BodyParams,
    camera: &Camera,
    photo: &RgbaImage,
    mask: &[f32],
) -> Result<f32, PhotoError> {
    let mut driver = Driver::new(model, avatar)?;
    let g = driver.pose(params)?;
    let mut raster = Rasterizer::default();
    let out = raster.render(g, camera, &RenderOptions::default())?;
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (i, p) in photo.pixels().enumerate() {
        let a = out.alpha[i];
        if a < 0.5 || mask[i] < 0.5 {
            continue;
        }
        for c in 0..3 {
            let rendered = (out.rgb[3 * i + c] / a).clamp(0.0, 1.0);
            sum += f64::from((rendered - p[c] as f32 / 255.0).abs());
        }
        n += 3;
    }
    Ok(if n == 0 { 1.0 } else { (sum / n as f64) as f32 })
}

/// `alpha` (`w × h`) grown by a disc of radius `r` pixels (each pixel the largest value
/// within `r`) into `out`, with the pixel each value came from in `from`, so that a
/// gradient on the grown image can be sent back ([`route_back`]). Below half a pixel,
/// a copy.
pub fn dilate(
    alpha: &[f32],
    (w, h): (usize, usize),
    r: f32,
    out: &mut Vec<f32>,
    from: &mut Vec<u32>,
) {
    out.clear();
    from.clear();
    let k = if r < 0.5 { 0 } else { r.ceil() as isize };
    let disc: Vec<(isize, isize)> = (-k..=k)
        .flat_map(|dy| (-k..=k).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| ((dx * dx + dy * dy) as f32) <= r * r || (dx, dy) == (0, 0))
        .collect();
    for p in 0..w * h {
        let (x, y) = ((p % w) as isize, (p / w) as isize);
        let mut best = (alpha[p], p);
        for &(dx, dy) in &disc {
            let (qx, qy) = (x + dx, y + dy);
            if qx < 0 || qy < 0 || qx as usize >= w || qy as usize >= h {
                continue;
            }
            let q = qy as usize * w + qx as usize;
            if alpha[q] > best.0 {
                best = (alpha[q], q);
            }
        }
        out.push(best.0);
        from.push(best.1 as u32);
    }
}

/// The gradient on a [`dilate`]d image sent back to the pixels its values came from.
pub fn route_back(grad: &[f32], from: &[u32], out: &mut Vec<f32>) {
    out.clear();
    out.resize(grad.len(), 0.0);
    for (g, &q) in grad.iter().zip(from) {
        out[q as usize] += g;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilation_grows_by_the_radius_and_routes_gradients_to_the_source() {
        // One lit pixel in a 7 × 5 image grows into the disc of radius 1.5 (3 × 3).
        let (w, h) = (7, 5);
        let mut alpha = vec![0.0; w * h];
        alpha[2 * w + 3] = 1.0;
        let (mut out, mut from) = (Vec::new(), Vec::new());
        dilate(&alpha, (w, h), 1.5, &mut out, &mut from);
        let lit: Vec<usize> = (0..w * h).filter(|&p| out[p] > 0.0).collect();
        let want: Vec<usize> = (1..=3)
            .flat_map(|y| (2..=4).map(move |x| y * w + x))
            .collect();
        assert_eq!(lit, want);
        let mut back = Vec::new();
        route_back(&vec![1.0; w * h], &from, &mut back);
        assert_eq!(
            back[2 * w + 3],
            1.0 + 8.0,
            "the lit pixel and its 8 neighbours"
        );
        assert_eq!(back.iter().sum::<f32>(), (w * h) as f32);
        dilate(&alpha, (w, h), 0.2, &mut out, &mut from);
        assert_eq!(out, alpha, "below half a pixel: unchanged");
    }
}
