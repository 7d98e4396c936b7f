//! The SMAL side of training: body parameters, their optimiser, and the mesh terms of
//! L_bound / L_unbound (paper §3).
//!
//! Each step, losses on the posed vertices (photometric through the splats, L_dist,
//! edge and Laplacian terms) are accumulated into one vertex gradient; [`Body::step`]
//! carries it back through LBS to β, θ, the global transform and the offsets, adds the
//! parameter-level terms (‖d‖², ‖θ_sub − θ̂_sub‖², optional priors) and takes one Adam
//! step.
//!
//! The edge and Laplacian terms are taken on the change from a reference mesh (the
//! registered body at the start of Stage I), not on the absolute mesh: the Laplacian of
//! the absolute mesh would flatten the animal's own curvature, while the Laplacian of
//! its change keeps the deformation smooth, which is what the paper asks of it. For the
//! same reason ‖d‖² is taken on the offsets added to the reference body's: the body fit
//! before Stage I already gave it offsets (thinner legs, longer ears), and pulling
//! those back to zero undid the fit (Fox, `default`, Stage I only: body IoU 0.936 →
//! 0.847 with the absolute ‖d‖², 0.907 without the term; Stage I PSNR 25.1 → 35.0 dB).

use smalpets_core::adam::{Adam, AdamConfig};
use smalpets_smal::losses::{EdgeLoss, LaplacianLoss, PoseSubsetLoss, ShapePriorLoss, offsets_l2};
use smalpets_smal::{BodyModel, BodyParams, Lbs, ParamGrads, SmalError};

use crate::options::{LearningRates, LossWeights};

/// Adam groups of θ and the global orientation (the order of `Adam::new` below:
/// β, θ, orientation, translation, scale, offsets).
const POSE: usize = 1;
const ORIENT: usize = 2;

/// Values of the body terms of the last step, for logs and reports.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct BodyTerms {
    pub edge: f64,
    pub laplacian: f64,
    pub offsets: f64,
    pub pose_subset: f64,
    pub shape_prior: f64,
}

/// The body being fitted.
pub struct Body<'m> {
    pub model: &'m BodyModel,
    pub params: BodyParams,
    lbs: Lbs,
    adam: Adam,
    edge: EdgeLoss,
    laplacian: LaplacianLoss,
    subset: PoseSubsetLoss,
    shape_prior: Option<ShapePriorLoss>,
    reference: Vec<f32>,
    /// The reference body's own offsets (from the body fit before Stage I).
    reference_offsets: Vec<f32>,
    /// ∂L/∂(posed vertices) accumulated during the current step.
    pub v_verts: Vec<f32>,
    grads: ParamGrads,
    scratch: Vec<f32>,
    /// Whether β, θ, the global transform and the offsets are optimised at all.
    pub learn_shape: bool,
}

impl<'m> Body<'m> {
    /// Starts from `params` (normally the registration's result), which also defines the
    /// reference mesh of the edge and Laplacian terms and the target pose of θ_sub.
    pub fn new(
        model: &'m BodyModel,
        mut params: BodyParams,
        lr: &LearningRates,
        pose_subset: &[usize],
        family: Option<&str>,
    ) -> Result<Self, SmalError> {
        let nv = model.num_verts();
        params.betas.resize(model.num_betas(), 0.0);
        params.offsets.get_or_insert_with(|| vec![0.0; 3 * nv]);
        let mut lbs = Lbs::new();
        let reference = lbs.forward(model, &params)?.verts.clone();
        let joints: Vec<usize> = pose_subset
            .iter()
            .copied()
            .filter(|&j| j < model.num_joints())
            .collect();
        let shape_prior = match family.and_then(|f| model.family(f)) {
            Some(fam) => Some(ShapePriorLoss::new(fam, model.num_betas())?),
            None => None,
        };
        let adam = Adam::new(
            AdamConfig::default(),
            &[
                (lr.shape, params.betas.len()),
                (lr.pose, params.pose.len()),
                (lr.pose, 3),
                (lr.global, 3),
                (lr.global, 1),
                (lr.offsets, 3 * nv),
            ],
        );
        Ok(Self {
            model,
            edge: EdgeLoss::new(&model.faces, &reference),
            laplacian: LaplacianLoss::new(&model.faces, nv),
            subset: PoseSubsetLoss::new(&joints, &params.pose),
            shape_prior,
            v_verts: vec![0.0; 3 * nv],
            grads: ParamGrads::default(),
            scratch: vec![0.0; 3 * nv],
            reference,
            reference_offsets: params.offsets.clone().unwrap_or_default(),
            params,
            lbs,
            adam,
            learn_shape: true,
        })
    }

    /// Poses the body with the current parameters.
    pub fn forward(&mut self) -> Result<&[f32], SmalError> {
        Ok(&self.lbs.forward(self.model, &self.params)?.verts)
    }

    /// The vertices of the last [`Body::forward`].
    pub fn verts(&self) -> &[f32] {
        &self.lbs.posed().verts
    }

    /// Scales the learning rate of θ and the global orientation (Stage II uses 0.1×).
    pub fn scale_pose_lr(&mut self, factor: f32) {
        self.adam.groups[POSE].lr *= factor;
        self.adam.groups[ORIENT].lr *= factor;
    }

    /// Adds the edge and Laplacian terms of the current vertices into `v_verts`.
    fn mesh_terms(&mut self, w: &LossWeights, terms: &mut BodyTerms) {
        let verts = &self.lbs.posed().verts;
        // The change from the reference mesh (see the module docs).
        for ((s, v), r) in self.scratch.iter_mut().zip(verts).zip(&self.reference) {
            *s = v - r;
        }
        let mut g = vec![0.0f32; verts.len()];
        terms.laplacian = self.laplacian.eval(&self.scratch, Some(&mut g));
        axpy(w.laplacian, &g, &mut self.v_verts);
        // Edge lengths of the absolute mesh against the reference mesh's.
        g.iter_mut().for_each(|x| *x = 0.0);
        terms.edge = self.edge.eval(verts, Some(&mut g));
        axpy(w.edge, &g, &mut self.v_verts);
    }

    /// Backpropagates the accumulated vertex gradient, adds the parameter terms and
    /// takes one Adam step; clears `v_verts`. Returns the values of the body terms.
    pub fn step(&mut self, w: &LossWeights) -> BodyTerms {
        let mut terms = BodyTerms::default();
        self.mesh_terms(w, &mut terms);
        self.lbs
            .backward(self.model, &self.v_verts, None, &mut self.grads);
        let g = &mut self.grads;
        // ‖d‖² on the offsets this fit adds to the reference body's (see the module docs).
        let offsets = self.params.offsets.as_deref().unwrap_or(&[]);
        self.scratch.clear();
        self.scratch.extend(
            offsets
                .iter()
                .zip(&self.reference_offsets)
                .map(|(d, r)| d - r),
        );
        let mut go = vec![0.0f32; offsets.len()];
        terms.offsets = offsets_l2(&self.scratch, Some(&mut go));
        axpy(w.offsets, &go, &mut g.offsets);
        let mut gp = vec![0.0f32; g.pose.len()];
        terms.pose_subset = self.subset.eval(&self.params.pose, Some(&mut gp));
        axpy(w.pose_subset, &gp, &mut g.pose);
        if let Some(prior) = &self.shape_prior {
            let mut gb = vec![0.0f32; g.betas.len()];
            // A weak pull towards the family keeps β plausible where views disagree.
            terms.shape_prior = prior.eval(&self.params.betas, Some(&mut gb));
            axpy(1e-3, &gb, &mut g.betas);
        }
        if self.learn_shape {
            let p = &mut self.params;
            let offsets = p.offsets.get_or_insert_with(Vec::new);
            self.adam.step(
                &mut [
                    &mut p.betas,
                    &mut p.pose,
                    &mut p.global_orient,
                    &mut p.transl,
                    std::slice::from_mut(&mut p.scale),
                    offsets,
                ],
                &[
                    &g.betas,
                    &g.pose,
                    &g.global_orient,
                    &g.transl,
                    std::slice::from_ref(&g.scale),
                    &g.offsets,
                ],
            );
            p.scale = p.scale.max(1e-3);
        }
        self.v_verts.iter_mut().for_each(|x| *x = 0.0);
        terms
    }

    /// The optimiser of the body parameters (saved in checkpoints).
    pub fn optimizer(&self) -> &Adam {
        &self.adam
    }

    /// Continues from checkpointed parameters and optimiser state.
    pub fn restore(&mut self, params: BodyParams, adam: Adam) {
        self.params = params;
        self.adam = adam;
    }
}

/// y += a·x.
pub fn axpy(a: f32, x: &[f32], y: &mut [f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}
