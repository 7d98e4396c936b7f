//! Vertex colours for the rigged body, baked from the Gaussians, so a tool that cannot
//! draw splats (Blender, three.js) still shows the animal's coat on the mesh.
//!
//! Each vertex takes the opacity- and distance-weighted mean of the band-0 colour of
//! the Gaussians within a few edge lengths of it (on the mesh the Gaussians were fitted
//! on, so vertex and Gaussian sit in the same frame). Vertices with no Gaussian near
//! them (the inside of the mouth, a fold) are filled from their mesh neighbours, ring
//! by ring. The 3DGS colours are display (sRGB) values and glTF's COLOR_0 is linear,
//! so the mean is decoded to linear.

use glam::Vec3;
use kiddo::SquaredEuclidean;
use smalpets_splat::Gaussians;
use smalpets_splat::gaussians::{SH_C0, sigmoid};

/// Gaussians looked at per vertex.
const NEIGHBOURS: usize = 16;
/// Search radius and Gaussian falloff, in mean edge lengths of the mesh.
const RADIUS_EDGES: f32 = 3.0;
const FALLOFF_EDGES: f32 = 1.0;
/// The colour of a mesh that has no Gaussian at all (mid grey, linear).
const GREY: f32 = 0.214;

/// sRGB transfer decode of one channel in [0, 1].
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear RGBA (alpha 1) per vertex of the flat `V × 3` mesh `verts`.
pub fn bake_vertex_colours(verts: &[f32], faces: &[[u32; 3]], g: &Gaussians) -> Vec<[f32; 4]> {
    let nv = verts.len() / 3;
    let v = |i: usize| Vec3::from_slice(&verts[3 * i..3 * i + 3]);
    let mut edge_sum = 0.0f64;
    for f in faces {
        let [a, b, c] = f.map(|i| v(i as usize));
        edge_sum += ((b - a).length() + (c - b).length() + (a - c).length()) as f64;
    }
    let h = (edge_sum / (3 * faces.len().max(1)) as f64) as f32;
    let radius2 = (RADIUS_EDGES * h).powi(2);
    let falloff = 2.0 * (FALLOFF_EDGES * h).powi(2);

    let mut tree: kiddo::KdTree<f32, 3> = kiddo::KdTree::with_capacity(g.len());
    for (i, m) in g.means.chunks_exact(3).enumerate() {
        tree.add(&[m[0], m[1], m[2]], i as u64);
    }
    let stride = 3 * g.coeffs();
    let mut colour: Vec<Option<Vec3>> = (0..nv)
        .map(|i| {
            if g.is_empty() {
                return None;
            }
            let mut sum = Vec3::ZERO;
            let mut wsum = 0.0;
            for nb in tree.nearest_n::<SquaredEuclidean>(&v(i).to_array(), NEIGHBOURS) {
                if nb.distance > radius2 {
                    continue;
                }
                let k = nb.item as usize;
                let w = sigmoid(g.opacity_logits[k]) * (-nb.distance / falloff.max(1e-20)).exp();
                let dc = Vec3::from_slice(&g.sh[k * stride..k * stride + 3]);
                sum += w * (dc * SH_C0 + 0.5).clamp(Vec3::ZERO, Vec3::ONE);
                wsum += w;
            }
            (wsum > 1e-12).then(|| sum / wsum)
        })
        .collect();
    fill_from_neighbours(&mut colour, faces);
    colour
        .into_iter()
        .map(|c| match c {
            Some(c) => [
                srgb_to_linear(c.x),
                srgb_to_linear(c.y),
                srgb_to_linear(c.z),
                1.0,
            ],
            None => [GREY, GREY, GREY, 1.0],
        })
        .collect()
}

/// Gives every missing vertex the mean of its coloured neighbours, one ring per round,
/// until no more can be reached.
fn fill_from_neighbours(colour: &mut [Option<Vec3>], faces: &[[u32; 3]]) {
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); colour.len()];
    for f in faces {
        for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
    }
    loop {
        let next: Vec<(usize, Vec3)> = (0..colour.len())
            .filter(|&i| colour[i].is_none())
            .filter_map(|i| {
                let known: Vec<Vec3> = neighbours[i]
                    .iter()
                    .filter_map(|&j| colour[j as usize])
                    .collect();
                (!known.is_empty()).then(|| (i, known.iter().sum::<Vec3>() / known.len() as f32))
            })
            .collect();
        if next.is_empty() {
            return;
        }
        for (i, c) in next {
            colour[i] = Some(c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_splat::gaussians::{logit, rgb_to_sh_dc};

    #[test]
    fn vertices_take_the_colour_of_nearby_gaussians_and_gaps_are_filled() {
        // A strip of ten triangles; red Gaussians sit at its left end only, so the
        // right end (0.6 away, beyond the search radius) is reached by filling.
        let verts: Vec<f32> = (0..12)
            .flat_map(|i| [(i / 2) as f32 * 0.1, (i % 2) as f32 * 0.1, 0.0])
            .collect();
        let faces: Vec<[u32; 3]> = (0..5u32)
            .flat_map(|k| {
                [
                    [2 * k, 2 * k + 1, 2 * k + 2],
                    [2 * k + 1, 2 * k + 3, 2 * k + 2],
                ]
            })
            .collect();
        let mut g = Gaussians::new(0);
        for y in [0.0, 0.1] {
            g.push(
                [0.0, y, 0.0],
                [-4.0; 3],
                [1.0, 0.0, 0.0, 0.0],
                logit(0.9),
                &[rgb_to_sh_dc(1.0), rgb_to_sh_dc(0.0), rgb_to_sh_dc(0.0)],
            );
        }
        let c = bake_vertex_colours(&verts, &faces, &g);
        assert_eq!(c.len(), 12);
        for v in &c {
            assert!((v[0] - 1.0).abs() < 1e-4 && v[1].abs() < 1e-4, "{v:?}");
            assert_eq!(v[3], 1.0);
        }
        let grey = bake_vertex_colours(&verts, &faces, &Gaussians::new(0));
        assert!(grey.iter().all(|v| v[0] == GREY));
        assert!((srgb_to_linear(0.5) - 0.214).abs() < 1e-3);
    }
}
