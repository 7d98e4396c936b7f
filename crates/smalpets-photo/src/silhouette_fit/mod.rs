//! The body fit to one photo: SMAL's global orientation, position, shape β and pose θ
//! (and, last, small per-vertex offsets) optimised so that the body's silhouette, seen
//! through the guessed photo camera ([`crate::camera`]), matches the foreground mask.
//!
//! - [`hypotheses`]: the starting headings and the placement of each;
//! - [`loss`]: the lean and ground terms;
//! - the differentiable silhouette and its blurred soft-IoU loss are
//!   [`smalpets_fit::silhouette`]'s, which the multi-view body fit of an asset shares.
//!
//! Schedule: a short coarse fit (64 px across the animal's box, global orientation,
//! position and β) from every heading in every starting pose; the best three by IoU get
//! a short refinement at 128 px with θ free (pose prior, or an L2 pull to the rest pose
//! when the model has none) and are ranked again, by IoU and ground contact; the best
//! searches where each leg, the head and the tail point (`parts`: a raised tail is out
//! of gradient descent's reach) and is refined further; then offsets close the last
//! gap between the body's outline and the mask's, held smooth by a Laplacian term —
//! they are what lets the body-topology proxy reach the photo's silhouette where the
//! SMAL shape space cannot (fur, a collar, a cartoon's proportions). Throughout, two
//! terms settle what one view leaves open: the body's up stays near the scene's (no
//! lean), and it stands on the ground, feet level and nothing below them
//! ([`loss::ground_loss`]). Optional 2D keypoints ([`crate::keypoints`]) add a
//! reprojection term on the joints.
//!
//! World space is the photo camera's space (OpenCV axes), so the posed body comes out
//! where the photo saw it; the body's scale stays 1 and its depth absorbs size.

pub mod hypotheses;
pub mod loss;
mod parts;
mod splats;

use glam::Vec3;
use image::{GrayImage, RgbaImage};
use smalpets_core::adam::{Adam, AdamConfig};
use smalpets_core::camera::Camera;
use smalpets_smal::losses::{LaplacianLoss, PosePriorLoss, ShapePriorLoss, offsets_l2};
use smalpets_smal::{BodyModel, BodyParams, Lbs, ParamGrads};

use crate::PhotoError;
use crate::camera::{animal_box, at_resolution, cropped};
use crate::keypoints::Keypoint;
use crate::mask_box::bounding_box;
use loss::{ground_loss, lean_loss};
use smalpets_fit::silhouette::{SoftSilhouette, blur, hard_iou, soft_iou_loss};
use smalpets_rig::avatar::Avatar;

/// Iteration counts and resolutions of the fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FitSchedule {
    /// Longer image side of the coarse (per-heading) phase, pixels.
    pub coarse_size: u32,
    /// Longer image side of the refinement phases.
    pub fine_size: u32,
    pub coarse_iters: usize,
    pub fine_iters: usize,
    pub offset_iters: usize,
    /// Starting headings, degrees (see [`hypotheses::HEADINGS_DEG`]).
    pub headings_deg: Vec<f32>,
    /// Starting poses (see [`hypotheses::START_POSES`]), each tried at every heading.
    pub poses: Vec<String>,
}

impl Default for FitSchedule {
    fn default() -> Self {
        Self {
            coarse_size: 64,
            fine_size: 128,
            coarse_iters: 60,
            fine_iters: 150,
            offset_iters: 80,
            headings_deg: hypotheses::HEADINGS_DEG.to_vec(),
            poses: hypotheses::START_POSES.map(String::from).to_vec(),
        }
    }
}

impl FitSchedule {
    /// The schedule that goes with a fit preset: `fast` shortens every phase, `paper`
    /// lengthens them (the photo fit is seconds either way; the avatar fit dominates).
    pub fn for_preset(preset: smalpets_fit::options::Preset) -> Self {
        use smalpets_fit::options::Preset;
        let (coarse_iters, fine_iters, offset_iters) = match preset {
            Preset::Fast => (30, 100, 60),
            Preset::Default => (60, 150, 80),
            Preset::Paper => (80, 250, 120),
        };
        Self {
            coarse_iters,
            fine_iters,
            offset_iters,
            ..Self::default()
        }
    }
}

/// How one starting heading scored after its coarse fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HypothesisScore {
    pub heading_deg: f32,
    pub pose: String,
    pub iou: f32,
}

/// The fitted body.
#[derive(Debug, Clone)]
pub struct BodyFit {
    pub params: BodyParams,
    /// Posed vertices in camera space, flat `V × 3`.
    pub verts: Vec<f32>,
    /// The heading and pose the winning hypothesis started from.
    pub heading_deg: f32,
    pub start_pose: String,
    /// Silhouette IoU (coverage ≥ ½ against mask ≥ ½) at the fine resolution.
    pub iou: f32,
    pub hypotheses: Vec<HypothesisScore>,
}

/// Weights of the prior terms against 1 − IoU (which is O(0.1) near a fit).
const W_SHAPE: f32 = 2e-3;
const W_POSE_L2: f32 = 2e-2;
const W_POSE_PRIOR: f32 = 1e-3;
/// The root joint duplicates the global orientation: hold it at zero.
const W_ROOT: f32 = 1.0;
const W_KEYPOINTS: f32 = 0.5;
/// Weight of the lean off the scene's up ([`loss::lean_loss`]): 30° of lean costs about
/// as much as 2.7 % of IoU, enough to settle what the outline leaves open, too little to
/// hold a body the outline shows leaning. (At 0.05 the Oxford bodies still leaned 16–28°;
/// at 0.2, 2–16°, with the same IoU to within 0.01.)
const W_LEAN: f32 = 0.2;
/// Weight of the body standing on the ground ([`loss::ground_loss`]; feet off level cost
/// about W·sin² of the feet plane's tilt). Without it the Oxford bodies reared up, front
/// feet 0.2–0.3 body lengths above the hind ones and the tail hanging below both; at 0.3
/// the feet of the seven test photos' bodies are level to within 0.04 and no joint is
/// below them, and every body IoU is within 0.02 of what it was (`--preset fast`).
const W_GROUND: f32 = 0.3;
/// The joints an animal stands, sits and lies on.
const FEET: [&str; 4] = ["LFoot", "RFoot", "LFootBack", "RFootBack"];
const W_OFFSET_LAPLACIAN: f32 = 2000.0;
const W_OFFSET_L2: f32 = 0.02;
/// Margin of the box the fit works in around the mask, as a share of the mask's size per
/// side: room for the blurred outlines and for a start that overshoots the mask. (At 0.25
/// the synthetic case of `tests/synthetic_fit.rs` lands 17.6° off its orientation, at
/// 0.5 within its 12°; on the DAVIS frame, where the dog spans a quarter of the photo,
/// 0.5 lifts the body's IoU from 0.797 to 0.820.)
const FIT_BOX_MARGIN: f32 = 0.5;

/// The mask at a working resolution, with its camera.
struct Target {
    camera: Camera,
    mask: Vec<f32>,
    /// Keypoints in this resolution's pixels.
    keypoints: Vec<Keypoint>,
    /// Pixels by which the body's silhouette is grown before it is compared with the
    /// mask ([`splats`]): 0 for a mask of the body itself.
    rim: f32,
}

impl Target {
    fn new(photo: &Camera, mask: &GrayImage, keypoints: &[Keypoint], long_side: u32) -> Self {
        let camera = at_resolution(photo, long_side);
        let (w, h) = (camera.width(), camera.height());
        let small = image::imageops::resize(mask, w, h, image::imageops::FilterType::Triangle);
        let s = w as f32 / photo.width() as f32;
        Self {
            camera,
            mask: small.pixels().map(|p| p[0] as f32 / 255.0).collect(),
            keypoints: keypoints
                .iter()
                .map(|k| Keypoint {
                    xy: k.xy.map(|c| c * s),
                    ..*k
                })
                .collect(),
            rim: 0.0,
        }
    }

    fn size(&self) -> (usize, usize) {
        (self.camera.width() as usize, self.camera.height() as usize)
    }
}

/// Learning rates of one phase (0 freezes a group).
#[derive(Debug, Clone, Copy)]
struct Rates {
    orient: f32,
    transl: f32,
    betas: f32,
    pose: f32,
    offsets: f32,
}

/// The optimisation state of one body.
struct Fitter<'m> {
    model: &'m BodyModel,
    params: BodyParams,
    lbs: Lbs,
    sil: SoftSilhouette,
    shape_prior: Option<ShapePriorLoss>,
    pose_prior: Option<PosePriorLoss>,
    laplacian: LaplacianLoss,
    grads: ParamGrads,
    /// The starting θ, which the pose term pulls towards.
    pose_target: Vec<f32>,
    /// The foot joints (empty when the model does not name them) and their squared
    /// spread at rest, which normalises the feet-level term.
    feet: Vec<usize>,
    feet_norm: f32,
    verts: Vec<f32>,
    v_verts: Vec<f32>,
    bufs: [Vec<f32>; 5],
    /// The silhouette grown by the target's rim, where each grown pixel came from, and
    /// the gradient sent back there.
    grown: Vec<f32>,
    from: Vec<u32>,
    routed: Vec<f32>,
}

impl<'m> Fitter<'m> {
    fn new(
        model: &'m BodyModel,
        params: BodyParams,
        family: Option<&str>,
    ) -> Result<Self, PhotoError> {
        let shape_prior = match family.and_then(|f| model.family(f)) {
            Some(f) => Some(ShapePriorLoss::new(f, model.num_betas())?),
            None => None,
        };
        let pose_prior = match &model.pose_prior {
            Some(p) => Some(PosePriorLoss::new(p, model.num_joints())?),
            None => None,
        };
        let feet: Vec<usize> = FEET.iter().filter_map(|n| model.joint_index(n)).collect();
        let feet = if feet.len() == FEET.len() {
            feet
        } else {
            Vec::new()
        };
        let rest = Lbs::new().forward(model, &params)?.rest_joints.clone();
        let at = |j: usize| Vec3::from_slice(&rest[3 * j..3 * j + 3]);
        let centre = feet.iter().map(|&j| at(j)).sum::<Vec3>() / feet.len().max(1) as f32;
        let feet_norm = feet
            .iter()
            .map(|&j| (at(j) - centre).length_squared())
            .sum::<f32>()
            .max(1e-6);
        Ok(Self {
            model,
            feet,
            feet_norm,
            pose_target: params.pose.clone(),
            params,
            lbs: Lbs::new(),
            sil: SoftSilhouette::default(),
            shape_prior,
            pose_prior,
            laplacian: LaplacianLoss::new(&model.faces, model.num_verts()),
            grads: ParamGrads::default(),
            verts: Vec::new(),
            v_verts: Vec::new(),
            bufs: Default::default(),
            grown: Vec::new(),
            from: Vec::new(),
            routed: Vec::new(),
        })
    }

    fn adam(&self, r: Rates) -> Adam {
        let p = &self.params;
        Adam::new(
            AdamConfig {
                eps: 1e-8,
                ..Default::default()
            },
            &[
                (r.orient, 3),
                (r.transl, 3),
                (r.betas, p.betas.len()),
                (r.pose, p.pose.len()),
                (r.offsets, 3 * self.model.num_verts()),
            ],
        )
    }

    /// Runs `iters` steps on `target`, blurring from `sigma.0` to `sigma.1` pixels.
    fn run(
        &mut self,
        target: &Target,
        iters: usize,
        sigma: (f32, f32),
        rates: Rates,
    ) -> Result<(), PhotoError> {
        let mut adam = self.adam(rates);
        for it in 0..iters {
            let t = it as f32 / (iters.max(2) - 1) as f32;
            self.step(target, sigma.0 + (sigma.1 - sigma.0) * t, &mut adam, rates)?;
        }
        Ok(())
    }

    fn step(
        &mut self,
        target: &Target,
        sigma: f32,
        adam: &mut Adam,
        rates: Rates,
    ) -> Result<f32, PhotoError> {
        let model = self.model;
        let (w, h) = target.size();
        self.verts.clear();
        self.verts
            .extend_from_slice(&self.lbs.forward(model, &self.params)?.verts);
        let alpha = self.sil.render(&model.faces, &self.verts, &target.camera)?;
        splats::dilate(alpha, (w, h), target.rim, &mut self.grown, &mut self.from);
        let [a, m, g, ga, tmp] = &mut self.bufs;
        blur(&self.grown, w, h, sigma, tmp, a);
        blur(&target.mask, w, h, sigma, tmp, m);
        let loss = soft_iou_loss(a, m, g);
        blur(g, w, h, sigma, tmp, ga);
        self.v_verts.clear();
        self.v_verts.resize(self.verts.len(), 0.0);
        splats::route_back(ga, &self.from, &mut self.routed);
        self.sil.backward(
            &model.faces,
            &self.verts,
            &target.camera,
            &self.routed,
            &mut self.v_verts,
        )?;
        let joints = &self.lbs.posed().joints;
        let mut v_joints = keypoint_grads(joints, target);
        // Only where θ is free: a start pose already stands on its feet, and in the
        // coarse phase the term would only pull the orientation search about (the
        // synthetic case's heading lands 12.9° off with it there, 11.2° without).
        if rates.pose > 0.0 && !self.feet.is_empty() {
            ground_loss(
                joints,
                &self.feet,
                hypotheses::scene_up().to_array(),
                self.feet_norm,
                W_GROUND,
                v_joints.get_or_insert_with(|| vec![0.0; joints.len()]),
            );
        }
        self.lbs
            .backward(model, &self.v_verts, v_joints.as_deref(), &mut self.grads);
        self.add_priors(rates.offsets > 0.0);
        let p = &mut self.params;
        let offsets = p
            .offsets
            .get_or_insert_with(|| vec![0.0; 3 * model.num_verts()]);
        let gr = &self.grads;
        adam.step(
            &mut [
                &mut p.global_orient,
                &mut p.transl,
                &mut p.betas,
                &mut p.pose,
                offsets,
            ],
            &[
                &gr.global_orient,
                &gr.transl,
                &gr.betas,
                &gr.pose,
                &gr.offsets,
            ],
        );
        Ok(loss)
    }

    /// Adds the prior terms' gradients into `self.grads`.
    fn add_priors(&mut self, offsets: bool) {
        let g = &mut self.grads;
        let p = &self.params;
        if let Some(prior) = &self.shape_prior {
            let mut gb = vec![0.0; g.betas.len()];
            prior.eval(&p.betas, Some(&mut gb));
            axpy(W_SHAPE, &gb, &mut g.betas);
        }
        match &self.pose_prior {
            Some(prior) => {
                let mut gp = vec![0.0; g.pose.len()];
                prior.eval(&p.pose, Some(&mut gp));
                axpy(W_POSE_PRIOR, &gp, &mut g.pose);
            }
            None => {
                for ((gi, th), t) in g.pose.iter_mut().zip(&p.pose).zip(&self.pose_target) {
                    *gi += 2.0 * W_POSE_L2 * (th - t);
                }
            }
        }
        for ((gi, th), t) in g.pose[..3].iter_mut().zip(&p.pose).zip(&self.pose_target) {
            *gi += 2.0 * W_ROOT * (th - t);
        }
        let up = hypotheses::scene_up().to_array();
        lean_loss(p.global_orient, up, W_LEAN, &mut g.global_orient);
        if offsets && let Some(d) = &p.offsets {
            let mut gd = vec![0.0; d.len()];
            self.laplacian.eval(d, Some(&mut gd));
            axpy(W_OFFSET_LAPLACIAN, &gd, &mut g.offsets);
            gd.iter_mut().for_each(|x| *x = 0.0);
            offsets_l2(d, Some(&mut gd));
            axpy(W_OFFSET_L2, &gd, &mut g.offsets);
        } else {
            g.offsets.iter_mut().for_each(|x| *x = 0.0);
        }
    }

    /// Hard IoU of the current body against the target.
    fn iou(&mut self, target: &Target) -> Result<f32, PhotoError> {
        let verts = self.lbs.forward(self.model, &self.params)?.verts.clone();
        let alpha = self.sil.render(&self.model.faces, &verts, &target.camera)?;
        splats::dilate(
            alpha,
            target.size(),
            target.rim,
            &mut self.grown,
            &mut self.from,
        );
        Ok(hard_iou(&self.grown, &target.mask))
    }

    /// The ground term of the body [`Fitter::iou`] last posed, as the fit weighs it.
    fn ground_penalty(&self) -> f32 {
        let joints = &self.lbs.posed().joints;
        let mut unused = vec![0.0; joints.len()];
        let up = hypotheses::scene_up().to_array();
        ground_loss(
            joints,
            &self.feet,
            up,
            self.feet_norm,
            W_GROUND,
            &mut unused,
        )
    }
}

fn axpy(a: f32, x: &[f32], y: &mut [f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// ∂/∂(posed joints) of the keypoint term W·mean ‖π(J_k) − x_k‖² / diag², or None
/// without keypoints.
fn keypoint_grads(joints: &[f32], target: &Target) -> Option<Vec<f32>> {
    if target.keypoints.is_empty() {
        return None;
    }
    let k = &target.camera.intrinsics;
    let diag2 = (k.width * k.width + k.height * k.height) as f32;
    let scale = W_KEYPOINTS / (target.keypoints.len() as f32 * diag2);
    let mut g = vec![0.0; joints.len()];
    for kp in &target.keypoints {
        let j = kp.joint;
        let p = Vec3::from_slice(&joints[3 * j..3 * j + 3]);
        if p.z < 1e-3 {
            continue;
        }
        let (u, v) = (k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy);
        let (du, dv) = (2.0 * scale * (u - kp.xy[0]), 2.0 * scale * (v - kp.xy[1]));
        g[3 * j] += du * k.fx / p.z;
        g[3 * j + 1] += dv * k.fy / p.z;
        g[3 * j + 2] -= (du * k.fx * p.x + dv * k.fy * p.y) / (p.z * p.z);
    }
    Some(g)
}

/// Fits `model` to `mask` (the photo's foreground, photo-sized) seen by `photo`.
/// `family` names the shape prior and the starting β (its mean).
pub fn fit_body(
    model: &BodyModel,
    photo: &Camera,
    mask: &GrayImage,
    family: Option<&str>,
    keypoints: &[Keypoint],
    schedule: &FitSchedule,
) -> Result<BodyFit, PhotoError> {
    let mut body = BodyParams::zeros(model);
    if let Some(f) = family.and_then(|f| model.family(f)) {
        let n = f.mean.len().min(body.betas.len());
        body.betas[..n].copy_from_slice(&f.mean[..n]);
    }
    let start = Start {
        poses: postures(model, schedule),
        body,
        family,
        shape: true,
        avatar: None,
    };
    search(model, photo, mask, keypoints, schedule, start)
}

/// Fits the pose of an avatar's body (its β, scale and offsets kept) to `mask` seen by
/// `photo`: `repose --target`. The avatar's own pose is one more start beside the
/// schedule's postures, so a target close to it is found from it. The mask is the
/// outline of the avatar's Gaussians, not of its body, and they reach past the body by
/// a rim (fur, splats' footprints): the body is fitted to the mask eroded by that rim
/// (`splats.rs`), so that the Gaussians, not the body, meet the outline; and the
/// starts are told apart by the Gaussians' colours against `colours` (the target
/// photo, of the mask's size) as well as by the outline.
pub fn fit_pose(
    model: &BodyModel,
    photo: &Camera,
    mask: &GrayImage,
    colours: &RgbaImage,
    avatar: &Avatar,
    schedule: &FitSchedule,
) -> Result<BodyFit, PhotoError> {
    let mut poses = vec![(OWN_POSE.to_string(), avatar.params.pose.clone())];
    // A posture the avatar already holds would only repeat its own start.
    poses.extend(
        postures(model, schedule)
            .into_iter()
            .filter(|(_, p)| p != &avatar.params.pose),
    );
    let start = Start {
        poses,
        body: avatar.params.clone(),
        family: None,
        shape: false,
        avatar: Some((avatar, colours)),
    };
    search(model, photo, mask, &[], schedule, start)
}

/// The learning rates of the refinement at the fine resolution (`depth`: the body's
/// distance, which scales its translation's steps).
fn fine_rates(depth: f32, betas: f32) -> Rates {
    Rates {
        orient: 0.01,
        transl: 0.004 * depth,
        betas,
        pose: 0.02,
        offsets: 0.0,
    }
}

/// How many of the best coarse starts are refined a little and ranked again (a pose
/// fit's after searching their parts, [`parts`]): the coarse fit moves no joint, so a
/// start's rank before says little about which heading explains a raised leg or a
/// turned head. (A photo's best start then searches its parts: on the 23 human masks of
/// the photo and DAVIS tests, the body IoU went from 0.931 to 0.939, the trotting DAVIS
/// dog's last frame from 0.81 to 0.87.)
const PART_SEARCHES: usize = 3;
/// Steps of the short refinement each of the best starts gets before they are ranked:
/// straight after a part search, an orientation a little off still hides which start
/// explains the outline.
const RANK_ITERS: usize = 60;
/// Weight of the colour error against the outline's IoU in ranking a pose fit's starts.
const W_COLOUR: f32 = 0.5;

/// The name [`fit_pose`] gives the start from the body's own pose.
pub const OWN_POSE: &str = "own";

/// The schedule's starting postures on `model`, by name.
fn postures(model: &BodyModel, schedule: &FitSchedule) -> Vec<(String, Vec<f32>)> {
    schedule
        .poses
        .iter()
        .filter_map(|n| smalpets_rig::motion::start_pose(model, n).map(|p| (n.clone(), p)))
        .collect()
}

/// Where a fit starts and what it may change.
struct Start<'a> {
    /// β, scale and offsets (its orientation and translation are replaced).
    body: BodyParams,
    /// Named starting poses θ, each tried at every heading.
    poses: Vec<(String, Vec<f32>)>,
    family: Option<&'a str>,
    /// Whether β is fitted and the per-vertex offsets closing the last gap are added;
    /// without, only the orientation, translation and pose move.
    shape: bool,
    /// The avatar whose Gaussians drew the mask, when they did, and the target photo.
    avatar: Option<(&'a Avatar, &'a RgbaImage)>,
}

/// Every heading from every starting pose, a coarse fit each; the best refined.
fn search(
    model: &BodyModel,
    photo: &Camera,
    mask: &GrayImage,
    keypoints: &[Keypoint],
    schedule: &FitSchedule,
    start: Start,
) -> Result<BodyFit, PhotoError> {
    let ((x0, y0, bw, bh), coarse, mut fine) = boxed_targets(photo, mask, keypoints, schedule);
    let (w, _) = coarse.size();
    let bbox = bounding_box(coarse.mask.iter().map(|&m| m >= 0.5), w)
        .map(|(x0, y0, x1, y1)| (x0 as f32, y0 as f32, x1 as f32, y1 as f32))
        .unwrap_or((0.0, 0.0, w as f32, w as f32));
    let family = start.family;
    let shape_rate = |r: f32| if start.shape { r } else { 0.0 };

    let mut ranked: Vec<(HypothesisScore, BodyParams)> = Vec::new();
    let mut scores = Vec::new();
    for (pose_name, pose) in &start.poses {
        let posed = BodyParams {
            pose: pose.clone(),
            global_orient: [0.0; 3],
            transl: [0.0; 3],
            ..start.body.clone()
        };
        let rest = Lbs::new().forward(model, &posed)?.verts.clone();
        for &heading in &schedule.headings_deg {
            let rot = hypotheses::orientation(heading);
            let transl = hypotheses::placement(&rest, rot, &coarse.camera, bbox);
            let params = BodyParams {
                global_orient: hypotheses::axis_angle(rot),
                transl: transl.to_array(),
                ..posed.clone()
            };
            let depth = transl.z.abs().max(1e-3);
            let mut f = Fitter::new(model, params, family)?;
            let rates = Rates {
                orient: 0.02,
                transl: 0.008 * depth,
                betas: shape_rate(0.05),
                pose: 0.0,
                offsets: 0.0,
            };
            f.run(&coarse, schedule.coarse_iters, (2.0, 0.7), rates)?;
            let score = HypothesisScore {
                heading_deg: heading,
                pose: pose_name.clone(),
                iou: f.iou(&coarse)?,
            };
            scores.push(score.clone());
            ranked.push((score, f.params));
        }
    }
    ranked.sort_by(|a, b| b.0.iou.total_cmp(&a.0.iou));
    // The best few starts get a short refinement at the fine size and are ranked again:
    // an avatar's picture after each has searched its parts, by outline and colour; a
    // photo by outline and ground contact, and then its best start searches its parts.
    let colours = match start.avatar {
        Some((avatar, colours)) => {
            if let Some((_, params)) = ranked.first() {
                fine.rim = splats::rim_px(model, avatar, params, &fine.camera)?;
            }
            let (fw, fh) = (fine.camera.width(), fine.camera.height());
            let boxed = image::imageops::crop_imm(colours, x0, y0, bw, bh).to_image();
            let small =
                image::imageops::resize(&boxed, fw, fh, image::imageops::FilterType::Triangle);
            Some((avatar, small))
        }
        None => None,
    };
    // A short refinement of a start at the fine size, and its rank there.
    let ranked_fit = |params: BodyParams| -> Result<(f32, BodyParams), PhotoError> {
        let depth = params.transl[2].abs().max(1e-3);
        let mut f = Fitter::new(model, params, family)?;
        f.run(
            &fine,
            RANK_ITERS,
            (1.0, 0.5),
            fine_rates(depth, shape_rate(0.04)),
        )?;
        let iou = f.iou(&fine)?;
        let rank = match &colours {
            Some((avatar, small)) => {
                iou - W_COLOUR
                    * splats::colour_error(
                        model,
                        avatar,
                        &f.params,
                        &fine.camera,
                        small,
                        &fine.mask,
                    )?
            }
            None => iou - f.ground_penalty(),
        };
        Ok((rank, f.params))
    };
    let search = |params: &mut BodyParams| {
        parts::search_parts(model, params, &fine.camera, &fine.mask, fine.rim)
    };
    ranked.truncate(PART_SEARCHES);
    let mut candidates = Vec::with_capacity(ranked.len() + 1);
    for (score, mut params) in ranked {
        if colours.is_some() {
            search(&mut params)?;
        }
        let (rank, params) = ranked_fit(params)?;
        let score = HypothesisScore { iou: rank, ..score };
        candidates.push((score, params));
    }
    candidates.sort_by(|a, b| b.0.iou.total_cmp(&a.0.iou));
    if colours.is_none()
        && let Some((best, aligned)) = candidates.first()
    {
        // Refined first, so that the search does not bend a leg to make up for an
        // orientation a little off; and after the ranking, so that it does not pick the
        // start: a sitting start whose legs it unfolds mimics a standing one (the
        // synthetic case of `tests/synthetic_fit.rs` then lands 23° off its heading).
        let mut searched = aligned.clone();
        if search(&mut searched)? > 0 {
            let (rank, searched) = ranked_fit(searched)?;
            if rank > best.iou {
                let score = HypothesisScore {
                    iou: rank,
                    ..best.clone()
                };
                candidates.insert(0, (score, searched));
            }
        }
    }
    let (winner, params) = candidates
        .into_iter()
        .next()
        .ok_or(PhotoError::NoHypothesis)?;
    let (params, verts, iou) = refined(model, params, family, &fine, schedule, start.shape)?;
    Ok(BodyFit {
        params,
        verts,
        heading_deg: winner.heading_deg,
        start_pose: winner.pose,
        iou,
        hypotheses: scores,
    })
}

/// Fits the pose of an avatar's body to `mask` seen by `photo` from `from`, the fit of
/// the frame before (`smalpets track`): no search, only the refinement of [`fit_pose`],
/// held near `from`'s pose, so that a video's frames follow one another.
pub fn follow_pose(
    model: &BodyModel,
    photo: &Camera,
    mask: &GrayImage,
    avatar: &Avatar,
    from: &BodyParams,
    schedule: &FitSchedule,
) -> Result<BodyFit, PhotoError> {
    let (_, _, mut fine) = boxed_targets(photo, mask, &[], schedule);
    fine.rim = splats::rim_px(model, avatar, from, &fine.camera)?;
    let (params, verts, iou) = refined(model, from.clone(), None, &fine, schedule, false)?;
    Ok(BodyFit {
        params,
        verts,
        heading_deg: 0.0,
        start_pose: FOLLOWED.into(),
        iou,
        hypotheses: Vec::new(),
    })
}

/// The start [`follow_pose`] names: the frame before.
pub const FOLLOWED: &str = "previous frame";

/// The coarse and fine targets of a fit in the animal's box of `mask`, and the box. Fit in
/// the animal's box, not the whole photo: a small animal in a wide frame would be a few
/// pixels at the working resolutions. The box camera keeps the photo's pose, so the body
/// comes out in the photo's camera space all the same.
fn boxed_targets(
    photo: &Camera,
    mask: &GrayImage,
    keypoints: &[Keypoint],
    schedule: &FitSchedule,
) -> ((u32, u32, u32, u32), Target, Target) {
    let bx @ (x0, y0, bw, bh) = animal_box(mask, FIT_BOX_MARGIN);
    let boxed = cropped(photo, bx, (bw, bh));
    let boxed_mask = image::imageops::crop_imm(mask, x0, y0, bw, bh).to_image();
    let boxed_keypoints: Vec<Keypoint> = keypoints
        .iter()
        .map(|k| Keypoint {
            xy: [k.xy[0] - x0 as f32, k.xy[1] - y0 as f32],
            ..*k
        })
        .collect();
    let coarse = Target::new(&boxed, &boxed_mask, &boxed_keypoints, schedule.coarse_size);
    let fine = Target::new(&boxed, &boxed_mask, &boxed_keypoints, schedule.fine_size);
    (bx, coarse, fine)
}

/// The refinement of a start on the fine target: θ free, then (with `shape`) per-vertex
/// offsets closing the last gap; the body, its posed vertices and its IoU there.
fn refined(
    model: &BodyModel,
    params: BodyParams,
    family: Option<&str>,
    fine: &Target,
    schedule: &FitSchedule,
    shape: bool,
) -> Result<(BodyParams, Vec<f32>, f32), PhotoError> {
    let shape_rate = |r: f32| if shape { r } else { 0.0 };
    let depth = params.transl[2].abs().max(1e-3);
    let mut f = Fitter::new(model, params, family)?;
    f.run(
        fine,
        schedule.fine_iters,
        (1.0, 0.3),
        fine_rates(depth, shape_rate(0.04)),
    )?;
    let offset_rates = Rates {
        orient: 0.002,
        transl: 0.001 * depth,
        betas: 0.0,
        pose: 0.005,
        offsets: shape_rate(1e-3),
    };
    f.run(fine, schedule.offset_iters, (0.7, 0.3), offset_rates)?;
    let iou = f.iou(fine)?;
    let verts = f.lbs.forward(model, &f.params)?.verts.clone();
    Ok((f.params, verts, iou))
}
