//! Fitting a body to outlines: the differentiable silhouette of a mesh ([`render`]) and
//! the blurred soft-IoU loss that compares it with a mask ([`loss`]). The photo fit
//! uses them on one view, the asset's body fit ([`crate::body_fit`]) on many; the hard
//! [`coverage()`] scores its discrete searches.

pub mod coverage;
pub mod loss;
pub mod render;

pub use coverage::coverage;
pub use loss::{blur, hard_iou, soft_iou_loss};
pub use render::SoftSilhouette;

/// A unit square facing the camera 3 units ahead, meshed as an `n × n` grid of two
/// triangles per cell (faces about a pixel at the tests' sizes, as at the fit's
/// working resolutions): flat vertices and faces.
#[cfg(test)]
pub(crate) fn test_square(n: u32) -> (Vec<f32>, Vec<[u32; 3]>) {
    let mut verts = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32 - 0.5, j as f32 / n as f32 - 0.5);
            verts.extend_from_slice(&[x, y, 3.0]);
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let faces = (0..n)
        .flat_map(|j| {
            (0..n).flat_map(move |i| {
                [
                    [id(i, j), id(i + 1, j), id(i + 1, j + 1)],
                    [id(i, j), id(i + 1, j + 1), id(i, j + 1)],
                ]
            })
        })
        .collect();
    (verts, faces)
}
