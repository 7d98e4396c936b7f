//! The whole fit: registration, Stage I, Stage II, with held-out evaluation after each
//! stage and a report of everything that happened.

use std::ops::ControlFlow;
use std::time::Instant;

use glam::Vec3;

use std::path::PathBuf;

use smalpets_core::rng::{Rng, SeededRng, seeded};
use smalpets_raster::RenderOptions;
use smalpets_smal::{BodyModel, BodyParams};
use smalpets_splat::Gaussians;

use crate::body::Body;
use crate::body_fit::OutlineTerm;
use crate::data::TrainData;
use crate::hug::HugReport;
use crate::options::FitOptions;
use crate::photo_step::{PhotoStep, Quality};
use crate::register::{Registration, StartPose, register, register_known, silhouette_iou};
use crate::unseen::UnseenReport;
use crate::{stage1, stage2};

/// A progress event for the caller's display. The callback answers
/// [`ControlFlow::Break`] to stop the fit ([`crate::FitError::Cancelled`]).
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    pub stage: &'static str,
    pub iter: usize,
    pub total: usize,
    pub loss: f32,
    pub gaussians: usize,
    /// Held-out PSNR when the event closes a stage.
    pub heldout_psnr: Option<f32>,
}

/// One point of a loss curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CurvePoint {
    pub iter: usize,
    pub loss: f32,
    pub rgb: f32,
}

/// What one stage did.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageReport {
    pub iters: usize,
    pub seconds: f32,
    pub gaussians: usize,
    pub heldout: Quality,
    pub curve: Vec<CurvePoint>,
}

/// The fit's report (written as report.json by the CLI).
#[derive(Debug, Clone, serde::Serialize)]
pub struct FitReport {
    pub registration: Registration,
    pub stage1: StageReport,
    pub stage2: StageReport,
    /// The body drawn onto the Stage II Gaussians ([`crate::hug`]).
    pub hug: HugReport,
    /// Silhouette IoU of the final (hugged) body on the held-out views.
    pub final_body_iou: f32,
    /// The Gaussians no training view showed, recoloured from their neighbours
    /// ([`crate::unseen`]).
    pub unseen: UnseenReport,
}

/// The fitted avatar before skinning is baked.
pub struct FitOutcome {
    pub params: BodyParams,
    /// The final posed body mesh, `V × 3`.
    pub verts: Vec<f32>,
    pub stage1: Gaussians,
    pub stage2: Gaussians,
    pub report: FitReport,
}

const CURVE_EVERY: usize = 10;

/// Where and how often the fit saves its state, and whether it continues from it.
#[derive(Debug, Clone)]
pub struct CheckpointSpec {
    pub path: PathBuf,
    /// Save every this-many iterations (0: never).
    pub every: usize,
    /// Continue from `path` when it exists.
    pub resume: bool,
}

/// Where training stands inside a stage.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
enum StageState {
    One {
        cloud: stage1::BoundCloud,
        adam: smalpets_core::adam::Adam,
    },
    Two {
        cloud: Box<stage2::FreeCloud>,
        stage1_gaussians: Gaussians,
        stage1_report: StageReport,
    },
}

/// Everything needed to continue a fit exactly where it stopped. Each iteration draws
/// from its own generator (seed, stage, iteration), so no generator state is saved and
/// a resumed fit is bit-identical to an uninterrupted one.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Checkpoint {
    options: FitOptions,
    family: Option<String>,
    registration: Registration,
    body_params: BodyParams,
    body_adam: smalpets_core::adam::Adam,
    state: StageState,
    /// The next iteration of the current stage.
    next_iter: usize,
    curve: Vec<CurvePoint>,
    /// Seconds spent in the current stage before this checkpoint.
    seconds: f32,
}

/// A checkpoint file is one text line, `FORMAT stage=N`, that `head -1` reads, then the
/// fit state (`Checkpoint`) in postcard: the state is tens of millions of floats, which JSON
/// wrote at 10x the time and 3x the size.
pub const CHECKPOINT_FORMAT: &str = "smalpets-fit-checkpoint-5";

impl StageState {
    fn number(&self) -> u8 {
        match self {
            StageState::One { .. } => 1,
            StageState::Two { .. } => 2,
        }
    }
}

fn save_checkpoint(spec: &CheckpointSpec, c: &Checkpoint) -> Result<(), crate::FitError> {
    smalpets_core::atomic::write_atomic_with(&spec.path, |w| {
        writeln!(w, "{CHECKPOINT_FORMAT} stage={}", c.state.number())?;
        postcard::to_io(c, w).map_err(std::io::Error::other)?;
        Ok(())
    })?;
    Ok(())
}

fn load_checkpoint(
    spec: &CheckpointSpec,
    opts: &FitOptions,
    family: Option<&str>,
) -> Result<Option<Checkpoint>, crate::FitError> {
    if !spec.resume || !spec.path.exists() {
        return Ok(None);
    }
    let bad = |problem: String| crate::FitError::Checkpoint {
        path: spec.path.clone(),
        problem,
    };
    let bytes = std::fs::read(&spec.path).map_err(|e| bad(e.to_string()))?;
    let (header, body) = bytes
        .iter()
        .position(|&b| b == b'\n')
        .map(|n| (&bytes[..n], &bytes[n + 1..]))
        .unwrap_or((&bytes[..], &[]));
    let format = String::from_utf8_lossy(header);
    let format = format.split(' ').next().unwrap_or_default();
    if format != CHECKPOINT_FORMAT {
        let known = format.starts_with("smalpets-fit-checkpoint-");
        return Err(bad(if known {
            format!(
                "its format is {format}, expected {CHECKPOINT_FORMAT}; start afresh without --resume"
            )
        } else {
            "it is not a smalpets fit checkpoint".into()
        }));
    }
    let c: Checkpoint =
        postcard::from_bytes(body).map_err(|e| bad(format!("it is damaged or cut short ({e})")))?;
    if c.options != *opts || c.family.as_deref() != family {
        return Err(bad("it was made with other fit options; resume with the same options or start afresh without --resume".into()));
    }
    Ok(Some(c))
}

/// The generator of one iteration: independent of how the run was interrupted.
fn iter_rng(seed: u64, stage: u64, it: usize) -> SeededRng {
    seeded(seed ^ (stage << 56) ^ (it as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// Fits `model` to `data`. `family` selects the shape prior and the registration's
/// starting shape. With `checkpoint`, the state is saved periodically (and restored
/// when resuming), so a killed fit continues where it stopped.
pub fn fit(
    model: &BodyModel,
    data: &TrainData,
    opts: &FitOptions,
    family: Option<&str>,
    checkpoint: Option<&CheckpointSpec>,
    progress: &mut dyn FnMut(Progress) -> ControlFlow<()>,
) -> Result<FitOutcome, crate::FitError> {
    let start = BodyStart::Search {
        poses: Vec::new(),
        up: None,
    };
    fit_from(model, data, opts, family, &start, checkpoint, progress)
}

/// What is known of the body before the fit starts.
#[derive(Debug, Clone, PartialEq)]
pub enum BodyStart {
    /// Nothing: registration searches orientations from each of these poses (none: the
    /// rest pose alone), preferring bodies upright along `up` (the dataset's up, when
    /// known) to bodies on their side.
    Search {
        poses: Vec<StartPose>,
        up: Option<[f32; 3]>,
    },
    /// Body parameters in the dataset's frame: the body the asset was made from, as a
    /// photo proxy is. The fit takes that body as registered and holds it fixed: the
    /// views show exactly that body, so there is nothing for it to learn, and the
    /// Gaussians' photometric pull on an unconstrained body only moves it off its
    /// silhouette (measured on a photo proxy, `fast`: body IoU 0.96 → 0.83).
    Known(BodyParams),
}

/// [`fit`], starting from what `start` says of the body, in named steps: register the
/// body (or take the checkpoint's), set up or restore the run (`Run::new`,
/// `Run::initial_state`), Stage I (`Run::stage1`), Stage II (`Run::stage2`), then draw
/// the body onto the coat and measure the result (`Run::finish`).
pub fn fit_from(
    model: &BodyModel,
    data: &TrainData,
    opts: &FitOptions,
    family: Option<&str>,
    start: &BodyStart,
    checkpoint: Option<&CheckpointSpec>,
    progress: &mut dyn FnMut(Progress) -> ControlFlow<()>,
) -> Result<FitOutcome, crate::FitError> {
    opts.validate(model.num_joints())?;
    if data.train.is_empty() {
        return Err(crate::FitError::NoTrainViews);
    }
    let resumed = match checkpoint {
        Some(spec) => load_checkpoint(spec, opts, family)?,
        None => None,
    };
    let registration = match (&resumed, start) {
        (Some(c), _) => c.registration.clone(),
        (None, BodyStart::Known(p)) => register_known(model, data, p.clone(), &opts.registration)?,
        (None, BodyStart::Search { poses, up }) => register(
            model,
            data,
            family,
            poses,
            up.map(Vec3::from),
            &opts.registration,
            opts.seed,
        )?,
    };
    proceed(progress(Progress {
        stage: "register",
        iter: 1,
        total: 1,
        loss: registration.chamfer_refined,
        gaussians: 0,
        heldout_psnr: None,
    }))?;
    let mut run = Run::new(model, data, opts, family, start, checkpoint, registration)?;
    let (mut state, mut from, mut curve, mut before) = run.initial_state(resumed)?;
    if let StageState::One { cloud, adam } = state {
        state = run.stage1(cloud, adam, from, before, &mut curve, progress)?;
        (from, before) = (0, 0.0);
    }
    let StageState::Two {
        cloud: free,
        stage1_gaussians: g1,
        stage1_report,
    } = state
    else {
        unreachable!("Stage I always hands over to Stage II")
    };
    let stage2 = run.stage2(
        *free,
        &g1,
        &stage1_report,
        from,
        before,
        &mut curve,
        progress,
    )?;
    run.finish(g1, stage1_report, stage2, curve, progress)
}

/// What Stage II hands to [`Run::finish`]: its Gaussians, seconds and last loss.
struct Stage2Done {
    gaussians: Gaussians,
    seconds: f32,
    last_loss: f32,
}

/// One fit's shared state across its steps.
struct Run<'a> {
    model: &'a BodyModel,
    data: &'a TrainData,
    opts: &'a FitOptions,
    family: Option<&'a str>,
    checkpoint: Option<&'a CheckpointSpec>,
    registration: Registration,
    body: Body<'a>,
    photo: PhotoStep,
    /// The body's outline term (a body learning its shape against the masks).
    outline: Option<OutlineTerm>,
    eval_opts: RenderOptions,
}

impl<'a> Run<'a> {
    fn new(
        model: &'a BodyModel,
        data: &'a TrainData,
        opts: &'a FitOptions,
        family: Option<&'a str>,
        start: &BodyStart,
        checkpoint: Option<&'a CheckpointSpec>,
        registration: Registration,
    ) -> Result<Self, crate::FitError> {
        let mut body = Body::new(
            model,
            registration.params.clone(),
            &opts.lr,
            &opts.pose_subset,
            family,
        )?;
        body.learn_shape = !matches!(start, BodyStart::Known(_));
        let learn_body = body.learn_shape && opts.weights.body_mask > 0.0;
        let outline =
            learn_body.then(|| OutlineTerm::new(data, opts.registration.body_fit.fine_size));
        Ok(Self {
            model,
            data,
            opts,
            family,
            checkpoint,
            registration,
            body,
            photo: PhotoStep::default(),
            outline,
            eval_opts: RenderOptions {
                background: [1.0; 3],
                ..Default::default()
            },
        })
    }

    /// Where training starts: the checkpoint's stage, iteration, curve and seconds, or
    /// Stage I's cloud bound to the registered body at iteration 0.
    fn initial_state(
        &mut self,
        resumed: Option<Checkpoint>,
    ) -> Result<(StageState, usize, Vec<CurvePoint>, f32), crate::FitError> {
        Ok(match resumed {
            Some(c) => {
                self.body.restore(c.body_params, c.body_adam);
                (c.state, c.next_iter, c.curve, c.seconds)
            }
            None => {
                let verts = self.body.forward()?.to_vec();
                let cloud = stage1::BoundCloud::init(
                    &self.model.faces,
                    &verts,
                    self.opts.gaussians_per_face,
                    self.opts.sh_degree,
                    self.data,
                    &mut seeded(self.opts.seed),
                );
                let adam = stage1::bound_adam(&cloud, self.opts);
                (StageState::One { cloud, adam }, 0, Vec::new(), 0.0)
            }
        })
    }

    /// Whether a checkpoint is due before iteration `it`.
    fn due(&self, it: usize) -> bool {
        self.checkpoint
            .is_some_and(|c| c.every > 0 && it > 0 && it.is_multiple_of(c.every))
    }

    /// Saves the run's state before iteration `next_iter` of `state`'s stage.
    fn save(
        &self,
        state: StageState,
        next_iter: usize,
        curve: &[CurvePoint],
        seconds: f32,
    ) -> Result<(), crate::FitError> {
        let Some(spec) = self.checkpoint else {
            return Ok(());
        };
        save_checkpoint(
            spec,
            &Checkpoint {
                options: self.opts.clone(),
                family: self.family.map(str::to_string),
                registration: self.registration.clone(),
                body_params: self.body.params.clone(),
                body_adam: self.body.optimizer().clone(),
                state,
                next_iter,
                curve: curve.to_vec(),
                seconds,
            },
        )
    }

    /// Stage I from iteration `from`: the Gaussians bound to the body's faces, the body
    /// learning with them. Hands over Stage II's state.
    fn stage1(
        &mut self,
        mut cloud: stage1::BoundCloud,
        mut adam: smalpets_core::adam::Adam,
        from: usize,
        before: f32,
        curve: &mut Vec<CurvePoint>,
        progress: &mut dyn FnMut(Progress) -> ControlFlow<()>,
    ) -> Result<StageState, crate::FitError> {
        let opts = self.opts;
        let t0 = Instant::now();
        for it in from..opts.stage1_iters {
            if self.due(it) {
                let s = StageState::One {
                    cloud: cloud.clone(),
                    adam: adam.clone(),
                };
                self.save(s, it, curve, before + t0.elapsed().as_secs_f32())?;
            }
            let mut rng = iter_rng(opts.seed, 1, it);
            let view = self.data.train[rng.random_range(0..self.data.train.len())];
            let render = train_render_opts(it, opts, &mut rng);
            let log = stage1::step(
                &mut self.body,
                &mut cloud,
                &mut adam,
                &mut self.photo,
                self.data,
                view,
                &render,
                opts,
                self.outline.as_mut(),
            )?;
            record(
                curve,
                progress,
                "stage1",
                it,
                opts.stage1_iters,
                log.loss,
                log.rgb,
                cloud.len(),
            )?;
        }
        let g1 = stage1::detach(&mut self.body, &cloud)?;
        let q1 = self
            .photo
            .evaluate(&g1, &self.data.test_views(), &self.eval_opts)?;
        let report = StageReport {
            iters: opts.stage1_iters,
            seconds: before + t0.elapsed().as_secs_f32(),
            gaussians: g1.len(),
            heldout: q1,
            curve: std::mem::take(curve),
        };
        proceed(progress(Progress {
            stage: "stage1",
            iter: opts.stage1_iters,
            total: opts.stage1_iters,
            loss: report.curve.last().map_or(0.0, |c| c.loss),
            gaussians: g1.len(),
            heldout_psnr: Some(q1.psnr),
        }))?;
        self.body.scale_pose_lr(opts.lr.pose_stage2_factor);
        Ok(StageState::Two {
            cloud: Box::new(stage2::FreeCloud::new(g1.clone(), opts)),
            stage1_gaussians: g1,
            stage1_report: report,
        })
    }

    /// Stage II from iteration `from`: the Gaussians free, densified, pruned.
    fn stage2(
        &mut self,
        mut free: stage2::FreeCloud,
        g1: &Gaussians,
        stage1_report: &StageReport,
        from: usize,
        before: f32,
        curve: &mut Vec<CurvePoint>,
        progress: &mut dyn FnMut(Progress) -> ControlFlow<()>,
    ) -> Result<Stage2Done, crate::FitError> {
        let opts = self.opts;
        let t1 = Instant::now();
        let mut last_loss = 0.0;
        for it in from..opts.stage2_iters {
            if self.due(it) {
                let s = StageState::Two {
                    cloud: Box::new(free.clone()),
                    stage1_gaussians: g1.clone(),
                    stage1_report: stage1_report.clone(),
                };
                self.save(s, it, curve, before + t1.elapsed().as_secs_f32())?;
            }
            let mut rng = iter_rng(opts.seed, 2, it);
            let view = self.data.train[rng.random_range(0..self.data.train.len())];
            let render = train_render_opts(opts.stage1_iters + it, opts, &mut rng);
            let log = stage2::step(
                it,
                &mut self.body,
                &mut free,
                &mut self.photo,
                self.data,
                view,
                &render,
                opts,
                &mut rng,
                self.outline.as_mut(),
            )?;
            last_loss = log.loss;
            record(
                curve,
                progress,
                "stage2",
                it,
                opts.stage2_iters,
                log.loss,
                log.rgb,
                free.g.len(),
            )?;
        }
        Ok(Stage2Done {
            gaussians: free.into_gaussians(),
            seconds: before + t1.elapsed().as_secs_f32(),
            last_loss,
        })
    }

    /// The body drawn onto the coat (a body given as known, the photo path's, stays as
    /// given, as it did in both stages), the coat held near the body, the Gaussians no
    /// view showed recoloured, and the result measured.
    fn finish(
        self,
        g1: Gaussians,
        stage1_report: StageReport,
        stage2: Stage2Done,
        curve: Vec<CurvePoint>,
        progress: &mut dyn FnMut(Progress) -> ControlFlow<()>,
    ) -> Result<FitOutcome, crate::FitError> {
        let (model, data, opts) = (self.model, self.data, self.opts);
        let mut g2 = stage2.gaussians;
        let mut params = self.body.params.clone();
        let rounds = if self.body.learn_shape {
            opts.hug.iters
        } else {
            0
        };
        let hug_opts = crate::hug::HugOptions {
            iters: rounds,
            ..opts.hug
        };
        let mut hug = crate::hug::hug(model, &mut params, &g2, &hug_opts)?;
        let verts = smalpets_smal::Lbs::new()
            .forward(model, &params)?
            .verts
            .clone();
        hug.held_in = crate::hug::hold_in(&verts, &model.faces, &mut g2, opts.hug.hold);
        let unseen = crate::unseen::recolour_unseen(&mut g2, data, self.eval_opts.eps2d)?;
        let mut photo = self.photo;
        let q2 = photo.evaluate(&g2, &data.test_views(), &self.eval_opts)?;
        proceed(progress(Progress {
            stage: "stage2",
            iter: opts.stage2_iters,
            total: opts.stage2_iters,
            loss: stage2.last_loss,
            gaussians: g2.len(),
            heldout_psnr: Some(q2.psnr),
        }))?;
        let stage2_report = StageReport {
            iters: opts.stage2_iters,
            seconds: stage2.seconds,
            gaussians: g2.len(),
            heldout: q2,
            curve,
        };
        let final_body_iou = silhouette_iou(model, &verts, data);
        Ok(FitOutcome {
            params,
            verts,
            stage1: g1,
            stage2: g2,
            report: FitReport {
                registration: self.registration,
                stage1: stage1_report,
                stage2: stage2_report,
                hug,
                final_body_iou,
                unseen,
            },
        })
    }
}

/// Every `CURVE_EVERY` iterations: a loss-curve point and a progress event.
fn record(
    curve: &mut Vec<CurvePoint>,
    progress: &mut dyn FnMut(Progress) -> ControlFlow<()>,
    stage: &'static str,
    it: usize,
    total: usize,
    loss: f32,
    rgb: f32,
    gaussians: usize,
) -> Result<(), crate::FitError> {
    if !it.is_multiple_of(CURVE_EVERY) {
        return Ok(());
    }
    curve.push(CurvePoint {
        iter: it,
        loss,
        rgb,
    });
    proceed(progress(Progress {
        stage,
        iter: it + 1,
        total,
        loss,
        gaussians,
        heldout_psnr: None,
    }))
}

/// [`crate::FitError::Cancelled`] when the callback said stop.
fn proceed(flow: ControlFlow<()>) -> Result<(), crate::FitError> {
    match flow {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err(crate::FitError::Cancelled),
    }
}

/// Training render options at global iteration `it`: a random background and the SH
/// degree raised one band every `sh_raise_every` iterations.
fn train_render_opts(it: usize, opts: &FitOptions, rng: &mut SeededRng) -> RenderOptions {
    RenderOptions {
        background: [rng.random(), rng.random(), rng.random()],
        sh_degree: Some((it / opts.sh_raise_every.max(1)).min(opts.sh_degree)),
        ..Default::default()
    }
}
