//! The generic stage loop: [`run_stage`] resumes from the stage's newest checkpoint, calls the
//! step function for each remaining step, applies Adam (or any `ModuleOptimizer`), skips
//! steps whose loss or gradient is not finite, logs `metrics.jsonl`, reports progress, and
//! checkpoints every N steps and at the end.
//!
//! Determinism: a resumed run reproduces the uninterrupted run bit for bit when the step
//! function draws all its randomness from [`StepContext::rng`] (checkpointed with the model
//! and optimiser) and the backend is deterministic (on CPU: a fixed thread count, e.g.
//! `RAYON_NUM_THREADS=1`).

use super::checkpoint::{list_checkpoints, load_checkpoint, save_checkpoint, CheckpointState};
use super::error::{Result, TrainError};
use super::run::{RunDir, StepRecord};
use crate::capture::Rng;
use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::Tensor;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

/// What a stage runs: its name (folder and `stage` field of the metrics) and schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct StageSpec {
    /// Stage name, e.g. `egnet` (a folder name: no `/`).
    pub name: String,
    /// Total optimiser steps of the stage.
    pub iterations: u64,
    /// Learning rate (constant: the paper uses none other).
    pub lr: f64,
    /// Checkpoint every this many steps (and at the end).
    pub checkpoint_every: u64,
    /// Keep this many newest checkpoints.
    pub keep_checkpoints: usize,
    /// Seed of the stage RNG (mixed with the stage name).
    pub seed: u64,
}

/// What the step function may use: the step number, learning rate and the stage's RNG.
#[derive(Debug)]
pub struct StepContext<'a> {
    /// Stage name.
    pub stage: &'a str,
    /// This step, 1-based.
    pub step: u64,
    /// Learning rate of this step.
    pub lr: f64,
    /// The stage RNG (checkpointed): draw batches and camera subsets from it.
    pub rng: &'a mut Rng,
}

/// A step function's result: the differentiable total loss and named terms for the logs.
#[derive(Debug)]
pub struct StepLoss {
    /// The weighted total loss, `[1]`, on an autodiff device.
    pub total: Tensor<1>,
    /// Named (weighted) terms, e.g. `("silhouette", 3.2)`, for metrics and plots.
    pub terms: Vec<(String, f64)>,
}

/// Progress of one step, as the loop hands it to [`Progress::on_step`].
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport<'a> {
    /// Stage name.
    pub stage: &'a str,
    /// This step, 1-based.
    pub step: u64,
    /// The stage's total steps.
    pub iterations: u64,
    /// Total loss (non-finite when skipped).
    pub loss: f64,
    /// Named terms.
    pub terms: &'a [(String, f64)],
    /// Steps per second in this session.
    pub iters_per_sec: f64,
    /// Estimated time to the end of the stage.
    pub eta: Option<Duration>,
    /// The step was skipped (no update).
    pub skipped: bool,
}

/// What the caller wants after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop now: checkpoint (unless this step was skipped) and return.
    Stop,
}

/// Progress callbacks (a progress bar lives in the CLI; libraries only call these).
pub trait Progress {
    /// After every step.
    fn on_step(&mut self, report: &StepReport<'_>) -> Control {
        let _ = report;
        Control::Continue
    }
    /// A step was skipped, or something else the user should know.
    fn on_warning(&mut self, message: &str) {
        let _ = message;
    }
    /// A checkpoint was written.
    fn on_checkpoint(&mut self, stage: &str, step: u64, path: &Path) {
        let _ = (stage, step, path);
    }
}

/// Progress that ignores everything.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoProgress;
impl Progress for NoProgress {}

/// How a [`run_stage`] call ended.
pub struct StageOutcome<M> {
    /// The model after the last completed step.
    pub model: M,
    /// The optimiser state after it.
    pub optim: ModuleOptimizer,
    /// Steps done in total (all sessions).
    pub step: u64,
    /// The checkpoint step this session resumed from, if any.
    pub resumed_from: Option<u64>,
    /// Steps skipped in total.
    pub skipped: u64,
    /// `true` when stopped by [`Control::Stop`] before the last step.
    pub stopped: bool,
}

/// Runs (or resumes) one stage. `model` and `optim` are freshly built; when the stage has a
/// checkpoint they are loaded from the newest one, and a finished stage returns at once.
/// Each step: `step_fn(&model, ctx)` → loss; a non-finite loss or gradient skips the update
/// with a warning (the step is logged with `skipped: true` and never checkpointed);
/// otherwise backward, `optim.step`. Errors of `step_fn` abort the stage (the newest
/// checkpoint stays the resume point).
pub fn run_stage<M, F, E>(
    run: &RunDir,
    spec: &StageSpec,
    model: M,
    optim: ModuleOptimizer,
    mut step_fn: F,
    progress: &mut dyn Progress,
) -> Result<StageOutcome<M>>
where
    M: Module + Clone,
    F: FnMut(&M, &mut StepContext<'_>) -> std::result::Result<StepLoss, E>,
    E: std::error::Error + Send + Sync + 'static,
{
    if spec.name.is_empty() || spec.name.contains(['/', '\\']) || spec.checkpoint_every == 0 {
        return Err(TrainError::Config(format!(
            "stage `{}`: bad name or checkpoint_every 0",
            spec.name
        )));
    }
    let dir = run.checkpoint_dir(&spec.name);
    let (mut model, mut optim, mut rng, start, mut skipped, resumed_from) =
        match list_checkpoints(&dir)?.last() {
            Some((_, path)) => {
                let (m, o, st) = load_checkpoint(path, model, optim)?;
                (m, o, st.rng, st.step, st.skipped, Some(st.step))
            }
            None => (
                model,
                optim,
                Rng::new(spec.seed ^ name_hash(&spec.name)),
                0,
                0,
                None,
            ),
        };
    run.truncate_metrics(&spec.name, start)?;
    let t0 = Instant::now();
    let mut step = start;
    let mut stopped = false;
    // Whether a checkpoint is due (a skipped step defers it to the next good one).
    let mut due = false;
    while step < spec.iterations {
        step += 1;
        let mut ctx = StepContext {
            stage: &spec.name,
            step,
            lr: spec.lr,
            rng: &mut rng,
        };
        let out = step_fn(&model, &mut ctx).map_err(|e| TrainError::Step {
            stage: spec.name.clone(),
            step,
            source: Box::new(e),
        })?;
        let loss = out.total.clone().into_scalar::<f32>() as f64;
        let mut why = None;
        if !loss.is_finite() || out.terms.iter().any(|t| !t.1.is_finite()) {
            why = Some("non-finite loss");
        } else {
            let grads = GradientsParams::from_grads(out.total.backward(), &model);
            if grads_finite(&model, &grads) {
                model = optim.step(spec.lr, model, grads);
            } else {
                why = Some("non-finite gradient");
            }
        }
        if let Some(w) = why {
            skipped += 1;
            progress.on_warning(&format!(
                "stage {} step {step}: {w} ({loss}), step skipped",
                spec.name
            ));
        }
        let done = (step - start) as f64;
        let secs = t0.elapsed().as_secs_f64().max(1e-9);
        let ips = done / secs;
        let eta = Duration::try_from_secs_f64((spec.iterations - step) as f64 / ips).ok();
        let finite = |v: f64| v.is_finite().then_some(v);
        run.append_metrics(&StepRecord {
            stage: spec.name.clone(),
            step,
            loss: finite(loss),
            losses: out
                .terms
                .iter()
                .map(|(k, v)| (k.clone(), finite(*v)))
                .collect::<BTreeMap<_, _>>(),
            lr: spec.lr,
            iters_per_sec: ips,
            skipped: why.is_some(),
        })?;
        let control = progress.on_step(&StepReport {
            stage: &spec.name,
            step,
            iterations: spec.iterations,
            loss,
            terms: &out.terms,
            iters_per_sec: ips,
            eta,
            skipped: why.is_some(),
        });
        due |= step % spec.checkpoint_every == 0;
        let last = step == spec.iterations;
        stopped = control == Control::Stop && !last;
        // The final checkpoint is written even after a skipped step: a skip leaves the model
        // untouched, and the stage must be marked finished.
        if (why.is_none() && (due || stopped)) || last {
            let state = CheckpointState::new(&spec.name, step, spec.iterations, &rng, skipped);
            if !params_finite(&model) {
                return Err(TrainError::NonFiniteParameters {
                    stage: spec.name.clone(),
                    step,
                });
            }
            let path = save_checkpoint(&dir, &model, &optim, &state, spec.keep_checkpoints)?;
            progress.on_checkpoint(&spec.name, step, &path);
            due = false;
        }
        if stopped {
            break;
        }
    }
    // A plot that cannot be drawn must not fail the stage it describes.
    if let Err(e) = super::plot::plot_stage(run, &spec.name) {
        progress.on_warning(&format!("loss plot: {e}"));
    }
    Ok(StageOutcome {
        model,
        optim,
        step,
        resumed_from,
        skipped,
        stopped,
    })
}

/// FNV-1a of the stage name, so stages of one run draw different streams from one seed.
fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Whether every value of `t` is finite (read back to the host: checked once per step on
/// gradients, once per checkpoint on parameters).
fn tensor_finite<const D: usize>(t: Tensor<D>) -> bool {
    t.into_data().iter::<f32>().all(f32::is_finite)
}

struct FiniteCheck<'a> {
    grads: Option<&'a GradientsParams>,
    finite: bool,
}

impl ModuleVisitor for FiniteCheck<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if !self.finite {
            return;
        }
        let t = match self.grads {
            Some(g) => g.get::<D>(param.id),
            None => Some(param.val()),
        };
        if let Some(t) = t {
            self.finite = tensor_finite(t);
        }
    }
}

fn grads_finite<M: Module>(model: &M, grads: &GradientsParams) -> bool {
    let mut v = FiniteCheck {
        grads: Some(grads),
        finite: true,
    };
    model.visit(&mut v);
    v.finite
}

/// Whether every float parameter of `model` is finite.
pub fn params_finite<M: Module>(model: &M) -> bool {
    let mut v = FiniteCheck {
        grads: None,
        finite: true,
    };
    model.visit(&mut v);
    v.finite
}
