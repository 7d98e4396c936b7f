//! After Stage II, before the skinning is baked: the body is drawn onto the Gaussians it
//! will carry.
//!
//! Stage II frees the Gaussians and lets L_dist pull the body after them, but only a
//! little: the body moves every tenth step at the offsets' small learning rate, and
//! L_dist is a mean of distances, so the few Gaussians far off the body pull no harder
//! than the many on it. Where the asset is thicker or thinner than the body (a coat's
//! ruff, a thin cartoon leg) Gaussians end 0.02–0.08 body lengths off the surface.
//! Skinning carries such a Gaussian through face frames it does not sit on, so it
//! swings wide when the joint under it turns and passes through the next part's coat
//! when that part comes near (the drift `smalpets motions --check` measures).
//!
//! The hug moves only the per-vertex offsets d (β, θ and the global transform stay),
//! in rounds of closest points, as ICP does: every Gaussian within `reach` of the body
//! pulls the surface point nearest to it, far ones softly, and no face may fold. The
//! hug moves no Gaussian; the body that ships, and its joints, which follow the
//! offsets, are the hugged one. Then [`hold_in`] draws the few Gaussians the surface
//! could not reach in to [`HugOptions::hold`] of it, before Stage II's held-out PSNR is
//! measured, so the reported renders are the shipped ones.
//!
//! Measured on the `default` fits of the nine test assets: Gaussians farther than 0.02
//! body lengths from the body 0.25–4.3% before, at most 0.07% after; on four of them
//! (SPAR3D husky, tabby and horse, the Fox) library motions within the drift and
//! stretch bounds 3, 3, 5 and 7 of 10 without the hug, 10, 6, 9 and 9 with it. A
//! Laplacian- and edge-regularised gradient descent on the same distances (Adam)
//! folded 16–68 faces and passed fewer.

use glam::{Mat3, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use smalpets_smal::losses::mesh_edges;
use smalpets_smal::mesh_distance::{MeshDistance, body_length, distances_in_body_lengths, vertex};
use smalpets_smal::{BodyModel, BodyParams, Lbs, SmalError};
use smalpets_splat::Gaussians;

/// How the body is drawn onto the Gaussians (fields an options file leaves out keep
/// their defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HugOptions {
    /// Rounds of pull and smooth; 0 ships the Stage II body as it is.
    pub iters: usize,
    /// Fraction of the smoothed pull each round applies.
    pub step: f32,
    /// Passes of neighbour averaging of the pull each round: more is stiffer (a pull
    /// spreads over about this many rings of vertices), fewer follows the Gaussians
    /// closer and risks folds.
    pub smooth: usize,
    /// Gaussians farther than this from the Stage II body (body lengths) do not pull:
    /// they are not on it (Stage II prunes beyond the same distance while it densifies).
    pub reach: f32,
    /// At most this many Gaussians (evenly strided) pull.
    pub sample: usize,
    /// Distance (body lengths) at which a Gaussian's pull is halved.
    pub soft: f32,
    /// Once the body is drawn on, Gaussians still farther than this from it (body
    /// lengths) are drawn in to it ([`hold_in`]); 0 leaves them.
    pub hold: f32,
}

impl Default for HugOptions {
    fn default() -> Self {
        Self {
            iters: 60,
            step: 0.5,
            smooth: 0,
            reach: 0.08,
            sample: 20_000,
            soft: 0.02,
            hold: 0.015,
        }
    }
}

/// The fraction of a face's Stage II area, measured along its Stage II normal, below
/// which it counts as folded: the hug's moves may not take a face there.
pub const FOLD_AT: f32 = 0.5;

/// Whether the face `(a, b, c)` keeps at least [`FOLD_AT`] of its reference area along
/// its reference normal `n0` (unnormalised); a degenerate reference face always does.
fn unfolded(a: Vec3, b: Vec3, c: Vec3, n0: Vec3) -> bool {
    let len2 = n0.length_squared();
    len2 <= 1e-24 || (b - a).cross(c - a).dot(n0) / len2 >= FOLD_AT
}

/// Stage II normals (unnormalised, `(b − a) × (c − a)`) of `faces` on `verts`.
fn normals(verts: &[f32], faces: &[[u32; 3]]) -> Vec<Vec3> {
    faces
        .iter()
        .map(|f| {
            let (a, b, c) = (
                vertex(verts, f[0]),
                vertex(verts, f[1]),
                vertex(verts, f[2]),
            );
            (b - a).cross(c - a)
        })
        .collect()
}

/// Shortens the moves `pull` of the vertices of any face they would fold (its area
/// along its reference normal below [`FOLD_AT`] of the reference area), halving them
/// up to four times and then dropping them: a folded face turns the frames of the
/// Gaussians bound to it inside out, and a collapsed one spins them as the body poses.
fn keep_unfolded(verts: &[f32], faces: &[[u32; 3]], n0: &[Vec3], pull: &mut [Vec3]) {
    let moved = |pull: &[Vec3], v: u32| vertex(verts, v) + pull[v as usize];
    for round in 0..5 {
        let mut any = false;
        for (f, &n0) in faces.iter().zip(n0) {
            if unfolded(moved(pull, f[0]), moved(pull, f[1]), moved(pull, f[2]), n0) {
                continue;
            }
            any = true;
            let k = if round < 4 { 0.5 } else { 0.0 };
            for &v in f {
                pull[v as usize] *= k;
            }
        }
        if !any {
            break;
        }
    }
}

/// The faces whose area along their reference normal `n0` fell below [`FOLD_AT`] of
/// their reference area.
fn folded(verts: &[f32], faces: &[[u32; 3]], n0: &[Vec3]) -> usize {
    faces
        .iter()
        .zip(n0)
        .filter(|&(f, &n0)| {
            let v = |i: usize| vertex(verts, f[i]);
            !unfolded(v(0), v(1), v(2), n0)
        })
        .count()
}

/// What the hug did, in body lengths.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HugReport {
    pub iters: usize,
    /// Gaussians within reach that pulled.
    pub pulling: usize,
    /// Of all Gaussians, the fraction farther than 0.02 body lengths from the body
    /// (the guard's drift bound), before and after.
    pub beyond_002_before: f32,
    pub beyond_002_after: f32,
    /// 99th percentile of the Gaussians' distance to the body, before and after.
    pub p99_before: f32,
    pub p99_after: f32,
    /// Largest move of a vertex.
    pub max_move: f32,
    /// Faces left below [`FOLD_AT`] of their Stage II area along their normal.
    pub folded: usize,
    /// Gaussians drawn in to [`HugOptions::hold`] of the body ([`hold_in`]).
    #[serde(default)]
    pub held_in: usize,
}

/// The distance of every Gaussian in `g` to the mesh, in body lengths.
fn summary(d: &[f32]) -> (f32, f32) {
    let p99 = smalpets_core::stats::p99(&mut d.to_vec(), 0.0);
    let beyond = d.iter().filter(|&&x| x > 0.02).count() as f32 / d.len().max(1) as f32;
    (beyond, p99)
}

/// Draws the body of `params` onto the Gaussians `g` (see the module docs); returns
/// what it did. `params.offsets` is replaced; with `iters` = 0 nothing changes.
///
/// Each round every vertex is pulled by the mean of `p − q` over the Gaussians `p`
/// whose closest surface point `q` lies on its faces (barycentric weights), the pulls
/// are averaged with the neighbours' `smooth` times, and `step` of it is carried back
/// to the offsets through the transpose of the skinning (a rotation times the global
/// scale, so dividing by the scale squared inverts it).
pub fn hug(
    model: &BodyModel,
    params: &mut BodyParams,
    g: &Gaussians,
    o: &HugOptions,
) -> Result<HugReport, SmalError> {
    let nv = model.num_verts();
    let faces = &model.faces;
    let mut lbs = Lbs::new();
    let start = lbs.forward(model, params)?.verts.clone();
    let body = body_length(&start);
    let before = distances_in_body_lengths(&start, faces, &g.means);
    let (beyond_002_before, p99_before) = summary(&before);
    let stride = g.len().div_ceil(o.sample.max(1)).max(1);
    let points: Vec<Vec3> = (0..g.len())
        .step_by(stride)
        .filter(|&i| before[i] <= o.reach)
        .map(|i| Vec3::from_slice(&g.means[3 * i..3 * i + 3]))
        .collect();
    let mut report = HugReport {
        pulling: points.len(),
        beyond_002_before,
        p99_before,
        beyond_002_after: beyond_002_before,
        p99_after: p99_before,
        ..Default::default()
    };
    if o.iters == 0 || points.is_empty() {
        return Ok(report);
    }
    let neighbours = Neighbours::new(faces, nv);
    let n0 = normals(&start, faces);
    let (mut pull, mut weight, mut next) =
        (vec![Vec3::ZERO; nv], vec![0.0f32; nv], vec![Vec3::ZERO; nv]);
    for _ in 0..o.iters {
        let verts = &lbs.forward(model, params)?.verts;
        let mesh = MeshDistance::new(verts, faces);
        let hits: Vec<_> = points.par_iter().map(|&p| (p, mesh.closest(p))).collect();
        pull.iter_mut().for_each(|x| *x = Vec3::ZERO);
        weight.iter_mut().for_each(|x| *x = 0.0);
        for (p, hit) in hits {
            let f = faces[hit.face as usize];
            let q = mesh.point(&hit);
            // A far Gaussian pulls less (Geman–McClure): a patch of the coat far off
            // the body moves it, one stray does not raise a spike.
            let r = hit.distance / (o.soft * body);
            let w = 1.0 / (1.0 + r * r);
            for i in 0..3 {
                pull[f[i] as usize] += w * hit.bary[i] * (p - q);
                weight[f[i] as usize] += hit.bary[i];
            }
        }
        for (p, &w) in pull.iter_mut().zip(&weight) {
            *p = if w > 1e-6 { *p / w } else { Vec3::ZERO };
        }
        for _ in 0..o.smooth {
            neighbours.average(&pull, &mut next);
            std::mem::swap(&mut pull, &mut next);
        }
        pull.iter_mut().for_each(|p| *p *= o.step);
        keep_unfolded(verts, faces, &n0, &mut pull);
        // Each vertex's pull carried back to its offset through the inverse of its
        // blended skinning transform (the joints follow the offsets too; the next
        // round measures where that left the surface).
        let skin = &lbs.posed().skinning;
        let offsets = params.offsets.get_or_insert_with(|| vec![0.0; 3 * nv]);
        for (v, p) in pull.iter().enumerate() {
            let m: Mat3 = model
                .weights
                .row(v)
                .map(|(j, w)| w * Mat3::from(skin[j].matrix3))
                .fold(Mat3::ZERO, |a, b| a + b);
            if m.determinant().abs() < 1e-12 {
                continue;
            }
            let d = m.inverse() * *p;
            for c in 0..3 {
                offsets[3 * v + c] += d[c];
            }
        }
    }
    let verts = lbs.forward(model, params)?.verts.clone();
    let after = distances_in_body_lengths(&verts, faces, &g.means);
    (report.beyond_002_after, report.p99_after) = summary(&after);
    report.iters = o.iters;
    report.folded = folded(&verts, faces, &n0);
    report.max_move = verts
        .chunks_exact(3)
        .zip(start.chunks_exact(3))
        .map(|(a, b)| (Vec3::from_slice(a) - Vec3::from_slice(b)).length() / body)
        .fold(0.0, f32::max);
    Ok(report)
}

/// Moves every Gaussian of `g` farther than `hold` body lengths from the body `verts`
/// in along the line to its closest surface point, to `hold` from it, unless it is
/// itself larger than `hold` (its largest scale); returns how many moved (none for
/// `hold` = 0).
///
/// What the hug cannot reach (a coat's fold in the crease between thigh and belly, a
/// tuft the smooth surface would fold to follow) sits there as far from the body as
/// it was. When the next part comes near (the shin folding against the thigh as the
/// animal sits, the thigh swinging forward against the belly), the distance to the
/// surface shrinks by up to all of that: past the animation guard's drift bound (0.02
/// body lengths) for a Gaussian farther off than that; held at 0.015 it stays within.
/// On the SPAR3D tabby's `default` fit that is 274 of 88k Gaussians (0.3%) and the
/// library's worst drift 0.0230 → 0.0160. A large splat that far off stands for a part
/// the body does not reach (the SPAR3D horse's far front leg, drawn by a few splats 4–6%
/// of the body length across): moved, that part's look moved with it, and Stage II's
/// held-out PSNR fell from 34.50 to 33.14 dB for 33 Gaussians moved.
pub fn hold_in(verts: &[f32], faces: &[[u32; 3]], g: &mut Gaussians, hold: f32) -> usize {
    if hold <= 0.0 {
        return 0;
    }
    let limit = hold * body_length(verts);
    let mesh = MeshDistance::new(verts, faces);
    let moves: Vec<Option<Vec3>> = g
        .means
        .par_chunks_exact(3)
        .zip(g.log_scales.par_chunks_exact(3))
        .map(|(m, s)| {
            let p = Vec3::from_slice(m);
            if s.iter().fold(f32::MIN, |a, &b| a.max(b)).exp() > limit {
                return None;
            }
            let hit = mesh.closest(p);
            (hit.distance > limit).then(|| {
                let q = mesh.point(&hit);
                q + (p - q) * (limit / hit.distance)
            })
        })
        .collect();
    let mut moved = 0;
    for (m, to) in g.means.chunks_exact_mut(3).zip(moves) {
        if let Some(to) = to {
            m.copy_from_slice(&to.to_array());
            moved += 1;
        }
    }
    moved
}

/// The vertices sharing an edge with each vertex (compressed rows).
struct Neighbours {
    start: Vec<usize>,
    list: Vec<u32>,
}

impl Neighbours {
    fn new(faces: &[[u32; 3]], nv: usize) -> Self {
        let mut rows = vec![Vec::new(); nv];
        for [a, b] in mesh_edges(faces) {
            rows[a as usize].push(b);
            rows[b as usize].push(a);
        }
        let mut start = vec![0];
        let mut list = Vec::new();
        for r in rows {
            list.extend(r);
            start.push(list.len());
        }
        Self { start, list }
    }

    /// `out[v]` = the mean of `x` over v and its neighbours.
    fn average(&self, x: &[Vec3], out: &mut [Vec3]) {
        for (v, o) in out.iter_mut().enumerate() {
            let row = &self.list[self.start[v]..self.start[v + 1]];
            let sum: Vec3 = row.iter().map(|&u| x[u as usize]).sum::<Vec3>() + x[v];
            *o = sum / (row.len() + 1) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smalpets_smal::quadruped::builtin;

    /// Gaussians at points spread over every face of `verts` (centroid and three
    /// points towards the corners).
    fn on_surface(verts: &[f32], faces: &[[u32; 3]]) -> Gaussians {
        let mut g = Gaussians::new(0);
        for f in faces {
            let (a, b, c) = (
                vertex(verts, f[0]),
                vertex(verts, f[1]),
                vertex(verts, f[2]),
            );
            for w in [
                [1.0, 1.0, 1.0],
                [4.0, 1.0, 1.0],
                [1.0, 4.0, 1.0],
                [1.0, 1.0, 4.0],
            ] {
                let p = (w[0] * a + w[1] * b + w[2] * c) / (w[0] + w[1] + w[2]);
                g.push(
                    p.to_array(),
                    [-5.0; 3],
                    [1.0, 0.0, 0.0, 0.0],
                    0.0,
                    &[0.0; 3],
                );
            }
        }
        g
    }

    fn mean_distance(from: &[f32], to: &[f32], faces: &[[u32; 3]]) -> f32 {
        let mesh = MeshDistance::new(to, faces);
        let d: f32 = from
            .chunks_exact(3)
            .map(|p| mesh.closest(Vec3::from_slice(p)).distance)
            .sum();
        d / (from.len() / 3) as f32 / body_length(to)
    }

    /// A body whose coat is thicker over the back half and thinner over the front (by
    /// up to 3% of the body length along the vertex normals), and the plain body it
    /// starts from.
    fn swollen() -> (BodyParams, Vec<f32>, Vec<f32>) {
        let model = builtin();
        let params = BodyParams::zeros(model);
        let plain = Lbs::new().forward(model, &params).unwrap().verts.clone();
        let body = body_length(&plain);
        let mut normal = vec![Vec3::ZERO; model.num_verts()];
        for (f, n) in model.faces.iter().zip(normals(&plain, &model.faces)) {
            for &v in f {
                normal[v as usize] += n;
            }
        }
        let xs: Vec<f32> = plain.chunks_exact(3).map(|p| p[0]).collect();
        let (lo, hi) = xs
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let offsets: Vec<f32> = normal
            .iter()
            .zip(&xs)
            .flat_map(|(n, &x)| {
                let t = 2.0 * (x - lo) / (hi - lo) - 1.0;
                (0.03 * body * t * n.normalize_or_zero()).to_array()
            })
            .collect();
        let truth = BodyParams {
            offsets: Some(offsets),
            ..params.clone()
        };
        let swollen = Lbs::new().forward(model, &truth).unwrap().verts.clone();
        (params, plain, swollen)
    }

    #[test]
    fn the_body_is_drawn_onto_a_coat_of_known_thickness_without_folding() {
        let model = builtin();
        let (mut params, plain, truth) = swollen();
        let g = on_surface(&truth, &model.faces);
        let r = hug(model, &mut params, &g, &HugOptions::default()).unwrap();
        let hugged = Lbs::new().forward(model, &params).unwrap().verts.clone();
        let (before, after) = (
            mean_distance(&truth, &plain, &model.faces),
            mean_distance(&truth, &hugged, &model.faces),
        );
        assert!(
            after < 0.3 * before,
            "the true surface is {before:.4} body lengths from the plain body, {after:.4} from the hugged one"
        );
        assert!(r.beyond_002_before > 0.1, "{r:?}");
        assert!(
            r.beyond_002_after < 0.01 && r.p99_after < 0.5 * r.p99_before,
            "{r:?}"
        );
        let flipped = model
            .faces
            .iter()
            .zip(
                normals(&plain, &model.faces)
                    .iter()
                    .zip(normals(&hugged, &model.faces)),
            )
            .filter(|(_, (a, b))| a.dot(*b) <= 0.0)
            .count();
        assert_eq!(flipped, 0, "faces turned inside out");
    }

    #[test]
    fn gaussians_beyond_reach_do_not_pull_and_zero_rounds_change_nothing() {
        let model = builtin();
        let (params, plain, _) = swollen();
        let mut g = on_surface(&plain, &model.faces);
        let body = body_length(&plain);
        // Above the highest point of the body by a fifth of its length.
        let top = (0..model.num_verts() as u32)
            .map(|v| vertex(&plain, v))
            .max_by(|a, b| a.z.total_cmp(&b.z))
            .unwrap();
        let far = top + Vec3::new(0.0, 0.0, 0.2 * body);
        g.push(
            far.to_array(),
            [-5.0; 3],
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            &[0.0; 3],
        );
        let mut hugged = params.clone();
        let r = hug(model, &mut hugged, &g, &HugOptions::default()).unwrap();
        assert!(r.max_move < 1e-3, "{r:?}");
        let mut same = params.clone();
        let o = HugOptions {
            iters: 0,
            ..Default::default()
        };
        let r = hug(model, &mut same, &g, &o).unwrap();
        assert_eq!(same, params);
        assert_eq!(
            (r.beyond_002_after, r.p99_after),
            (r.beyond_002_before, r.p99_before)
        );
    }

    #[test]
    fn gaussians_off_the_body_are_drawn_in_to_the_hold_along_their_closest_point() {
        let model = builtin();
        let (_, plain, _) = swollen();
        let body = body_length(&plain);
        let mut g = on_surface(&plain, &model.faces);
        let on = g.len();
        let top = (0..model.num_verts() as u32)
            .map(|v| vertex(&plain, v))
            .max_by(|a, b| a.z.total_cmp(&b.z))
            .unwrap();
        // Straight above the highest vertex, 0.01 (within the hold) and 0.05 and 0.3
        // body lengths (beyond it): the closest point of each is that vertex. The last,
        // 0.05 off and a tenth of the body across, is a part the body does not reach.
        let small = (0.002 * body).ln();
        let large = (0.1 * body).ln();
        for (h, s) in [(0.01, small), (0.05, small), (0.3, small), (0.05, large)] {
            let p = top + Vec3::new(0.0, 0.0, h * body);
            g.push(p.to_array(), [s; 3], [1.0, 0.0, 0.0, 0.0], 0.0, &[0.0; 3]);
        }
        let before = g.means.clone();
        assert_eq!(hold_in(&plain, &model.faces, &mut g, 0.0), 0);
        assert_eq!(g.means, before);
        assert_eq!(hold_in(&plain, &model.faces, &mut g, 0.015), 2);
        assert_eq!(
            g.means[..3 * on],
            before[..3 * on],
            "Gaussians on the body moved"
        );
        assert_eq!(
            g.means[3 * (on + 3)..],
            before[3 * (on + 3)..],
            "the large one moved"
        );
        let height = |i: usize| (g.means[3 * i + 2] - top.z) / body;
        let at = |i: usize| Vec3::from_slice(&g.means[3 * i..3 * i + 3]);
        assert!((height(on) - 0.01).abs() < 1e-5);
        for i in [on + 1, on + 2] {
            assert!((height(i) - 0.015).abs() < 1e-4, "{}", height(i));
            let side = (at(i) - top) * Vec3::new(1.0, 1.0, 0.0);
            assert!(side.length() < 1e-4 * body, "moved sideways by {side}");
        }
    }
}
