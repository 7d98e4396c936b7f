//! The body fit to an asset's outlines, between registration and Stage I: the body's
//! silhouette in every training view is pulled onto the view's mask, so that legs sit
//! inside legs and the tail inside the tail before any Gaussian is placed.
//!
//! Stage I can move the body too, but its pull is photometric and weak (a few hundred
//! iterations at a small pose rate), so it keeps what registration gave it; the paper's
//! Stage I starts from a body that already fits. This fit is the same blurred soft-IoU
//! silhouette loss as the photo fit ([`crate::silhouette`]), averaged over several views
//! per step at a small working size, in three phases: the limbs first (θ with the
//! global transform, the shape held), then the shape (β) with them, then per-vertex
//! offsets d held smooth by a Laplacian and small by ‖d‖² (paper §3). Between the
//! shape and the offsets, a discrete search swings each leg into the outline it
//! explains best ([`BodyFitter::swing_legs`]), which no gradient does for a leg that
//! misses its outline altogether. θ is pulled to
//! the start pose it came from and the root joint held at it, which keeps a leg a leg.
//!
//! Every phase ends at a blur of 0.3 px: the rendered coverage inside a body is about
//! 0.9, not 1, and under a wider blur the soft IoU buys the missing tenth by growing
//! the body past its outline (measured on the built-in body against its own renders:
//! ending the shape phase at σ = 1 px grew it 9 % and lost 0.04 IoU; at 0.3 px, 2 %).
//!
//! [`BodyFitter::screen`] is the short version registration runs on each start hypothesis (global
//! transform and β only, the start pose held) to score it by how much of every outline
//! it explains.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use smalpets_core::adam::{Adam, AdamConfig};
use smalpets_core::camera::Camera;
use smalpets_core::rng::{Rng, seeded};
use smalpets_smal::losses::{LaplacianLoss, ShapePriorLoss, offsets_l2};
use smalpets_smal::{BodyModel, BodyParams, Lbs, ParamGrads};

use crate::body::axpy;
use crate::data::TrainData;
use crate::silhouette::{SoftSilhouette, blur, coverage, hard_iou, soft_iou_loss};

/// Iterations, sizes and rates of the body fit (in `FitOptions::body_fit`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyFitOptions {
    /// Longer side of the masks that screening and the limbs phase work on, pixels.
    pub size: u32,
    /// Longer side of the masks of the shape and offset phases (at most the training
    /// size): a tail or an ear a pixel wide at `size` has too little coverage there to
    /// be seen leaving its outline.
    pub fine_size: u32,
    /// Training views rendered per step (drawn at random).
    pub views_per_step: usize,
    /// Iterations of each registration hypothesis's screening.
    pub screen_iters: usize,
    /// Views every screening step renders (spread evenly over the training views).
    pub screen_views: usize,
    /// Iterations with θ and the global transform free (β held).
    pub pose_iters: usize,
    /// Iterations with β free as well.
    pub shape_iters: usize,
    /// Iterations with the per-vertex offsets free as well. Offsets that thin a leg to
    /// its outline shrink the faces where it meets the body, and the deepest library
    /// poses then stretch the Gaussians there more: on the demo dog at `fast`,
    /// give_paw's worst stretch went from 2.6 to 4.0 (over the guard's 3.5) with 40
    /// offset iterations, for a registration IoU of 0.93 against 0.90; so `fast` (the
    /// demo's preset) has none. At `default` on the SPAR3D husky and horse, the tabby
    /// and the Fox the worst stretch of every motion stayed ≤ 2.1 with 100.
    pub offset_iters: usize,
    /// Weight of ‖θ − θ_start‖² (the root joint's weight is 1).
    pub pose_pull: f32,
    /// Weight of ‖β − β_start‖² (beside the family prior, when the model has one).
    pub shape_pull: f32,
    /// Weights of the Laplacian of d and of ‖d‖².
    pub offset_laplacian: f32,
    pub offset_l2: f32,
}

impl Default for BodyFitOptions {
    fn default() -> Self {
        Self {
            size: 64,
            fine_size: 128,
            views_per_step: 4,
            screen_iters: 30,
            screen_views: 8,
            pose_iters: 150,
            shape_iters: 100,
            offset_iters: 100,
            pose_pull: 0.02,
            shape_pull: 2e-3,
            offset_laplacian: 2000.0,
            offset_l2: 0.02,
        }
    }
}

/// One view's mask at the working size, with its camera.
pub struct Outline {
    pub camera: Camera,
    pub mask: Vec<f32>,
}

/// Every view's mask at `size` pixels (longer side), in the views' order.
pub fn outlines(data: &TrainData, size: u32) -> Vec<Outline> {
    data.views
        .iter()
        .map(|v| {
            let (w, h) = (v.camera.width(), v.camera.height());
            let (nw, nh) = smalpets_core::camera::scaled_to_long_side(w, h, size.min(w.max(h)));
            let mut camera = v.camera;
            camera.intrinsics = v.camera.intrinsics.resized(nw, nh);
            let mask = if (nw, nh) == (w, h) {
                v.alpha.clone()
            } else {
                let img = image::GrayImage::from_fn(w, h, |x, y| {
                    image::Luma([(v.alpha[(y * w + x) as usize] * 255.0).round() as u8])
                });
                image::imageops::resize(&img, nw, nh, image::imageops::FilterType::Triangle)
                    .pixels()
                    .map(|p| p[0] as f32 / 255.0)
                    .collect()
            };
            Outline { camera, mask }
        })
        .collect()
}

/// The silhouette term on a mesh in one view, 1 − soft IoU of the blurred coverage
/// against the blurred mask, with its reusable buffers.
#[derive(Default)]
pub struct SilhouetteTerm {
    sil: SoftSilhouette,
    bufs: [Vec<f32>; 5],
}

impl SilhouetteTerm {
    /// Adds `weight` × ∂L/∂verts into `v_verts` and returns L, blurring by `sigma` pixels.
    pub fn add(
        &mut self,
        faces: &[[u32; 3]],
        verts: &[f32],
        outline: &Outline,
        sigma: f32,
        weight: f32,
        v_verts: &mut [f32],
    ) -> Result<f32, crate::FitError> {
        let o = outline;
        let (w, h) = (o.camera.width() as usize, o.camera.height() as usize);
        let alpha = self.sil.render(faces, verts, &o.camera)?;
        let [a, m, g, ga, tmp] = &mut self.bufs;
        blur(alpha, w, h, sigma, tmp, a);
        blur(&o.mask, w, h, sigma, tmp, m);
        let loss = soft_iou_loss(a, m, g);
        g.iter_mut().for_each(|x| *x *= weight);
        blur(g, w, h, sigma, tmp, ga);
        self.sil.backward(faces, verts, &o.camera, ga, v_verts)?;
        Ok(loss)
    }

    /// Hard IoU (coverage ≥ ½ against mask ≥ ½) of the mesh in one view.
    pub fn iou(
        &mut self,
        faces: &[[u32; 3]],
        verts: &[f32],
        outline: &Outline,
    ) -> Result<f32, crate::FitError> {
        let alpha = self.sil.render(faces, verts, &outline.camera)?;
        Ok(hard_iou(alpha, &outline.mask))
    }
}

/// The body's own silhouette term in Stage I: the Gaussians' photometric pull on the
/// body is free to drag it off the outlines the body fit put it on (their opacities
/// can hide a limb that no longer covers its mask), so each step also pulls the mesh's
/// silhouette onto the step's view's mask.
pub struct OutlineTerm {
    outlines: Vec<Outline>,
    term: SilhouetteTerm,
}

/// Blur of the Stage I silhouette term, pixels at the fine size: the body fit's last σ,
/// so the term holds what it reached.
const KEEP_SIGMA: f32 = 0.3;

impl OutlineTerm {
    pub fn new(data: &TrainData, size: u32) -> Self {
        Self {
            outlines: outlines(data, size),
            term: SilhouetteTerm::default(),
        }
    }

    /// Adds `weight` × the term's gradient for view `view` into `v_verts`; returns it.
    pub fn add(
        &mut self,
        faces: &[[u32; 3]],
        verts: &[f32],
        view: usize,
        weight: f32,
        v_verts: &mut [f32],
    ) -> Result<f32, crate::FitError> {
        self.term.add(
            faces,
            verts,
            &self.outlines[view],
            KEEP_SIGMA,
            weight,
            v_verts,
        )
    }
}

/// Adam rates of one phase (0 freezes a group). Translation and scale rates are
/// fractions of the asset's size and of the body's scale.
#[derive(Debug, Clone, Copy)]
struct Rates {
    orient: f32,
    transl: f32,
    scale: f32,
    betas: f32,
    pose: f32,
    offsets: f32,
}

/// The optimisation state of one body against a set of outlines.
pub struct BodyFitter<'m> {
    model: &'m BodyModel,
    pub params: BodyParams,
    opts: BodyFitOptions,
    /// The asset's size (RMS radius of its hull), which scales the translation rate.
    size: f32,
    lbs: Lbs,
    /// One silhouette term and vertex gradient per view of a step: the views of a step
    /// render in parallel (at these sizes one render keeps only part of the cores busy).
    terms: Vec<(SilhouetteTerm, Vec<f32>)>,
    shape_prior: Option<ShapePriorLoss>,
    laplacian: LaplacianLoss,
    grads: ParamGrads,
    pose_target: Vec<f32>,
    /// The pose the fitter started from, which the leg search also swings from.
    start_pose: Vec<f32>,
    betas_target: Vec<f32>,
    verts: Vec<f32>,
    v_verts: Vec<f32>,
}

impl<'m> BodyFitter<'m> {
    /// Starts from `params`, whose pose and shape the pulls hold it near.
    pub fn new(
        model: &'m BodyModel,
        mut params: BodyParams,
        family: Option<&str>,
        size: f32,
        opts: &BodyFitOptions,
    ) -> Result<Self, crate::FitError> {
        params.betas.resize(model.num_betas(), 0.0);
        params
            .offsets
            .get_or_insert_with(|| vec![0.0; 3 * model.num_verts()]);
        let shape_prior = match family.and_then(|f| model.family(f)) {
            Some(f) => Some(ShapePriorLoss::new(f, model.num_betas())?),
            None => None,
        };
        Ok(Self {
            model,
            pose_target: params.pose.clone(),
            start_pose: params.pose.clone(),
            betas_target: params.betas.clone(),
            params,
            opts: opts.clone(),
            size: size.max(1e-6),
            lbs: Lbs::new(),
            terms: Vec::new(),
            shape_prior,
            laplacian: LaplacianLoss::new(&model.faces, model.num_verts()),
            grads: ParamGrads::default(),
            verts: Vec::new(),
            v_verts: Vec::new(),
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
                (r.transl * self.size, 3),
                (r.scale * p.scale.abs().max(1e-3), 1),
                (r.betas, p.betas.len()),
                (r.pose, p.pose.len()),
                (r.offsets, 3 * self.model.num_verts()),
            ],
        )
    }

    /// `iters` steps, each on the outlines `pick(iteration)` chooses, blurring from
    /// `sigma.0` to `sigma.1` pixels.
    fn run(
        &mut self,
        outlines: &[Outline],
        iters: usize,
        sigma: (f32, f32),
        rates: Rates,
        mut pick: impl FnMut(usize) -> Vec<usize>,
    ) -> Result<(), crate::FitError> {
        let mut adam = self.adam(rates);
        for it in 0..iters {
            let t = it as f32 / (iters.max(2) - 1) as f32;
            let views: Vec<&Outline> = pick(it).into_iter().map(|i| &outlines[i]).collect();
            self.step(&views, sigma.0 + (sigma.1 - sigma.0) * t, &mut adam, rates)?;
        }
        Ok(())
    }

    fn step(
        &mut self,
        views: &[&Outline],
        sigma: f32,
        adam: &mut Adam,
        rates: Rates,
    ) -> Result<f32, crate::FitError> {
        let model = self.model;
        self.verts.clear();
        self.verts
            .extend_from_slice(&self.lbs.forward(model, &self.params)?.verts);
        self.v_verts.clear();
        self.v_verts.resize(self.verts.len(), 0.0);
        let share = 1.0 / views.len().max(1) as f32;
        if self.terms.len() < views.len() {
            self.terms.resize_with(views.len(), Default::default);
        }
        let verts = &self.verts;
        let losses: Vec<Result<f32, crate::FitError>> = self.terms[..views.len()]
            .par_iter_mut()
            .zip(views)
            .map(|((term, v), o)| {
                v.clear();
                v.resize(verts.len(), 0.0);
                term.add(&model.faces, verts, o, sigma, share, v)
            })
            .collect();
        let mut loss = 0.0;
        for (l, (_, v)) in losses.into_iter().zip(&self.terms) {
            loss += share * l?;
            axpy(1.0, v, &mut self.v_verts);
        }
        self.lbs
            .backward(model, &self.v_verts, None, &mut self.grads);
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
                std::slice::from_mut(&mut p.scale),
                &mut p.betas,
                &mut p.pose,
                offsets,
            ],
            &[
                &gr.global_orient,
                &gr.transl,
                std::slice::from_ref(&gr.scale),
                &gr.betas,
                &gr.pose,
                &gr.offsets,
            ],
        );
        p.scale = p.scale.max(1e-3);
        Ok(loss)
    }

    /// Adds the pulls and the offsets' regularisers into `self.grads`.
    fn add_priors(&mut self, offsets: bool) {
        let (g, p, o) = (&mut self.grads, &self.params, &self.opts);
        for ((gi, b), t) in g.betas.iter_mut().zip(&p.betas).zip(&self.betas_target) {
            *gi += 2.0 * o.shape_pull * (b - t);
        }
        if let Some(prior) = &self.shape_prior {
            let mut gb = vec![0.0; g.betas.len()];
            prior.eval(&p.betas, Some(&mut gb));
            axpy(o.shape_pull, &gb, &mut g.betas);
        }
        for (j, ((gi, th), t)) in g
            .pose
            .iter_mut()
            .zip(&p.pose)
            .zip(&self.pose_target)
            .enumerate()
        {
            let w = if j < 3 { 1.0 } else { o.pose_pull };
            *gi += 2.0 * w * (th - t);
        }
        match (&p.offsets, offsets) {
            (Some(d), true) => {
                let mut gd = vec![0.0; d.len()];
                self.laplacian.eval(d, Some(&mut gd));
                axpy(o.offset_laplacian, &gd, &mut g.offsets);
                gd.iter_mut().for_each(|x| *x = 0.0);
                offsets_l2(d, Some(&mut gd));
                axpy(o.offset_l2, &gd, &mut g.offsets);
            }
            _ => g.offsets.iter_mut().for_each(|x| *x = 0.0),
        }
    }

    /// Mean hard IoU (coverage ≥ ½ against mask ≥ ½) over `views` of `outlines`.
    pub fn iou(&mut self, outlines: &[Outline], views: &[usize]) -> Result<f32, crate::FitError> {
        let verts = self.lbs.forward(self.model, &self.params)?.verts.clone();
        let mut total = 0.0;
        if self.terms.is_empty() {
            self.terms.push(Default::default());
        }
        for &i in views {
            total += self.terms[0]
                .0
                .iou(&self.model.faces, &verts, &outlines[i])?;
        }
        Ok(total / views.len().max(1) as f32)
    }

    /// Mean IoU over `views` of the body's hard triangle coverage against the masks
    /// (≥ ½), the views in parallel.
    fn coverage_iou(
        &mut self,
        outlines: &[Outline],
        views: &[usize],
    ) -> Result<f32, crate::FitError> {
        let verts = &self.lbs.forward(self.model, &self.params)?.verts;
        let faces = &self.model.faces;
        let total: f32 = views
            .par_iter()
            .map_init(Vec::new, |buf, &i| {
                coverage(faces, verts, &outlines[i].camera, buf);
                hard_iou(buf, &outlines[i].mask)
            })
            .sum();
        Ok(total / views.len().max(1) as f32)
    }

    /// A discrete search over each leg's swing (rotation of its shoulder or hip about
    /// the body's lateral axis, up to a radian either way) and fold (of its elbow or
    /// knee), from where the leg is, from where it started and from straight (the whole
    /// leg reset to the start pose or to the rest pose, so a leg the gradient or the
    /// start pose has tucked away can come out straight), scored by the mean hard IoU
    /// over `views` of `outlines`; a leg moves only when a swing explains more of the
    /// outlines by [`SWING_GAIN`]. Gradient descent on the silhouette cannot do this: a
    /// body leg away from its asset leg (straight down where a walking animal's leg is
    /// swung forward) has no gradient towards an outline it does not touch. The SPAR3D
    /// horse's far front leg reaches forward about 50° to the ground: with swings of
    /// at most 0.6 rad it stayed under the chest (held-out body IoU 0.833); straight
    /// and swung up to 1 rad it covers its outline's upper half and the fit takes it
    /// from there (0.860). The found pose becomes the pose the fit is held near.
    /// Returns how many leg moves were kept.
    pub fn swing_legs(
        &mut self,
        outlines: &[Outline],
        views: &[usize],
    ) -> Result<usize, crate::FitError> {
        let chains: Vec<[usize; 4]> = smalpets_smal::LEGS
            .iter()
            .filter_map(|leg| {
                let j = |k: usize| self.model.joint_index(leg.joints[k]);
                Some([j(0)?, j(1)?, j(2)?, j(3)?])
            })
            .collect();
        let tries: Vec<(LegFrom, f32, f32)> = [LegFrom::Current, LegFrom::Start, LegFrom::Rest]
            .into_iter()
            .flat_map(|from| {
                SWINGS
                    .into_iter()
                    .flat_map(move |s| FOLDS.into_iter().map(move |f| (from, s, f)))
            })
            .filter(|&(from, s, f)| from != LegFrom::Current || (s, f) != (0.0, 0.0))
            .collect();
        let mut best = self.coverage_iou(outlines, views)?;
        let mut moved = 0;
        for _ in 0..SWING_ROUNDS {
            for chain in &chains {
                let start = self.params.pose.clone();
                // A search origin that puts the leg where an earlier one did repeats
                // its tries, none of which can then clear the gain again.
                let leg = |pose: &[f32]| -> Vec<f32> {
                    chain
                        .iter()
                        .flat_map(|&j| pose[3 * j..3 * j + 3].to_vec())
                        .collect()
                };
                let (now, started) = (leg(&start), leg(&self.start_pose));
                let straight = vec![0.0; now.len()];
                let repeats = |from: LegFrom| match from {
                    LegFrom::Current => false,
                    LegFrom::Start => started == now,
                    LegFrom::Rest => straight == now || straight == started,
                };
                let mut found = None;
                for &(from, swing, fold) in &tries {
                    if repeats(from) {
                        continue;
                    }
                    self.params.pose.clone_from(&start);
                    for &j in chain {
                        let r = &mut self.params.pose[3 * j..3 * j + 3];
                        match from {
                            LegFrom::Current => {}
                            LegFrom::Start => r.copy_from_slice(&self.start_pose[3 * j..3 * j + 3]),
                            LegFrom::Rest => r.fill(0.0),
                        }
                    }
                    turn_about_lateral(&mut self.params.pose, chain[0], swing);
                    turn_about_lateral(&mut self.params.pose, chain[1], fold);
                    let iou = self.coverage_iou(outlines, views)?;
                    if iou > best + SWING_GAIN {
                        best = iou;
                        found = Some(self.params.pose.clone());
                    }
                }
                self.params.pose = match found {
                    Some(pose) => {
                        moved += 1;
                        pose
                    }
                    None => start,
                };
            }
        }
        self.pose_target.clone_from(&self.params.pose);
        Ok(moved)
    }

    /// Registration's screening of a start: global transform and β only, on
    /// `screen_views` evenly spread views of `train`; returns the mean IoU over those.
    pub fn screen(
        &mut self,
        outlines: &[Outline],
        train: &[usize],
    ) -> Result<f32, crate::FitError> {
        let views: Vec<usize> = spread(train.len(), self.opts.screen_views)
            .into_iter()
            .map(|i| train[i])
            .collect();
        let rates = Rates {
            orient: 0.02,
            transl: 0.01,
            scale: 0.01,
            betas: 0.03,
            pose: 0.0,
            offsets: 0.0,
        };
        let iters = self.opts.screen_iters;
        let picked = views.clone();
        self.run(outlines, iters, (2.0, 1.0), rates, |_| picked.clone())?;
        self.iou(outlines, &views)
    }

    /// The full fit (limbs on `coarse`, then shape, then offsets on `fine`) on random
    /// views of `train` per step.
    pub fn fit(
        &mut self,
        coarse: &[Outline],
        fine: &[Outline],
        train: &[usize],
        seed: u64,
    ) -> Result<(), crate::FitError> {
        let o = self.opts.clone();
        let n = train.len();
        let k = o.views_per_step.clamp(1, n.max(1));
        let mut rng = seeded(seed ^ 0xB0D1);
        let mut pick = move |_| {
            (0..k)
                .map(|_| train[rng.random_range(0..n)])
                .collect::<Vec<_>>()
        };
        let limbs = Rates {
            orient: 0.01,
            transl: 0.004,
            scale: 0.004,
            betas: 0.0,
            pose: 0.02,
            offsets: 0.0,
        };
        // The legs are searched once the limbs and shape fit (a leg finds its outline
        // only on a body in place with the right proportions: searched on a misplaced
        // start, a leg swings to cover an outline that the body's move would); a leg
        // that moved gets the shape phase again.
        let all: Vec<usize> = spread(n, SWING_VIEWS)
            .into_iter()
            .map(|i| train[i])
            .collect();
        self.run(coarse, o.pose_iters, (1.5, 0.3), limbs, &mut pick)?;
        let shape = Rates {
            betas: 0.03,
            pose: 0.01,
            ..limbs
        };
        self.run(fine, o.shape_iters, (1.0, 0.3), shape, &mut pick)?;
        if self.swing_legs(fine, &all)? > 0 {
            self.run(fine, o.shape_iters, (1.0, 0.3), shape, &mut pick)?;
        }
        let detail = Rates {
            orient: 0.002,
            transl: 0.001,
            scale: 0.001,
            betas: 0.0,
            pose: 0.005,
            offsets: 1e-3,
        };
        self.run(fine, o.offset_iters, (0.6, 0.3), detail, &mut pick)?;
        Ok(())
    }
}

/// Where a leg's swing search starts: the leg as the fit left it, as the start pose
/// had it, or straight as in the rest pose (a start pose's lifted, folded leg where
/// the animal's is planted).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LegFrom {
    Current,
    Start,
    Rest,
}

/// Swings tried at a leg's top joint and folds at its second, radians (+: the paw
/// backwards, as the body's +y rotation turns it). A walking or trotting animal's
/// leg reaches up to about a radian from the vertical.
const SWINGS: [f32; 11] = [-1.0, -0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
const FOLDS: [f32; 3] = [-0.4, 0.0, 0.4];
/// Passes over the four legs: a second pass lets a leg settle once the others have
/// moved out of its outline.
const SWING_ROUNDS: usize = 2;
/// Training views (spread evenly) that score the swings.
const SWING_VIEWS: usize = 16;
/// Mean IoU a leg move must add to be kept: below it, a swing only trades pixels
/// between a leg and the body's flank.
pub const SWING_GAIN: f32 = 0.002;

/// Turns joint `j`'s local rotation by `angle` about the parent's lateral (+y) axis.
fn turn_about_lateral(pose: &mut [f32], j: usize, angle: f32) {
    let r = &mut pose[3 * j..3 * j + 3];
    let q = glam::Quat::from_rotation_y(angle)
        * glam::Quat::from_scaled_axis(glam::Vec3::from_slice(r));
    r.copy_from_slice(&q.to_scaled_axis().to_array());
}

/// `k` indices spread evenly over `0..n` (all of them when `k ≥ n`).
fn spread(n: usize, k: usize) -> Vec<usize> {
    if k >= n {
        return (0..n).collect();
    }
    (0..k).map(|i| i * n / k).collect()
}
