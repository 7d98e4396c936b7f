//! Registration: put the body model where the asset is before Stage I, so that the
//! head starts in the head, the legs in the legs and the tail in the tail.
//!
//! 1. The asset's shape is the visual hull of the training masks ([`crate::hull`]).
//! 2. All 24 axis-aligned orientations of the body are tried from each start pose the
//!    caller gives (standing, mid-stride, sitting, lying); for each, scale and
//!    translation match the second moments of the hull's surface, and the symmetric
//!    chamfer distance between body vertices and hull surface ranks it. The best few
//!    orientations of every start pose are hypotheses.
//! 3. Each hypothesis is refined together with scale, translation, β (pulled to the
//!    family mean) and θ (pulled to its start pose) by gradient descent on the chamfer
//!    distance through LBS, then screened by a short silhouette fit
//!    ([`crate::body_fit`], start pose held) and scored by what it explains: its mean
//!    silhouette IoU over the training views. Chamfer alone prefers a body that fills
//!    the hull's volume in the wrong pose (a sitting body in a standing animal); the
//!    outlines do not. The best-scoring hypothesis wins, and every score is reported.
//! 4. The best two hypotheses of different start poses are fitted to all the training
//!    outlines (limbs, shape, offsets); the better fit wins.
//! 5. Quality: the silhouette IoU of the fitted body against the masks of held-out views;
//!    a low IoU (a non-quadruped, a broken mask) is reported, not hidden.

use glam::{Mat3, Quat, Vec3};
use kiddo::SquaredEuclidean;
use smalpets_core::adam::{Adam, AdamConfig};
use smalpets_smal::{BodyModel, BodyParams, Lbs, ParamGrads};

use crate::body_fit::{BodyFitOptions, BodyFitter, outlines};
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
    /// What the body was found doing, which need not be where it started (a body
    /// started lying can unfold its legs into a walking animal's outlines): here the
    /// start pose nearest the fitted pose (the least RMS joint rotation between them);
    /// `smalpets fit` reports the posture read off the fitted body's geometry instead
    /// (`smalpets_rig::motion::posture::classify`), which angles can mislead.
    #[serde(default)]
    pub pose: String,
    /// Chamfer distance (RMS, scene units) after the orientation search and after
    /// refinement.
    pub chamfer_search: f32,
    pub chamfer_refined: f32,
    /// Mean silhouette IoU of the fitted body over the held-out views.
    pub iou: f32,
    pub poor_fit: bool,
    /// Every start hypothesis and its scores, the chosen one first.
    #[serde(default)]
    pub hypotheses: Vec<Hypothesis>,
    /// Seconds spent searching (hull, orientations, refinement, screening) and fitting
    /// the winner's body to the outlines.
    #[serde(default)]
    pub seconds_search: f32,
    #[serde(default)]
    pub seconds_body_fit: f32,
}

/// One start hypothesis of the search: a start pose at one axis-aligned orientation.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hypothesis {
    pub start_pose: String,
    pub orientation: [[i8; 3]; 3],
    /// RMS chamfer distance (scene units) at the orientation search and after refinement.
    pub chamfer_search: f32,
    pub chamfer_refined: f32,
    /// Mean silhouette IoU over the screened training views after the screening fit.
    pub iou: f32,
    /// Whether the body's up is the scene's up (standing, sitting or lying on its belly,
    /// not on its side or back).
    pub upright: bool,
    /// What ranks the hypotheses for the final fits: `iou`, plus [`UPRIGHT_BONUS`] when
    /// upright.
    pub score: f32,
    /// For the finalists, the mean training-view IoU after the full body fit, which
    /// (with the same bonus) chooses.
    pub fitted_iou: Option<f32>,
    /// For the finalists, how far the fit moved the joints from the start pose: the RMS
    /// over joints of the rotation angle between fitted and start rotation, radians.
    pub pose_change: Option<f32>,
}

/// How much silhouette IoU an upright body is given over one on its side or back when
/// the scene's up is known: animals stand, sit and lie belly-down far more often than a
/// sideways body explains their outlines better, yet a body on its side can fill a
/// sitting animal's outlines nearly as well (a lying body on end, measured 0.70 against
/// 0.70 on a sitting cat statue), and it animates as nonsense.
pub const UPRIGHT_BONUS: f32 = 0.03;

/// A rotation is upright when it keeps the body's up (+z) within this cosine of `up`.
const UPRIGHT_COS: f32 = 0.9;

/// How registration searches (in `FitOptions::registration`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RegistrationOptions {
    /// Chamfer refinement iterations of each hypothesis.
    pub refine_iters: usize,
    /// Orientations kept per start pose after the chamfer search.
    pub orientations_per_start: usize,
    /// Voxels along the longest side of the visual hull's grid.
    pub hull_grid: usize,
    /// Half the side of the hull's grid, in the dataset's units (`smalpets views`
    /// normalises the asset into the unit sphere).
    pub hull_half_extent: f32,
    /// Fraction of the views seeing a voxel whose masks must cover it for the hull to
    /// keep it (below 1, so one imperfect mask does not cut a leg off).
    pub hull_agree: f32,
    /// Fewest hull surface voxels that count as an animal; fewer means the masks are
    /// (nearly) empty.
    pub hull_min_voxels: usize,
    /// Adam learning rates of the chamfer refinement: global orientation, translation,
    /// scale, shape β, pose θ.
    pub refine_lr: [f32; 5],
    /// Weights of the refinement's pulls of β and θ towards their start (relative to
    /// the hull's spread²): θ's keeps legs legs.
    pub refine_shape_pull: f32,
    pub refine_pose_pull: f32,
    /// Best-screened hypotheses (of different start poses) that get the full body fit.
    pub finalists: usize,
    /// The silhouette fit that screens hypotheses and then fits the winner's body.
    pub body_fit: BodyFitOptions,
}

impl Default for RegistrationOptions {
    fn default() -> Self {
        Self {
            refine_iters: 100,
            orientations_per_start: 2,
            hull_grid: 40,
            hull_half_extent: 1.1,
            hull_agree: 0.9,
            hull_min_voxels: 20,
            refine_lr: [5e-3, 5e-3, 5e-3, 2e-2, 1e-2],
            refine_shape_pull: 1e-2,
            refine_pose_pull: 5e-2,
            finalists: 3,
            body_fit: BodyFitOptions::default(),
        }
    }
}

impl RegistrationOptions {
    /// The search of a fit preset: `fast` shortens the screening and the body fit's
    /// phases and leaves out its offsets (screening one orientation per start and
    /// fitting two finalists registered the SPAR3D horse sitting, so the search keeps
    /// its width) (seconds, and a clean demo, matter more than the last
    /// percent of IoU there; see `BodyFitOptions::offset_iters`); `paper` lengthens them.
    pub fn for_preset(preset: crate::options::Preset) -> Self {
        use crate::options::Preset;
        let d = BodyFitOptions::default();
        let body_fit = match preset {
            Preset::Fast => BodyFitOptions {
                screen_iters: 10,
                screen_views: 6,
                pose_iters: 60,
                shape_iters: 40,
                offset_iters: 0,
                ..d
            },
            Preset::Default => d,
            Preset::Paper => BodyFitOptions {
                pose_iters: 250,
                shape_iters: 200,
                offset_iters: 200,
                ..d
            },
        };
        Self {
            body_fit,
            ..Self::default()
        }
    }
}

/// RMS over joints of the angle between the rotations of two poses (axis-angle, flat).
fn pose_change(a: &[f32], b: &[f32]) -> f32 {
    let angle = |p: &[f32], q: &[f32]| {
        let (qa, qb) = (
            Quat::from_scaled_axis(Vec3::from_slice(p)),
            Quat::from_scaled_axis(Vec3::from_slice(q)),
        );
        qa.angle_between(qb)
    };
    let n = a.len() / 3;
    let sum: f32 = a
        .chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| angle(p, q).powi(2))
        .sum();
    (sum / n.max(1) as f32).sqrt()
}

fn is_upright(rot: Mat3, up: Vec3) -> bool {
    (rot * Vec3::Z).dot(up.normalize_or_zero()) > UPRIGHT_COS
}

fn readable(rot: Mat3) -> [[i8; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| rot.col(j)[i].round() as i8))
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
fn target_hull(
    data: &TrainData,
    opts: &RegistrationOptions,
) -> Result<(Vec<Vec3>, kiddo::KdTree<f32, 3>), crate::FitError> {
    let views: Vec<Silhouette<'_>> = data
        .train
        .iter()
        .map(|&i| Silhouette {
            camera: &data.views[i].camera,
            alpha: &data.views[i].alpha,
        })
        .collect();
    let hull = carve(
        &views,
        opts.hull_grid,
        opts.hull_half_extent,
        opts.hull_agree,
    );
    if hull.surface.len() < opts.hull_min_voxels {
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
    opts: &RegistrationOptions,
) -> Result<Registration, crate::FitError> {
    let (hull, hull_tree) = target_hull(data, opts)?;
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
            orientation: readable(rot),
            start_pose: start_pose.into(),
            pose: start_pose.into(),
            chamfer_search: search.sqrt(),
            chamfer_refined: refined.sqrt(),
            iou,
            poor_fit: iou < POOR_IOU,
            hypotheses: Vec::new(),
            seconds_search: 0.0,
            seconds_body_fit: 0.0,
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

/// One orientation-search result: a start pose at one axis-aligned rotation.
struct Candidate {
    chamfer: f32,
    rot: Mat3,
    params: BodyParams,
    start: usize,
}

/// Registers `model` to the dataset. `family` names the starting shape (its mean);
/// `starts` are the poses tried (none, or none for this model: the rest pose alone);
/// `up` is the scene's up when known. Each start's best orientations by chamfer (the
/// best upright ones and the best other one) are refined and screened; the one whose
/// silhouettes explain the training masks best wins, and its body is fitted to them.
pub fn register(
    model: &BodyModel,
    data: &TrainData,
    family: Option<&str>,
    starts: &[StartPose],
    up: Option<Vec3>,
    opts: &RegistrationOptions,
    seed: u64,
) -> Result<Registration, crate::FitError> {
    let clock = std::time::Instant::now();
    let (hull, hull_tree) = target_hull(data, opts)?;
    let (hc, hs) = centroid_and_spread(&hull);

    let mut base = BodyParams::zeros(model);
    if let Some(f) = family.and_then(|f| model.family(f)) {
        let nb = f.mean.len().min(model.num_betas());
        base.betas[..nb].copy_from_slice(&f.mean[..nb]);
    }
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
        let mut ranked: Vec<(f32, Mat3)> = axis_rotations()
            .into_iter()
            .map(|r| {
                let placed: Vec<Vec3> = posed.iter().map(|p| hc + s * (r * (*p - bc))).collect();
                (chamfer(&placed, &hull, &hull_tree, None), r)
            })
            .collect();
        ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
        let keep = opts.orientations_per_start.max(1);
        let chosen: Vec<&(f32, Mat3)> = match up {
            Some(up) => {
                let (upright, other): (Vec<_>, Vec<_>) =
                    ranked.iter().partition(|(_, r)| is_upright(*r, up));
                upright
                    .into_iter()
                    .take(keep)
                    .chain(other.into_iter().take(1))
                    .collect()
            }
            None => ranked.iter().take(keep).collect(),
        };
        for &(chamfer, rot) in chosen {
            let (axis, angle) = Quat::from_mat3(&rot).to_axis_angle();
            let mut params = params.clone();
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
    }

    // 3. Refinement and screening of each hypothesis; the best-explaining one is kept.
    let masks = outlines(data, opts.body_fit.size);
    let train = data.train_indices();
    let mut scored: Vec<(Hypothesis, Candidate)> = Vec::new();
    for mut c in candidates {
        let refined = refine(
            model,
            &mut lbs,
            &mut c.params,
            &starts[c.start].pose,
            (&hull, &hull_tree),
            hs,
            opts,
        )?
        .unwrap_or(c.chamfer);
        let mut fitter = BodyFitter::new(model, c.params.clone(), family, hs, &opts.body_fit)?;
        let iou = fitter.screen(&masks, &train)?;
        c.params = fitter.params;
        let upright = up.is_some_and(|up| is_upright(c.rot, up));
        let h = Hypothesis {
            start_pose: starts[c.start].name.clone(),
            orientation: readable(c.rot),
            chamfer_search: c.chamfer.sqrt(),
            chamfer_refined: refined.sqrt(),
            iou,
            upright,
            score: iou + if upright { UPRIGHT_BONUS } else { 0.0 },
            fitted_iou: None,
            pose_change: None,
        };
        scored.push((h, c));
    }
    scored.sort_by(|a, b| b.0.score.total_cmp(&a.0.score));

    // 4. The best hypotheses of different start poses, each fitted to every training
    // outline (screening holds the pose, so a sitting body can tilt into a standing
    // animal's outlines nearly as well as a standing one); the best fit wins.
    let seconds_search = clock.elapsed().as_secs_f32();
    let fine = outlines(data, opts.body_fit.fine_size);
    let mut finalists: Vec<usize> = Vec::new();
    for (i, (h, _)) in scored.iter().enumerate() {
        if finalists.len() < opts.finalists.max(1)
            && finalists
                .iter()
                .all(|&j| scored[j].0.start_pose != h.start_pose)
        {
            finalists.push(i);
        }
    }
    let mut best: Option<(usize, f32, BodyParams)> = None;
    for &i in &finalists {
        let (h, c) = &mut scored[i];
        let mut fitter = BodyFitter::new(model, c.params.clone(), family, hs, &opts.body_fit)?;
        fitter.fit(&masks, &fine, &train, seed)?;
        let iou = fitter.iou(&fine, &train)?;
        h.fitted_iou = Some(iou);
        h.pose_change = Some(pose_change(&fitter.params.pose, &starts[c.start].pose));
        let score = iou + if h.upright { UPRIGHT_BONUS } else { 0.0 };
        if best.as_ref().is_none_or(|b| score > b.1) {
            best = Some((i, score, fitter.params));
        }
    }
    let (winner, _, params) = best.expect("there is always a hypothesis");
    scored.swap(0, winner);
    let hypotheses: Vec<Hypothesis> = scored.iter().map(|(h, _)| h.clone()).collect();
    let (h, c) = &scored[0];
    let verts = Lbs::new().forward(model, &params)?.verts.clone();
    let mut reg = Registration::scored(
        model,
        data,
        &verts,
        params,
        c.rot,
        &h.start_pose,
        (h.chamfer_search.powi(2), h.chamfer_refined.powi(2)),
    );
    reg.pose = starts
        .iter()
        .map(|s| (pose_change(&reg.params.pose, &s.pose), &s.name))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, n)| n.clone())
        .unwrap_or_default();
    reg.hypotheses = hypotheses;
    reg.seconds_search = seconds_search;
    reg.seconds_body_fit = clock.elapsed().as_secs_f32() - seconds_search;
    Ok(reg)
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
    opts: &RegistrationOptions,
) -> Result<Option<f32>, crate::FitError> {
    let lr = opts.refine_lr;
    let mut adam = Adam::new(
        AdamConfig {
            eps: 1e-8,
            ..Default::default()
        },
        &[
            (lr[0], 3),
            (lr[1], 3),
            (lr[2], 1),
            (lr[3], params.betas.len()),
            (lr[4], params.pose.len()),
        ],
    );
    let mut grads = ParamGrads::default();
    let beta0 = params.betas.clone();
    let scale2 = (hull_spread * hull_spread).max(1e-6);
    let mut last = None;
    for _ in 0..opts.refine_iters {
        let posed = to_points(&lbs.forward(model, params)?.verts);
        let mut v = vec![0.0f32; posed.len() * 3];
        last = Some(chamfer(&posed, hull, hull_tree, Some(&mut v)));
        lbs.backward(model, &v, None, &mut grads);
        for (g, (b, b0)) in grads.betas.iter_mut().zip(params.betas.iter().zip(&beta0)) {
            *g += opts.refine_shape_pull * scale2 * 2.0 * (b - b0);
        }
        for (g, (th, th0)) in grads.pose.iter_mut().zip(params.pose.iter().zip(pose0)) {
            *g += opts.refine_pose_pull * scale2 * 2.0 * (th - th0);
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
