//! Closest points on a body mesh: the point-to-mesh distance L_dist of the fit's
//! Stage II (whose gradient reaches only the mesh), the surface point skinning binds a
//! Gaussian around, and the animation guard's drift from the surface. It sits beside
//! the model's other mesh terms ([`crate::losses`]) so that fitting and rigging share it.
//!
//! The paper keeps unbound Gaussians near the SMAL surface with λ_dist · mean distance of
//! each centre to its closest point on the posed mesh, and sends the gradient only to the
//! SMAL parameters, never to the Gaussians. At the closest point q = Σ bᵢ vᵢ the
//! derivative of ‖p − q‖ w.r.t. the vertices is −bᵢ (p − q)/‖p − q‖ with b held fixed
//! (q is a minimiser, so moving b changes the distance only to second order).
//!
//! Closest points: a k-d tree over face centroids gives candidate faces; the exact
//! point-to-triangle distance is taken over the candidates. The tree is rebuilt when
//! the mesh moves (once per step: 8k centroids build in about a millisecond), so the
//! query always sees the current posed mesh. It is kiddo's immutable tree: the queries,
//! 12 neighbours for each of ~50k Gaussians, are the term's cost, and they run faster
//! on its layout.

use std::num::NonZero;
use std::sync::OnceLock;

use glam::Vec3;
use kiddo::SquaredEuclidean;
use rayon::prelude::*;

/// Candidate faces examined per query, nearest by centroid.
const CANDIDATES: NonZero<usize> = NonZero::new(12).unwrap();

/// Closest point on triangle (a, b, c) to p, as barycentric weights (Ericson,
/// *Real-Time Collision Detection* §5.1.5: Voronoi regions of vertices, edges, face).
pub fn closest_point_barycentric(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f32; 3] {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    [1.0 - v - w, v, w]
}

/// Closest-point queries against one posed mesh.
pub struct MeshDistance<'a> {
    verts: &'a [f32],
    faces: &'a [[u32; 3]],
    tree: kiddo::ImmutableKdTree<f32, 3>,
    /// The faces grouped by reach, for [`Self::closest_exact`]; built on its first call.
    by_reach: OnceLock<Vec<ReachClass>>,
}

/// Faces whose reach (the farthest of their vertices from their centroid) is at most
/// `reach`, indexed by centroid: a face with a point within `d` of a query has its
/// centroid within `d + reach` of it. One class for the whole mesh would search every
/// query out to the mesh's largest face, and a posed body stretches a few faces at
/// its joints several times past the rest (the exact queries of the animation check
/// spent nine tenths of its time on the faces that radius took in); so the faces are
/// split into classes of doubling reach, each searched out to its own.
struct ReachClass {
    tree: kiddo::ImmutableKdTree<f32, 3>,
    faces: Vec<u32>,
    reach: f32,
}

/// Face centroid and reach (the farthest of its vertices from the centroid).
fn centroid_and_reach(verts: &[f32], f: [u32; 3]) -> (Vec3, f32) {
    let corners = f.map(|k| vertex(verts, k));
    let c = (corners[0] + corners[1] + corners[2]) / 3.0;
    let reach = corners
        .iter()
        .map(|&v| (v - c).length())
        .fold(0.0, f32::max);
    (c, reach)
}

/// Reach classes beyond the first: the last one spans every reach past
/// 2^(`REACH_CLASSES` − 1) × the median.
const REACH_CLASSES: usize = 24;

/// The reach classes of a mesh: the first holds the faces up to the median reach,
/// class k those up to 2^k × the median; each is searched out to the largest reach
/// it holds, so the split only speeds the query, it never changes the answer.
fn reach_classes(verts: &[f32], faces: &[[u32; 3]]) -> Vec<ReachClass> {
    let faces: Vec<(Vec3, f32)> = faces
        .iter()
        .map(|&f| centroid_and_reach(verts, f))
        .collect();
    let mut reaches: Vec<f32> = faces.iter().map(|f| f.1).collect();
    reaches.sort_by(f32::total_cmp);
    let median = reaches
        .get(reaches.len() / 2)
        .copied()
        .filter(|r| r.is_finite())
        .unwrap_or(0.0)
        .max(f32::MIN_POSITIVE);
    // An infinite reach saturates into the last class.
    let class_of = |r: f32| ((r / median).log2().ceil().max(0.0) as usize).min(REACH_CLASSES);
    let mut members = vec![Vec::new(); REACH_CLASSES + 1];
    for (i, &(_, r)) in faces.iter().enumerate() {
        members[class_of(r)].push(i as u32);
    }
    members
        .into_iter()
        .filter(|m| !m.is_empty())
        .map(|m| {
            let reach = m.iter().map(|&i| faces[i as usize].1).fold(0.0, f32::max);
            let centroids: Vec<[f32; 3]> =
                m.iter().map(|&i| faces[i as usize].0.to_array()).collect();
            ReachClass {
                tree: kiddo::ImmutableKdTree::new_from_slice(&centroids),
                faces: m,
                reach,
            }
        })
        .collect()
}

/// Where a point's closest surface point is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    pub face: u32,
    pub bary: [f32; 3],
    pub distance: f32,
}

impl<'a> MeshDistance<'a> {
    /// Indexes the mesh (`verts` flat `V × 3`).
    pub fn new(verts: &'a [f32], faces: &'a [[u32; 3]]) -> Self {
        let centroids: Vec<[f32; 3]> = faces
            .iter()
            .map(|&f| centroid_and_reach(verts, f).0.to_array())
            .collect();
        let tree = kiddo::ImmutableKdTree::new_from_slice(&centroids);
        Self {
            verts,
            faces,
            tree,
            by_reach: OnceLock::new(),
        }
    }

    /// The closest surface point to `p` among the candidate faces: the faces nearest
    /// by centroid. Where a large face lies beside small ones (a torso face beside a
    /// leg swung against it) the small faces' centroids can fill the candidates and the
    /// large face's nearer point is missed; [`Self::closest_exact`] does not miss it.
    pub fn closest(&self, p: Vec3) -> SurfacePoint {
        let mut best = SurfacePoint {
            face: 0,
            bary: [1.0, 0.0, 0.0],
            distance: f32::INFINITY,
        };
        for nb in self
            .tree
            .nearest_n::<SquaredEuclidean>(&p.to_array(), CANDIDATES)
        {
            self.try_face(p, nb.item as u32, &mut best);
        }
        best
    }

    /// The closest surface point to `p` over every face: [`Self::closest`], then each
    /// face whose centroid is near enough to hold a closer point (within the distance
    /// found plus the largest centroid-to-vertex reach of its reach class). For
    /// measures, where a missed face reads as drift that did not happen; the training
    /// terms keep the candidate query, which is the cost of their steps.
    pub fn closest_exact(&self, p: Vec3) -> SurfacePoint {
        let mut best = self.closest(p);
        let classes = self
            .by_reach
            .get_or_init(|| reach_classes(self.verts, self.faces));
        for class in classes {
            let r = best.distance + class.reach;
            for nb in class
                .tree
                .within_unsorted::<SquaredEuclidean>(&p.to_array(), r * r)
            {
                self.try_face(p, class.faces[nb.item as usize], &mut best);
            }
        }
        best
    }

    /// Keeps face `face` in `best` if its closest point to `p` is nearer.
    fn try_face(&self, p: Vec3, face: u32, best: &mut SurfacePoint) {
        let [a, b, c] = self.faces[face as usize].map(|k| vertex(self.verts, k));
        let bary = closest_point_barycentric(p, a, b, c);
        let q = bary[0] * a + bary[1] * b + bary[2] * c;
        let distance = (p - q).length();
        if distance < best.distance {
            *best = SurfacePoint {
                face,
                bary,
                distance,
            };
        }
    }

    /// Where `hit` lies on this mesh.
    pub fn point(&self, hit: &SurfacePoint) -> Vec3 {
        let f = self.faces[hit.face as usize];
        (0..3).map(|i| hit.bary[i] * vertex(self.verts, f[i])).sum()
    }

    /// L = mean over points of ‖p − closest(p)‖; adds `weight · ∂L/∂verts` into
    /// `v_verts` (the points receive no gradient, as the paper prescribes).
    pub fn loss_and_grad(&self, points: &[f32], weight: f32, v_verts: &mut [f32]) -> f32 {
        let n = points.len() / 3;
        if n == 0 {
            return 0.0;
        }
        let hits: Vec<(SurfacePoint, Vec3)> = points
            .par_chunks(3)
            .map(|p| {
                let p = Vec3::from_slice(p);
                (self.closest(p), p)
            })
            .collect();
        let scale = weight / n as f32;
        let mut total = 0.0f64;
        for (hit, p) in hits {
            total += hit.distance as f64;
            if hit.distance <= 1e-12 {
                continue;
            }
            let f = self.faces[hit.face as usize];
            let q = self.point(&hit);
            let dir = (p - q) / hit.distance;
            for i in 0..3 {
                let g = -scale * hit.bary[i] * dir;
                let k = 3 * f[i] as usize;
                v_verts[k] += g.x;
                v_verts[k + 1] += g.y;
                v_verts[k + 2] += g.z;
            }
        }
        (total / n as f64) as f32
    }
}

/// Vertex `k` of flat `verts` (`V × 3`).
pub fn vertex(verts: &[f32], k: u32) -> Vec3 {
    Vec3::from_slice(&verts[3 * k as usize..3 * k as usize + 3])
}

/// A mesh's largest bounding-box side (flat `V × 3`): the body length that distances
/// from the body are measured in.
pub fn body_length(verts: &[f32]) -> f32 {
    let (lo, hi) = verts.chunks_exact(3).fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(l, h), p| (l.min(Vec3::from_slice(p)), h.max(Vec3::from_slice(p))),
    );
    (hi - lo).max_element().max(1e-6)
}

/// The distance of every point (flat `N × 3`) from the mesh's surface, in body lengths
/// ([`body_length`]): how far the fit's Gaussians sit off the body, the measure the
/// Stage II far-prune and the hug both use.
pub fn distances_in_body_lengths(verts: &[f32], faces: &[[u32; 3]], points: &[f32]) -> Vec<f32> {
    let mesh = MeshDistance::new(verts, faces);
    let body = body_length(verts);
    points
        .par_chunks_exact(3)
        .map(|p| mesh.closest(Vec3::from_slice(p)).distance / body)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::rng::{Rng, seeded};

    fn tetra() -> (Vec<f32>, Vec<[u32; 3]>) {
        (
            vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
    }

    #[test]
    fn closest_point_beats_dense_sampling() {
        let (v, f) = tetra();
        let md = MeshDistance::new(&v, &f);
        let mut r = seeded(5);
        for _ in 0..50 {
            let p = Vec3::new(r.random(), r.random(), r.random()) * 3.0 - Vec3::splat(1.0);
            let got = md.closest(p).distance;
            // Brute force over a fine barycentric grid of every face.
            let mut best = f32::INFINITY;
            for face in &f {
                let [a, b, c] = face.map(|k| vertex(&v, k));
                for i in 0..=60 {
                    for j in 0..=(60 - i) {
                        let (u, w) = (i as f32 / 60.0, j as f32 / 60.0);
                        let q = a + u * (b - a) + w * (c - a);
                        best = best.min((p - q).length());
                    }
                }
            }
            assert!(got <= best + 1e-5, "{got} > sampled {best}");
            assert!(best - got < 0.02, "{got} far below sampled {best}");
        }
    }

    #[test]
    fn the_exact_query_finds_a_large_face_that_small_ones_crowd_out() {
        // One large triangle in z = 0 and, 0.3 above its corner region, a fan of 30
        // small ones: their centroids are nearer a point just above the large face than
        // its own far centroid, so they fill the candidates.
        let mut v = vec![0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 10.0, 0.0];
        let mut f = vec![[0u32, 1, 2]];
        for i in 0..30u32 {
            let (x, y) = (0.5 + 0.05 * i as f32, 0.5);
            let k = v.len() as u32 / 3;
            v.extend_from_slice(&[x, y, 0.3, x + 0.04, y, 0.3, x, y + 0.04, 0.3]);
            f.push([k, k + 1, k + 2]);
        }
        let md = MeshDistance::new(&v, &f);
        let p = Vec3::new(1.0, 0.4, 0.05);
        let fast = md.closest(p);
        let exact = md.closest_exact(p);
        assert_ne!(
            fast.face, 0,
            "the case must crowd the large face out of the candidates"
        );
        assert_eq!(exact.face, 0);
        assert!((exact.distance - 0.05).abs() < 1e-5, "{}", exact.distance);
        assert_exact_is_brute_force(&v, &f, 3.0, 3);
    }

    /// On 200 random points over `extent`, the exact query finds the brute-force
    /// distance.
    fn assert_exact_is_brute_force(v: &[f32], f: &[[u32; 3]], extent: f32, seed: u64) {
        let md = MeshDistance::new(v, f);
        let mut r = seeded(seed);
        for _ in 0..200 {
            let p = Vec3::new(r.random(), r.random(), r.random()) * extent - Vec3::splat(0.5);
            let brute = (0..f.len() as u32)
                .map(|face| {
                    let mut b = SurfacePoint {
                        face,
                        bary: [1.0, 0.0, 0.0],
                        distance: f32::INFINITY,
                    };
                    md.try_face(p, face, &mut b);
                    b.distance
                })
                .fold(f32::INFINITY, f32::min);
            let got = md.closest_exact(p).distance;
            assert!((got - brute).abs() < 1e-6, "{got} vs brute force {brute}");
        }
    }

    /// Faces spread over three orders of magnitude in size fall into many reach
    /// classes, and the query still finds the nearest of them all.
    #[test]
    fn the_exact_query_matches_brute_force_over_faces_of_every_size() {
        let mut r = seeded(11);
        let (mut v, mut f) = (Vec::new(), Vec::new());
        for k in 0..400u32 {
            let size = 10f32.powf(r.random::<f32>() * 3.0 - 2.5);
            let c = Vec3::new(r.random(), r.random(), r.random());
            for _ in 0..3 {
                let d = Vec3::new(r.random(), r.random(), r.random()) - Vec3::splat(0.5);
                v.extend_from_slice(&(c + size * d).to_array());
            }
            f.push([3 * k, 3 * k + 1, 3 * k + 2]);
        }
        let classes = reach_classes(&v, &f);
        assert!(classes.len() >= 4, "{} classes", classes.len());
        assert_eq!(
            classes.iter().map(|c| c.faces.len()).sum::<usize>(),
            f.len()
        );
        assert_exact_is_brute_force(&v, &f, 1.5, 5);
    }

    #[test]
    fn gradient_matches_finite_differences() {
        // Points off the surface in every Voronoi region (faces, edges, corners), so
        // the envelope-theorem gradient is tested in each case.
        let (v, f) = tetra();
        let mut r = seeded(9);
        let pts: Vec<f32> = (0..30).map(|_| r.random::<f32>() * 2.4 - 0.7).collect();
        let mut g = vec![0.0; v.len()];
        MeshDistance::new(&v, &f).loss_and_grad(&pts, 10.0, &mut g);
        let h = 1e-3;
        for k in 0..v.len() {
            let (mut vp, mut vm) = (v.clone(), v.clone());
            vp[k] += h;
            vm[k] -= h;
            let mut scratch = vec![0.0; v.len()];
            let lp = MeshDistance::new(&vp, &f).loss_and_grad(&pts, 10.0, &mut scratch);
            let lm = MeshDistance::new(&vm, &f).loss_and_grad(&pts, 10.0, &mut scratch);
            let fd = 10.0 * (lp - lm) / (2.0 * h);
            assert!(
                (fd - g[k]).abs() < 5e-3,
                "vertex coord {k}: fd {fd} vs {}",
                g[k]
            );
        }
    }
}
