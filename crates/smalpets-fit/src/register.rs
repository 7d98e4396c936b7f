//! Registration: put the body model where the asset is before Stage I, so that the
//! head starts in the head, the legs in the legs and the tail in the tail.
//!
//! 1. The asset's shape is the visual hull of the training masks ([`crate::hull`]).
//! 2. All 24 axis-aligned orientations of the body are tried; for each, scale and
//!    translation match the second moments of the hull's surface, and the symmetric
//!    chamfer distance between body vertices and hull surface scores it.
//!    This is done for the rest pose and for each starting pose the caller gives
//!    (sitting, lying: a standing body explains a sitting animal best upside down).
//! 3. Each start's best orientation is refined together with scale, translation, β
//!    (pulled to the family mean) and θ (pulled to the start pose) by gradient descent
//!    on the chamfer distance, through LBS; the lowest refined chamfer wins.
//! 4. Quality: the silhouette IoU of the fitted body against the masks of held-out views;
//!    a low IoU (a non-quadruped, a broken mask) is reported, not hidden.

use glam::{Mat3, Quat, Vec3};
use kiddo::SquaredEuclidean;
use smalpets_core::adam::{Adam, AdamConfig};
use smalpets_smal::{BodyModel, BodyParams, Lbs, ParamGrads};

use crate::data::TrainData;
use crate::hull::{Silhouette, carve};

/// Below this silhouette IoU the fit is reported as poor.
pub const POOR_IOU: f32 = 0.6;

/// What registration found.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Registration {
    pub params: BodyParams,
    /// The chosen axis-aligned orientation, as a readable rotation matrix (rows).
    pub orientation: [[i8; 3]; 3],
    /// The start pose the registration came from (a name of `starts`, `stand` for the
    /// rest pose, `known` for a body given by the caller).
    pub start_pose: String,
    /// Chamfer distance (RMS, scene units) after the orientation search and after
    /// refinement.
    pub chamfer_search: f32,
    pub chamfer_refined: f32,
    /// Mean silhouette IoU of the fitted body over the held-out views.
    pub iou: f32,
    pub poor_fit: bool,
}

/// The 24 rotations that map coordinate axes to coordinate axes.
pub fn axis_rotations() -> Vec<Mat3> {
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    let mut out = Vec::new();
    for (i, &a) in axes.iter().enumerate() {
        for (j, &b) in axes.iter().enumerate() {
            if i == j {
                continue;
            }
            for sa in [1.0, -1.0] {
                for sb in [1.0, -1.0] {
                    let x = sa * a;
                    let y = sb * b;
                    out.push(Mat3::from_cols(x, y, x.cross(y)));
                }
            }
        }
    }
    out
}

fn tree(points: &[Vec3]) -> kiddo::KdTree<f32, 3> {
    let mut t = kiddo::KdTree::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        t.add(&p.to_array(), i as u64);
    }
    t
}

fn to_points(verts: &[f32]) -> Vec<Vec3> {
    verts.chunks_exact(3).map(Vec3::from_slice).collect()
}

fn centroid_and_spread(p: &[Vec3]) -> (Vec3, f32) {
    let c = p.iter().copied().sum::<Vec3>() / p.len().max(1) as f32;
    let s =
        (p.iter().map(|x| (*x - c).length_squared()).sum::<f32>() / p.len().max(1) as f32).sqrt();
    (c, s)
}

/// Symmetric mean squared chamfer distance; with `grad`, adds ∂/∂body into it.
fn chamfer(
    body: &[Vec3],
    hull: &[Vec3],
    hull_tree: &kiddo::KdTree<f32, 3>,
    grad: Option<&mut [f32]>,
) -> f32 {
    let body_tree = tree(body);
    let (nb, nh) = (body.len() as f32, hull.len() as f32);
    let mut total = 0.0;
    let mut g = grad;
    for (i, p) in body.iter().enumerate() {
        let nn = hull_tree.nearest_one::<SquaredEuclidean>(&p.to_array());
        total += nn.distance / nb;
        if let Some(g) = g.as_deref_mut() {
            let d = 2.0 * (*p - hull[nn.item as usize]) / nb;
            for c in 0..3 {
                g[3 * i + c] += d[c];
            }
        }
    }
    for h in hull {
        let nn = body_tree.nearest_one::<SquaredEuclidean>(&h.to_array());
        total += nn.distance / nh;
        if let Some(g) = g.as_deref_mut() {
            let k = nn.item as usize;
            let d = 2.0 * (body[k] - *h) / nh;
            for c in 0..3 {
                g[3 * k + c] += d[c];
            }
        }
    }
    total
}

/// The visual hull's surface of the training masks, with its search tree.
fn target_hull(data: &TrainData) -> Result<(Vec<Vec3>, kiddo::KdTree<f32, 3>), crate::FitError> {
    let views: Vec<Silhouette<'_>> = data
        .train
        .iter()
        .map(|&i| Silhouette {
            camera: &data.views[i].camera,
            alpha: &data.views[i].alpha,
        })
        .collect();
    let hull = carve(&views, 40, 1.1, 0.9);
    if hull.surface.len() < 20 {
        return Err(crate::FitError::NoForeground);
    }
    let t = tree(&hull.surface);
    Ok((hull.surface, t))
}

/// The registration of a body already known to sit where the asset is (the body a
/// photo proxy was made from, in the dataset's frame): no search, no refinement — the
/// chamfer pull to a rest pose would undo a pose the photo showed. Scored like
/// [`register`]; `orientation` is the nearest axis-aligned rotation to its global one.
pub fn register_known(
    model: &BodyModel,
    data: &TrainData,
    params: BodyParams,
) -> Result<Registration, crate::FitError> {
    let (hull, hull_tree) = target_hull(data)?;
    let verts = Lbs::new().forward(model, &params)?.verts.clone();
    let c = chamfer(&to_points(&verts), &hull, &hull_tree, None);
    let rot = Mat3::from_quat(Quat::from_scaled_axis(Vec3::from(params.global_orient)));
    let chamfers = (c, c);
    Ok(Registration::scored(
        model, data, &verts, params, rot, "known", chamfers,
    ))
}

impl Registration {
    /// The registration of `params` (posed as `verts`, oriented by about `rot`), scored
    /// on the held-out views; `chamfers` are the squared chamfers after the orientation
    /// search and after refinement.
    fn scored(
        model: &BodyModel,
        data: &TrainData,
        verts: &[f32],
        params: BodyParams,
        rot: Mat3,
        start_pose: &str,
        (search, refined): (f32, f32),
    ) -> Self {
        let iou = silhouette_iou(model, verts, data);
        Self {
            params,
            orientation: std::array::from_fn(|i| {
                std::array::from_fn(|j| rot.col(j)[i].round() as i8)
            }),
            start_pose: start_pose.into(),
            chamfer_search: search.sqrt(),
            chamfer_refined: refined.sqrt(),
            iou,
            poor_fit: iou < POOR_IOU,
        }
    }
}

/// A pose registration may start from: animals are captured sitting and lying as often
/// as standing, and a standing body explains a sitting one best upside down.
#[derive(Debug, Clone, PartialEq)]
pub struct StartPose {
    pub name: String,
    /// θ, `3 × joints`.
    pub pose: Vec<f32>,
}

/// One orientation-search result: a start pose at its best axis-aligned rotation.
struct Candidate {
    chamfer: f32,
    rot: Mat3,
    params: BodyParams,
    start: usize,
}

/// Registers `model` to the dataset. `betas` is the starting shape (a family mean);
/// `starts` are the poses tried (none, or none for this model: the rest pose alone). Each start is searched
/// over the 24 orientations and refined at its best one; the lowest refined chamfer
/// wins.
pub fn register(
    model: &BodyModel,
    data: &TrainData,
    betas: &[f32],
    starts: &[StartPose],
    refine_iters: usize,
) -> Result<Registration, crate::FitError> {
    let (hull, hull_tree) = target_hull(data)?;
    let (hc, hs) = centroid_and_spread(&hull);

    let mut base = BodyParams::zeros(model);
    let nb = betas.len().min(model.num_betas());
    base.betas[..nb].copy_from_slice(&betas[..nb]);
    let rest = [StartPose {
        name: "stand".into(),
        pose: base.pose.clone(),
    }];
    let mut starts: Vec<&StartPose> = starts
        .iter()
        .filter(|s| s.pose.len() == base.pose.len())
        .collect();
    if starts.is_empty() {
        starts.extend(&rest);
    }
    let mut lbs = Lbs::new();

    // 2. Orientation search, per start pose.
    let mut candidates = Vec::new();
    for (k, start) in starts.iter().enumerate() {
        let mut params = base.clone();
        params.pose.clone_from(&start.pose);
        let posed = to_points(&lbs.forward(model, &params)?.verts);
        let (bc, bs) = centroid_and_spread(&posed);
        let s = hs / bs;
        let mut best = (f32::INFINITY, Mat3::IDENTITY);
        for r in axis_rotations() {
            let placed: Vec<Vec3> = posed.iter().map(|p| hc + s * (r * (*p - bc))).collect();
            let c = chamfer(&placed, &hull, &hull_tree, None);
            if c < best.0 {
                best = (c, r);
            }
        }
        let (chamfer, rot) = best;
        let (axis, angle) = Quat::from_mat3(&rot).to_axis_angle();
        params.global_orient = (axis * angle).to_array();
        params.scale = s;
        params.transl = (hc - s * (rot * bc)).to_array();
        candidates.push(Candidate {
            chamfer,
            rot,
            params,
            start: k,
        });
    }

    // 3. Refinement of each start through LBS; the best refined fit is kept.
    let mut chosen: Option<(f32, Candidate)> = None;
    for mut c in candidates {
        let refined = refine(
            model,
            &mut lbs,
            &mut c.params,
            &starts[c.start].pose,
            (&hull, &hull_tree),
            hs,
            refine_iters,
        )?
        .unwrap_or(c.chamfer);
        if chosen.as_ref().is_none_or(|(best, _)| refined < *best) {
            chosen = Some((refined, c));
        }
    }
    let (chamfer_refined, c) = chosen.expect("there is always a start pose");

    // 4. Quality on held-out views.
    let verts = lbs.forward(model, &c.params)?.verts.clone();
    Ok(Registration::scored(
        model,
        data,
        &verts,
        c.params,
        c.rot,
        &starts[c.start].name,
        (c.chamfer, chamfer_refined),
    ))
}

/// Gradient descent of scale, translation, orientation, β (pulled to its start) and θ
/// (pulled to `pose0`, which keeps legs legs) on the chamfer distance to the hull.
/// Returns the last chamfer (None without iterations).
fn refine(
    model: &BodyModel,
    lbs: &mut Lbs,
    params: &mut BodyParams,
    pose0: &[f32],
    (hull, hull_tree): (&[Vec3], &kiddo::KdTree<f32, 3>),
    hull_spread: f32,
    iters: usize,
) -> Result<Option<f32>, crate::FitError> {
    let mut adam = Adam::new(
        AdamConfig {
            eps: 1e-8,
            ..Default::default()
        },
        &[
            (5e-3, 3),
            (5e-3, 3),
            (5e-3, 1),
            (2e-2, params.betas.len()),
            (1e-2, params.pose.len()),
        ],
    );
    let mut grads = ParamGrads::default();
    let beta0 = params.betas.clone();
    let scale2 = (hull_spread * hull_spread).max(1e-6);
    let mut last = None;
    for _ in 0..iters {
        let posed = to_points(&lbs.forward(model, params)?.verts);
        let mut v = vec![0.0f32; posed.len() * 3];
        last = Some(chamfer(&posed, hull, hull_tree, Some(&mut v)));
        lbs.backward(model, &v, None, &mut grads);
        for (g, (b, b0)) in grads.betas.iter_mut().zip(params.betas.iter().zip(&beta0)) {
            *g += 1e-2 * scale2 * 2.0 * (b - b0);
        }
        for (g, (th, th0)) in grads.pose.iter_mut().zip(params.pose.iter().zip(pose0)) {
            *g += 5e-2 * scale2 * 2.0 * (th - th0);
        }
        adam.step(
            &mut [
                &mut params.global_orient,
                &mut params.transl,
                std::slice::from_mut(&mut params.scale),
                &mut params.betas,
                &mut params.pose,
            ],
            &[
                &grads.global_orient,
                &grads.transl,
                std::slice::from_ref(&grads.scale),
                &grads.betas,
                &grads.pose,
            ],
        );
        params.scale = params.scale.max(1e-3);
    }
    Ok(last)
}

/// Mean IoU between the body's silhouette (software-rendered) and the masks of the
/// held-out views.
pub fn silhouette_iou(model: &BodyModel, verts: &[f32], data: &TrainData) -> f32 {
    let mesh = smalpets_views::Mesh::from_triangles(
        to_points(verts),
        model.faces.clone(),
        [1.0, 1.0, 1.0, 1.0],
    );
    let opts = smalpets_views::MeshRenderOptions::default();
    let views = data.test_views();
    let mut total = 0.0;
    for v in &views {
        let img = smalpets_views::render_mesh(&mesh, &v.camera, &opts);
        let (mut inter, mut uni) = (0u32, 0u32);
        for (p, &a) in img.pixels().zip(&v.alpha) {
            let (x, y) = (p[3] >= 128, a >= 0.5);
            inter += (x && y) as u32;
            uni += (x || y) as u32;
        }
        total += if uni == 0 {
            0.0
        } else {
            inter as f32 / uni as f32
        };
    }
    total / views.len().max(1) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_24_distinct_proper_rotations() {
        let r = axis_rotations();
        assert_eq!(r.len(), 24);
        for (i, a) in r.iter().enumerate() {
            assert!((a.determinant() - 1.0).abs() < 1e-6);
            for b in &r[i + 1..] {
                assert!((*a - *b).to_cols_array().iter().any(|x| x.abs() > 0.5));
            }
        }
    }
}
