//! Face-based skinning of Gaussians (paper §3, "Face-Based Skinning for Animation").
//!
//! Bake: every Gaussian is bound to K = 10 faces of the rest mesh, with inverse
//! centroid-distance weights, and expressed in each face's local frame (x = (v1−v0)/‖·‖, z = normalised (v1−v0)×(v2−v0), y = z × x); each face also
//! keeps its edge-length sum. Deform: the posed mesh gives new face centroids, frames and
//! edge sums; a Gaussian's new position is the weighted sum of its local positions
//! carried through the new frames, its rotation the normalised weighted sum of the
//! carried quaternions (aligned to one hemisphere first, since q and −q are the same
//! rotation), and its scales grow by the weighted mean of sqrt(L_new / L_ref).
//!
//! Which K faces: the nearest by centroid among the faces *around the surface point the
//! Gaussian sits on* — its closest face and the rings of faces sharing vertices with it,
//! grown until there are [`CANDIDATES_PER_K`]·K of them — not the K nearest in space.
//! Nearest in space binds a Gaussian on an inner thigh to the other leg or the belly
//! across the gap, and the first step of a walk tears it away from both; faces reached
//! along the surface are the body part it is on and its neighbours across the joint.
//!
//! Deformation runs once per animation frame for every Gaussian: per-face quantities
//! (frames as matrices and quaternions) are computed once per frame in parallel, then
//! Gaussians are processed in parallel chunks with no allocation.

use glam::{Mat3, Quat, Vec3};
use rayon::prelude::*;
use smalpets_smal::mesh_distance::MeshDistance;
use smalpets_splat::Gaussians;

/// Number of faces each Gaussian follows in the paper.
pub const DEFAULT_K: usize = 10;

/// The surface neighbourhood a Gaussian's K faces are chosen from, in multiples of K:
/// whole rings around its closest face until there are this many K. One K is the
/// closest face and its first ring (about a dozen faces). A wider neighbourhood reaches
/// across a fold: with four K (the first choice) a Gaussian on the chest of the SPAR3D
/// cat was bound to a face of the front leg among its torso faces, and drifted 0.023
/// body lengths off the surface as the leg folded to lie down; with one K the worst
/// drift of the ten library motions, over every Gaussian of that cat, fell to 0.018,
/// and the SPAR3D husky's from 0.019 (two K) to 0.015.
pub const CANDIDATES_PER_K: usize = 1;

/// The faces sharing a vertex with each face (compressed rows).
struct FaceRings {
    start: Vec<usize>,
    list: Vec<u32>,
}

impl FaceRings {
    fn new(faces: &[[u32; 3]]) -> Self {
        let nv = faces
            .iter()
            .flatten()
            .map(|&v| v as usize + 1)
            .max()
            .unwrap_or(0);
        let mut by_vertex = vec![Vec::new(); nv];
        for (fi, f) in faces.iter().enumerate() {
            for &v in f {
                by_vertex[v as usize].push(fi as u32);
            }
        }
        let mut start = Vec::with_capacity(faces.len() + 1);
        let mut list = Vec::new();
        start.push(0);
        for (fi, f) in faces.iter().enumerate() {
            let row = list.len();
            for &v in f {
                for &g in &by_vertex[v as usize] {
                    if g as usize != fi && !list[row..].contains(&g) {
                        list.push(g);
                    }
                }
            }
            start.push(list.len());
        }
        Self { start, list }
    }

    fn of(&self, f: u32) -> &[u32] {
        &self.list[self.start[f as usize]..self.start[f as usize + 1]]
    }

    /// `seed` and whole rings around it until at least `want` faces (or all it reaches).
    fn around(&self, seed: u32, want: usize, out: &mut Vec<u32>) {
        out.clear();
        out.push(seed);
        let mut ring = 0..1;
        while out.len() < want && !ring.is_empty() {
            let end = out.len();
            for i in ring.clone() {
                for &g in self.of(out[i]) {
                    if !out.contains(&g) {
                        out.push(g);
                    }
                }
            }
            ring = end..out.len();
        }
    }
}

/// Centroid, frame (columns x, y, z) and edge-length sum of every face of a mesh.
#[derive(Debug, Clone, Default)]
pub struct FaceFrames {
    pub centroids: Vec<Vec3>,
    pub rotations: Vec<Quat>,
    pub matrices: Vec<Mat3>,
    pub edge_sums: Vec<f32>,
}

impl FaceFrames {
    /// Frames of `faces` over flat `verts` (`V × 3`). Degenerate faces get the
    /// identity frame, so they move Gaussians rigidly with their centroid.
    pub fn compute(verts: &[f32], faces: &[[u32; 3]]) -> Self {
        let mut out = Self::default();
        out.update(verts, faces);
        out
    }

    /// Recomputes the frames in place (no allocation after the first call; parallel
    /// over faces).
    pub fn update(&mut self, verts: &[f32], faces: &[[u32; 3]]) {
        let v = |i: u32| Vec3::from_slice(&verts[3 * i as usize..3 * i as usize + 3]);
        let n = faces.len();
        self.centroids.resize(n, Vec3::ZERO);
        self.rotations.resize(n, Quat::IDENTITY);
        self.matrices.resize(n, Mat3::IDENTITY);
        self.edge_sums.resize(n, 0.0);
        self.centroids
            .par_iter_mut()
            .zip(self.rotations.par_iter_mut())
            .zip(self.matrices.par_iter_mut())
            .zip(self.edge_sums.par_iter_mut())
            .zip(faces.par_iter())
            .with_min_len(1024)
            .for_each(|((((centroid, rotation), matrix), edge_sum), f)| {
                let (a, b, c) = (v(f[0]), v(f[1]), v(f[2]));
                *centroid = (a + b + c) / 3.0;
                *edge_sum = (b - a).length() + (c - b).length() + (a - c).length();
                let e1 = b - a;
                let n = e1.cross(c - a);
                let m = if e1.length_squared() > 1e-24 && n.length_squared() > 1e-24 {
                    let x = e1.normalize();
                    let z = n.normalize();
                    Mat3::from_cols(x, z.cross(x), z)
                } else {
                    Mat3::IDENTITY
                };
                *matrix = m;
                *rotation = Quat::from_mat3(&m).normalize();
            });
    }
}

/// The baked binding of a Gaussian cloud to a mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceSkinning {
    /// Faces per Gaussian.
    pub k: usize,
    /// `N × k` face indices.
    pub faces: Vec<u32>,
    /// `N × k` inverse-distance weights (each row sums to 1).
    pub weights: Vec<f32>,
    /// `N × k × 3` positions in the face frames.
    pub local_positions: Vec<f32>,
    /// `N × k × 4` rotations in the face frames, (w, x, y, z).
    pub local_rotations: Vec<f32>,
    /// Edge-length sum of every face of the rest mesh.
    pub rest_edge_sums: Vec<f32>,
}

/// How a Gaussian follows its faces' change of size.
#[derive(Debug, Clone, Copy)]
enum Carry {
    /// A pose: faces stretch a little as joints bend; the Gaussian grows by the square
    /// root of its faces' stretch and keeps its offset from them.
    Motion,
    /// A new rest shape: the Gaussian grows with its faces, offset and all.
    Shape,
}

fn quat_wxyz(q: &[f32]) -> Quat {
    Quat::from_xyzw(q[1], q[2], q[3], q[0]).normalize()
}

impl FaceSkinning {
    /// Binds `gaussians` to `k` faces each of the rest mesh: the nearest by centroid
    /// among the faces around its closest surface point (see the module docs).
    pub fn bake(verts: &[f32], faces: &[[u32; 3]], gaussians: &Gaussians, k: usize) -> Self {
        let frames = FaceFrames::compute(verts, faces);
        let k = k.min(faces.len()).max(1);
        let surface = MeshDistance::new(verts, faces);
        let rings = FaceRings::new(faces);
        let n = gaussians.len();
        let mut out = Self {
            k,
            faces: vec![0; n * k],
            weights: vec![0.0; n * k],
            local_positions: vec![0.0; n * k * 3],
            local_rotations: vec![0.0; n * k * 4],
            rest_edge_sums: frames.edge_sums.clone(),
        };
        out.faces
            .par_chunks_mut(k)
            .zip(out.weights.par_chunks_mut(k))
            .zip(out.local_positions.par_chunks_mut(3 * k))
            .zip(out.local_rotations.par_chunks_mut(4 * k))
            .enumerate()
            .for_each_init(
                || (Vec::new(), Vec::new()),
                |(around, nearest), (g, (((fi, w), lp), lr))| {
                    let p = Vec3::from_slice(&gaussians.means[3 * g..3 * g + 3]);
                    let q = quat_wxyz(&gaussians.quats[4 * g..4 * g + 4]);
                    let on = surface.closest(p).face;
                    rings.around(on, CANDIDATES_PER_K * k, around);
                    nearest.clear();
                    nearest.extend(
                        around
                            .iter()
                            .map(|&f| ((frames.centroids[f as usize] - p).length(), f)),
                    );
                    nearest.sort_by(|a: &(f32, u32), b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    nearest.truncate(k);
                    // A Gaussian reaching fewer than k faces (a tiny mesh) repeats the
                    // nearest, which leaves the weighted sums unchanged.
                    while nearest.len() < k {
                        nearest.push(nearest[0]);
                    }
                    // Inverse distances; a Gaussian sitting exactly on a centroid is
                    // capped so the weight stays finite (it then dominates, as it should).
                    let inv = |d: f32| 1.0 / d.max(1e-6);
                    let total: f32 = nearest.iter().map(|nb| inv(nb.0)).sum();
                    for (j, &(d, f)) in nearest.iter().enumerate() {
                        let f = f as usize;
                        fi[j] = f as u32;
                        w[j] = inv(d) / total;
                        let rt = frames.matrices[f].transpose();
                        let pl = rt * (p - frames.centroids[f]);
                        lp[3 * j..3 * j + 3].copy_from_slice(&pl.to_array());
                        let ql = (frames.rotations[f].conjugate() * q).normalize();
                        lr[4 * j..4 * j + 4].copy_from_slice(&[ql.w, ql.x, ql.y, ql.z]);
                    }
                },
            );
        out
    }

    /// Binds `added` (Gaussians appended to the cloud, on the rest mesh `frames` was
    /// computed from) each to the faces of an existing Gaussian, `like[i]`, with its
    /// weights: detail grown from a Gaussian (a strand of its fur) then moves with it
    /// rather than choosing faces of its own.
    pub fn extend_like(&mut self, frames: &FaceFrames, added: &Gaussians, like: &[usize]) {
        let k = self.k;
        for (a, &src) in like.iter().enumerate() {
            let p = Vec3::from_slice(&added.means[3 * a..3 * a + 3]);
            let q = quat_wxyz(&added.quats[4 * a..4 * a + 4]);
            for j in 0..k {
                let f = self.faces[src * k + j];
                let w = self.weights[src * k + j];
                let fi = f as usize;
                let pl = frames.matrices[fi].transpose() * (p - frames.centroids[fi]);
                let ql = (frames.rotations[fi].conjugate() * q).normalize();
                self.faces.push(f);
                self.weights.push(w);
                self.local_positions.extend_from_slice(&pl.to_array());
                self.local_rotations
                    .extend_from_slice(&[ql.w, ql.x, ql.y, ql.z]);
            }
        }
    }

    /// Number of bound Gaussians.
    pub fn len(&self) -> usize {
        self.weights.len() / self.k
    }

    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// Writes into `out` the Gaussians carried onto the posed mesh `frames` (computed
    /// with [`FaceFrames::update`] from the posed vertices). `rest` supplies the scales,
    /// opacities and colours, which skinning leaves unchanged apart from the stretch.
    ///
    /// Parallel over chunks of Gaussians; no allocation once `out` has the size of
    /// `rest`. The baked local rotations are unit quaternions, so they are used as
    /// stored.
    pub fn deform(&self, rest: &Gaussians, frames: &FaceFrames, out: &mut Gaussians) {
        self.carry_all(rest, frames, out, Carry::Motion);
    }

    /// Like [`FaceSkinning::deform`], for a mesh whose *rest shape* changed (a shape
    /// edit, not a pose): each face's growth is taken whole, not damped, and scales the
    /// Gaussian's offset from the face as well as its size, so a head made 30% larger
    /// carries its fur 30% further out in Gaussians 30% larger, and stays covered.
    pub fn reshape(&self, rest: &Gaussians, frames: &FaceFrames, out: &mut Gaussians) {
        self.carry_all(rest, frames, out, Carry::Shape);
    }

    fn carry_all(&self, rest: &Gaussians, frames: &FaceFrames, out: &mut Gaussians, mode: Carry) {
        const CHUNK: usize = 512;
        let k = self.k;
        out.sh_degree = rest.sh_degree;
        out.opacity_logits.clone_from(&rest.opacity_logits);
        out.sh.clone_from(&rest.sh);
        out.means.resize(rest.means.len(), 0.0);
        out.quats.resize(rest.quats.len(), 0.0);
        out.log_scales.resize(rest.log_scales.len(), 0.0);
        out.means
            .par_chunks_mut(3 * CHUNK)
            .zip(out.quats.par_chunks_mut(4 * CHUNK))
            .zip(out.log_scales.par_chunks_mut(3 * CHUNK))
            .zip(rest.log_scales.par_chunks(3 * CHUNK))
            .enumerate()
            .for_each(|(c, (((means, quats), scales), rest_scales))| {
                let g0 = c * CHUNK;
                for (g, ((m, q), s)) in means
                    .chunks_exact_mut(3)
                    .zip(quats.chunks_exact_mut(4))
                    .zip(scales.chunks_exact_mut(3))
                    .enumerate()
                {
                    let (p, qsum, stretch) = self.carry(g0 + g, k, frames, mode);
                    m.copy_from_slice(&p.to_array());
                    let qn = Quat::from_vec4(qsum).normalize();
                    q.copy_from_slice(&[qn.w, qn.x, qn.y, qn.z]);
                    let ds = stretch.max(1e-12).ln();
                    for (s, r) in s.iter_mut().zip(&rest_scales[3 * g..3 * g + 3]) {
                        *s = r + ds;
                    }
                }
            });
    }

    /// Gaussian `g` carried through its `k` faces: the weighted position, the weighted
    /// (hemisphere-aligned, unnormalised) quaternion sum and the stretch factor.
    #[inline(always)]
    fn carry(
        &self,
        g: usize,
        k: usize,
        frames: &FaceFrames,
        mode: Carry,
    ) -> (Vec3, glam::Vec4, f32) {
        let row = g * k..(g + 1) * k;
        let faces = &self.faces[row.clone()];
        let weights = &self.weights[row.clone()];
        let lp = &self.local_positions[3 * row.start..3 * row.end];
        let lr = &self.local_rotations[4 * row.start..4 * row.end];
        let mut p = Vec3::ZERO;
        let mut qsum = glam::Vec4::ZERO;
        let mut stretch = 0.0;
        let mut q0 = glam::Vec4::ZERO;
        for j in 0..k {
            let f = faces[j] as usize;
            let w = weights[j];
            let grown = frames.edge_sums[f] / self.rest_edge_sums[f].max(1e-12);
            let (reach, size) = match mode {
                Carry::Motion => (1.0, grown.sqrt()),
                Carry::Shape => (grown, grown),
            };
            let pl = Vec3::new(lp[3 * j], lp[3 * j + 1], lp[3 * j + 2]);
            p += w * (frames.centroids[f] + frames.matrices[f] * (reach * pl));
            let ql = Quat::from_xyzw(lr[4 * j + 1], lr[4 * j + 2], lr[4 * j + 3], lr[4 * j]);
            let qg = glam::Vec4::from(frames.rotations[f] * ql);
            // q and −q are the same rotation: align every term with the first.
            let qg = if j == 0 {
                q0 = qg;
                qg
            } else if q0.dot(qg) < 0.0 {
                -qg
            } else {
                qg
            };
            qsum += w * qg;
            stretch += w * size;
        }
        (p, qsum, stretch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_core::rng::{Rng, seeded};

    /// A closed, irregular little mesh (an octahedron with jittered vertices) and a
    /// cloud of Gaussians scattered near its surface.
    fn scene() -> (Vec<f32>, Vec<[u32; 3]>, Gaussians) {
        let mut r = seeded(3);
        let mut verts = vec![
            1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
            -1.0,
        ];
        verts.iter_mut().for_each(|v| *v += 0.1 * r.random::<f32>());
        let faces = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        let mut g = Gaussians::new(0);
        for _ in 0..40 {
            let p = [
                r.random::<f32>() - 0.5,
                r.random::<f32>() - 0.5,
                r.random::<f32>() - 0.5,
            ];
            let q = Quat::from_euler(
                glam::EulerRot::XYZ,
                r.random::<f32>() * 3.0,
                r.random::<f32>() * 3.0,
                r.random::<f32>() * 3.0,
            );
            g.push(
                p,
                [-3.0, -2.5, -2.0],
                [q.w, q.x, q.y, q.z],
                0.0,
                &[0.1, 0.2, 0.3],
            );
        }
        (verts, faces, g)
    }

    fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    }

    #[test]
    fn rest_pose_reproduces_the_cloud() {
        let (verts, faces, g) = scene();
        let skin = FaceSkinning::bake(&verts, &faces, &g, DEFAULT_K);
        assert_eq!(skin.k, 8, "k is capped at the face count");
        for row in skin.weights.chunks(skin.k) {
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        }
        let mut out = Gaussians::new(0);
        skin.deform(&g, &FaceFrames::compute(&verts, &faces), &mut out);
        assert!(max_abs_diff(&out.means, &g.means) < 1e-5);
        assert!(max_abs_diff(&out.log_scales, &g.log_scales) < 1e-5);
        for (a, b) in out.quats.chunks(4).zip(g.quats.chunks(4)) {
            let d: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
            assert!(d.abs() > 1.0 - 1e-5, "rotation changed at rest: dot {d}");
        }
    }

    #[test]
    fn rigid_motion_carries_gaussians_exactly_and_scaling_stretches_them() {
        let (verts, faces, g) = scene();
        let skin = FaceSkinning::bake(&verts, &faces, &g, 4);
        let rot = Quat::from_axis_angle(Vec3::new(0.3, -0.5, 0.8).normalize(), 1.1);
        let t = Vec3::new(0.5, -2.0, 1.0);
        let moved = |s: f32| -> Vec<f32> {
            verts
                .chunks(3)
                .flat_map(|v| (rot * (s * Vec3::from_slice(v)) + t).to_array())
                .collect()
        };
        let mut out = Gaussians::new(0);
        skin.deform(&g, &FaceFrames::compute(&moved(1.0), &faces), &mut out);
        for i in 0..g.len() {
            let p = Vec3::from_slice(&g.means[3 * i..3 * i + 3]);
            let want = rot * p + t;
            let got = Vec3::from_slice(&out.means[3 * i..3 * i + 3]);
            assert!((want - got).length() < 1e-4, "{want} vs {got}");
            let q0 = quat_wxyz(&g.quats[4 * i..4 * i + 4]);
            let q1 = quat_wxyz(&out.quats[4 * i..4 * i + 4]);
            assert!((rot * q0).dot(q1).abs() > 1.0 - 1e-5);
            assert!((out.log_scales[3 * i] - g.log_scales[3 * i]).abs() < 1e-5);
        }
        // Scaling the mesh by s scales every edge sum by s: the paper's stretch factor
        // is the weighted mean of sqrt(L_new / L_ref) = sqrt(s).
        let s = 1.7f32;
        skin.deform(&g, &FaceFrames::compute(&moved(s), &faces), &mut out);
        for (a, b) in out.log_scales.iter().zip(&g.log_scales) {
            assert!(
                (a - b - 0.5 * s.ln()).abs() < 1e-4,
                "scale grew by {}",
                a - b
            );
        }
    }

    #[test]
    fn gaussians_bound_like_another_follow_its_faces() {
        let (verts, faces, g) = scene();
        let mut skin = FaceSkinning::bake(&verts, &faces, &g, 4);
        let mut all = g.clone();
        let mut added = Gaussians::new(g.sh_degree);
        let p = Vec3::from_slice(&g.means[0..3]) + Vec3::new(0.01, -0.02, 0.015);
        added.push(
            p.to_array(),
            [-3.0; 3],
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            &g.sh[..3 * g.coeffs()],
        );
        all.push(
            p.to_array(),
            [-3.0; 3],
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            &g.sh[..3 * g.coeffs()],
        );
        skin.extend_like(&FaceFrames::compute(&verts, &faces), &added, &[0]);
        assert_eq!(skin.len(), g.len() + 1);
        assert_eq!(skin.faces[g.len() * 4..], skin.faces[..4]);
        let rot = Quat::from_axis_angle(Vec3::Y, 0.7);
        let moved: Vec<f32> = verts
            .chunks(3)
            .flat_map(|v| (rot * Vec3::from_slice(v)).to_array())
            .collect();
        let mut out = Gaussians::new(0);
        skin.deform(&all, &FaceFrames::compute(&moved, &faces), &mut out);
        let got = Vec3::from_slice(&out.means[3 * g.len()..3 * g.len() + 3]);
        assert!((got - rot * p).length() < 1e-4, "{got} vs {}", rot * p);
    }

    #[test]
    fn a_reshaped_mesh_carries_gaussians_as_the_similarity_that_made_it() {
        // A rest shape scaled by s about the origin: every Gaussian (on or off the
        // surface) lands at s·p, s times as large, turned as before.
        let (verts, faces, g) = scene();
        let skin = FaceSkinning::bake(&verts, &faces, &g, 4);
        let s = 1.4f32;
        let grown: Vec<f32> = verts.iter().map(|v| s * v).collect();
        let mut out = Gaussians::new(0);
        skin.reshape(&g, &FaceFrames::compute(&grown, &faces), &mut out);
        for i in 0..g.len() {
            let want = s * Vec3::from_slice(&g.means[3 * i..3 * i + 3]);
            let got = Vec3::from_slice(&out.means[3 * i..3 * i + 3]);
            assert!((want - got).length() < 1e-4, "{want} vs {got}");
            let (q0, q1) = (
                quat_wxyz(&g.quats[4 * i..4 * i + 4]),
                quat_wxyz(&out.quats[4 * i..4 * i + 4]),
            );
            assert!(q0.dot(q1).abs() > 1.0 - 1e-5);
            for c in 0..3 {
                let grew = out.log_scales[3 * i + c] - g.log_scales[3 * i + c];
                assert!((grew - s.ln()).abs() < 1e-4, "scale grew by {grew}");
            }
        }
    }

    #[test]
    fn a_gaussian_binds_to_the_surface_it_sits_on_not_the_one_across_a_gap() {
        // Two octahedra (two legs) 0.1 apart; a Gaussian on the first one's inner tip is
        // nearer in space to the second one's faces than to most of its own.
        let (one, faces, _) = scene();
        let xs = || one.chunks(3).map(|p| p[0]);
        let gap = xs().fold(f32::MIN, f32::max) - xs().fold(f32::MAX, f32::min) + 0.1;
        let mut verts = one.clone();
        verts.extend(one.chunks(3).flat_map(|p| [p[0] + gap, p[1], p[2]]));
        let mut both = faces.clone();
        both.extend(faces.iter().map(|f| f.map(|v| v + 6)));
        let tip = Vec3::from_slice(&one[0..3]);
        let mut g = Gaussians::new(0);
        g.push(
            (tip - Vec3::new(0.02, 0.0, 0.0)).to_array(),
            [-3.0; 3],
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            &[0.5; 3],
        );
        let skin = FaceSkinning::bake(&verts, &both, &g, 6);
        let faces_bound = &skin.faces[..6];
        assert!(
            faces_bound.iter().all(|&f| f < 8),
            "bound to {faces_bound:?}; faces 8.. are the other octahedron"
        );
    }
}
