//! The one stage loop: every geometry stage of a run goes through [`run_loop`], which
//! resumes from the stage's newest checkpoint, draws each step's batch from an RNG seeded by
//! (run seed, stage, step) so that a resumed run draws exactly what an uninterrupted one
//! would, logs each loss term to `metrics.jsonl`, skips (and redraws) steps whose loss is not
//! finite, checkpoints every N steps and at the end (keeping the newest few), and plots the
//! losses.
//!
//! A stage plugs in through [`LoopStage`] (its step count and `save`) and a step function
//! that draws its batch from the RNG it is handed and makes one optimiser step, reporting a
//! non-finite loss as `StageError::Batch("… non-finite …")` *before* updating anything.

use super::{frame_inputs, PipelineError};
use crate::capture::{Capture, Rng, View};
use crate::run::checkpoint::checkpoint_path;
use crate::run::{list_checkpoints, plot_stage, RunDir, StepRecord};
use crate::stages::{
    silhouette_image, EgSample, StageDelta, StageEg, StageError, StageLight, StageTex,
};
use ddc_character::Character;
use ddc_learn::losses::SilhouetteImage;
use ddc_motion::MotionInputs;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// One progress report: `step` of `total`, the step's losses and the speed.
#[derive(Debug, Clone, PartialEq)]
pub struct StageProgress {
    /// `eg`, `light` or `delta`.
    pub stage: &'static str,
    /// This step, 1-based.
    pub step: u64,
    /// The stage's iterations.
    pub total: u64,
    /// The total (weighted) loss before the update.
    pub loss: f32,
    /// The unweighted loss terms, as logged in `metrics.jsonl`.
    pub terms: Vec<(&'static str, f32)>,
    /// Steps per second in this session.
    pub iters_per_sec: f64,
    /// Estimated time to the end of the stage.
    pub eta: Option<Duration>,
}

/// What a finished (or resumed-and-finished) stage did.
#[derive(Debug, Clone)]
pub struct StageSummary {
    /// `eg`, `light` or `delta`.
    pub stage: &'static str,
    /// Steps taken in this call (0 when the stage was already complete).
    pub steps_run: u64,
    /// Steps skipped because the loss was not finite.
    pub skipped: u64,
    /// Loss of the first step of this call.
    pub first_loss: Option<f32>,
    /// Loss of the last step of this call.
    pub last_loss: Option<f32>,
    /// Wall time of this call's steps, seconds.
    pub seconds: f64,
    /// The final checkpoint folder.
    pub checkpoint: PathBuf,
    /// Seconds per named phase of this call's steps ([`crate::profile`]), in first-use order.
    pub phases: Vec<(&'static str, f64)>,
}

/// What one step reports to the loop: the total and the named terms.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutcome {
    /// The total (weighted) loss of the step.
    pub total: f32,
    /// The named terms, logged in `metrics.jsonl` under `losses`.
    pub terms: Vec<(&'static str, f32)>,
}

/// A stage the loop can drive: it counts its optimiser steps and writes checkpoints.
pub trait LoopStage {
    /// Optimiser steps taken so far (restored with a checkpoint).
    fn steps(&self) -> u64;
    /// Writes the stage (modules, optimiser state, step count) into the folder `dir`.
    fn save(&self, dir: &Path) -> Result<(), StageError>;
    /// Sets the learning rate of the next optimiser step.
    fn set_learning_rate(&mut self, lr: f64);
}

impl LoopStage for StageEg {
    fn steps(&self) -> u64 {
        StageEg::steps(self)
    }
    fn save(&self, dir: &Path) -> Result<(), StageError> {
        StageEg::save(self, dir)
    }
    fn set_learning_rate(&mut self, lr: f64) {
        StageEg::set_learning_rate(self, lr)
    }
}

impl LoopStage for StageLight {
    fn steps(&self) -> u64 {
        StageLight::steps(self)
    }
    fn save(&self, dir: &Path) -> Result<(), StageError> {
        StageLight::save(self, dir)
    }
    fn set_learning_rate(&mut self, lr: f64) {
        StageLight::set_learning_rate(self, lr)
    }
}

impl LoopStage for StageDelta {
    fn steps(&self) -> u64 {
        StageDelta::steps(self)
    }
    fn save(&self, dir: &Path) -> Result<(), StageError> {
        StageDelta::save(self, dir)
    }
    fn set_learning_rate(&mut self, lr: f64) {
        StageDelta::set_learning_rate(self, lr)
    }
}

impl LoopStage for StageTex {
    fn steps(&self) -> u64 {
        StageTex::steps(self)
    }
    fn save(&self, dir: &Path) -> Result<(), StageError> {
        StageTex::save(self, dir)
    }
    fn set_learning_rate(&mut self, lr: f64) {
        StageTex::set_learning_rate(self, lr)
    }
}

/// The schedule of one stage.
#[derive(Debug, Clone, Copy)]
pub struct LoopSpec {
    /// Stage name: checkpoint folder and `stage` of the metrics.
    pub name: &'static str,
    /// Steps of the stage.
    pub iterations: u64,
    /// Learning rate of the first step.
    pub lr: f64,
    /// The rate at the last step as a fraction of `lr` (half-cosine decay; 1: constant).
    pub lr_final_fraction: f64,
    /// Mixed into the seed of every step (0 for `eg`, whose draws predate the other stages).
    pub salt: u64,
}

/// Consecutive non-finite steps before training counts as diverged.
pub const MAX_RETRIES: u64 = 20;

/// The seed of `step`'s draws (`retry` counts the non-finite redraws of the step).
pub(crate) fn step_seed(seed: u64, salt: u64, step: u64, retry: u64) -> u64 {
    seed ^ salt
        ^ step.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ retry.wrapping_mul(0xD1B5_4A32_D192_ED03)
}

/// FNV-1a of a stage name: the `salt` of stages other than `eg`.
pub fn name_salt(name: &str) -> u64 {
    ddc_core::hash::fnv1a(name.as_bytes())
}

/// Whether a step failed only because its loss was not finite (no update was made).
fn non_finite(e: &PipelineError) -> Option<&str> {
    match e {
        PipelineError::Stage(StageError::Batch(msg))
            if msg.contains("non-finite") || msg.contains("not finite") =>
        {
            Some(msg)
        }
        _ => None,
    }
}

/// Runs `stage` (already restored from its newest checkpoint, see [`restore_latest`]) to
/// `spec.iterations`: `step_fn(stage, rng)` draws its batch from `rng` and takes one optimiser
/// step. A step whose loss is not finite (see the module docs) is logged with
/// `skipped: true`, never checkpointed and redrawn with a new seed; [`MAX_RETRIES`] of them
/// in a row end the stage with an error. Any other error of `step_fn` ends the stage at once;
/// its newest checkpoint stays the resume point, and the steps logged after it are logged
/// again when the stage resumes. Checkpoints are written every `checkpoints.every` steps of
/// the run's config and after the last step, keeping the newest `checkpoints.keep`.
pub fn run_loop<S: LoopStage>(
    run: &RunDir,
    spec: LoopSpec,
    stage: &mut S,
    mut step_fn: impl FnMut(&mut S, &mut Rng) -> Result<StepOutcome, PipelineError>,
    progress: &mut dyn FnMut(&StageProgress),
) -> Result<StageSummary, PipelineError> {
    run_loop_prefetched(
        run,
        spec,
        stage,
        |rng| Ok(rng.clone()),
        |stage, mut rng| step_fn(stage, &mut rng),
        progress,
    )
}

/// [`run_loop`] with each step split into a draw and an update: `draw_fn(rng)` draws and
/// prepares the step's batch from the step's RNG (data only: images, network inputs), and
/// `step_fn(stage, batch)` takes the optimiser step on it. While step `s` updates the
/// networks on this thread, the batch of step `s + 1` is drawn on a second thread, so that
/// loading views and building motion inputs overlap the step instead of preceding it. The
/// draws depend only on their seeds, so the run is the one [`run_loop`] would make; a
/// redrawn (non-finite) step draws again on this thread.
pub fn run_loop_prefetched<S: LoopStage, D: Send>(
    run: &RunDir,
    spec: LoopSpec,
    stage: &mut S,
    draw_fn: impl Fn(&mut Rng) -> Result<D, PipelineError> + Sync,
    mut step_fn: impl FnMut(&mut S, D) -> Result<StepOutcome, PipelineError>,
    progress: &mut dyn FnMut(&StageProgress),
) -> Result<StageSummary, PipelineError> {
    let config = run.config();
    let root = run.checkpoint_dir(spec.name);
    // Steps a crashed session logged past its last checkpoint are run again.
    run.truncate_metrics(spec.name, stage.steps())?;
    let started = Instant::now();
    let mut summary = StageSummary {
        stage: spec.name,
        steps_run: 0,
        skipped: 0,
        first_loss: None,
        last_loss: None,
        seconds: 0.0,
        checkpoint: root.clone(),
        phases: Vec::new(),
    };
    crate::profile::take();
    let mut retry = 0u64;
    // The batch of the next step (retry 0), drawn while the current step ran.
    let mut prefetched: Option<(u64, Result<D, PipelineError>)> = None;
    let timed_draw = |step: u64, retry: u64| {
        let t0 = Instant::now();
        let d = draw_fn(&mut Rng::new(step_seed(
            config.seed,
            spec.salt,
            step,
            retry,
        )));
        (d, t0.elapsed())
    };
    while stage.steps() < spec.iterations {
        let step = stage.steps() + 1;
        // A function of the step alone, so a resumed stage continues the schedule.
        let lr = crate::run::config::lr_at(spec.lr, spec.lr_final_fraction, step, spec.iterations);
        stage.set_learning_rate(lr);
        let batch = match prefetched.take() {
            Some((s, d)) if s == step && retry == 0 => d,
            _ => {
                let (d, took) = timed_draw(step, retry);
                crate::profile::add("draw batch", took);
                d
            }
        };
        let next = (step < spec.iterations).then_some(step + 1);
        let (outcome, ahead) = std::thread::scope(|scope| {
            let ahead = next.map(|n| scope.spawn(move || (n, timed_draw(n, 0))));
            let outcome = batch.and_then(|b| step_fn(stage, b));
            let t0 = Instant::now();
            let ahead = ahead.and_then(|h| h.join().ok());
            crate::profile::add("wait for the next draw", t0.elapsed());
            (outcome, ahead)
        });
        if let Some((n, (d, took))) = ahead {
            crate::profile::add("draw batch (overlapped)", took);
            prefetched = Some((n, d));
        }
        let record = match outcome {
            Ok(out) => {
                retry = 0;
                summary.first_loss.get_or_insert(out.total);
                summary.last_loss = Some(out.total);
                summary.steps_run += 1;
                let secs = started.elapsed().as_secs_f64().max(1e-9);
                let rate = summary.steps_run as f64 / secs;
                let left = spec.iterations.saturating_sub(step) as f64 / rate;
                progress(&StageProgress {
                    stage: spec.name,
                    step,
                    total: spec.iterations,
                    loss: out.total,
                    terms: out.terms.clone(),
                    iters_per_sec: rate,
                    eta: Duration::try_from_secs_f64(left).ok(),
                });
                StepRecord {
                    stage: spec.name.into(),
                    step,
                    loss: Some(out.total as f64),
                    losses: out
                        .terms
                        .iter()
                        .map(|&(k, v)| (k.to_string(), v.is_finite().then_some(v as f64)))
                        .collect(),
                    lr,
                    iters_per_sec: rate,
                    skipped: false,
                }
            }
            // A non-finite loss: no update, logged, never checkpointed; the step is redrawn.
            Err(e) if non_finite(&e).is_some() => {
                eprintln!(
                    "warning: {} step {step}: {}; skipped",
                    spec.name,
                    non_finite(&e).unwrap_or_default()
                );
                summary.skipped += 1;
                retry += 1;
                if retry > MAX_RETRIES {
                    return Err(PipelineError::Invalid(format!(
                        "{} step {step}: {MAX_RETRIES} non-finite losses in a row; training diverged",
                        spec.name
                    )));
                }
                StepRecord {
                    stage: spec.name.into(),
                    step,
                    loss: None,
                    losses: BTreeMap::new(),
                    lr,
                    iters_per_sec: 0.0,
                    skipped: true,
                }
            }
            Err(e) => return Err(e),
        };
        crate::profile::phase("log", || run.append_metrics(&record))?;
        let last = stage.steps() >= spec.iterations;
        if !record.skipped && (step.is_multiple_of(config.checkpoints.every) || last) {
            summary.checkpoint = crate::profile::phase("checkpoint", || {
                save_checkpoint(stage, &root, step, config.checkpoints.keep)
            })?;
        }
    }
    summary.seconds = started.elapsed().as_secs_f64();
    summary.phases = crate::profile::take();
    if summary.steps_run > 0 {
        // A plot that cannot be drawn must not fail the stage it describes.
        if let Err(e) = plot_stage(run, spec.name) {
            eprintln!("warning: {} loss plot: {e}", spec.name);
        }
    }
    if let Some((_, dir)) = latest_checkpoint(&root)? {
        summary.checkpoint = dir;
    }
    Ok(summary)
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> PipelineError {
    PipelineError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Saves into [`checkpoint_path`] atomically (a temporary folder renamed into place) and keeps
/// the newest `keep` checkpoints. The folder naming and listing are `train`'s, so every stage
/// of a run has one checkpoint layout.
fn save_checkpoint<S: LoopStage>(
    stage: &S,
    root: &Path,
    step: u64,
    keep: usize,
) -> Result<PathBuf, PipelineError> {
    std::fs::create_dir_all(root).map_err(|e| io_err(root, e))?;
    let tmp = root.join(format!(".tmp_step_{step:08}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    stage.save(&tmp)?;
    crate::run::seal_checkpoint(&tmp)?;
    let dir = checkpoint_path(root, step);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::rename(&tmp, &dir).map_err(|e| io_err(&dir, e))?;
    let all = list_checkpoints(root)?;
    for (_, old) in all.iter().take(all.len().saturating_sub(keep.max(1))) {
        let _ = std::fs::remove_dir_all(old);
    }
    Ok(dir)
}

/// The newest complete and intact checkpoint under `root`, if any (a damaged newer one is
/// skipped with a warning: `crate::run::newest_intact_checkpoint`).
pub fn latest_checkpoint(root: &Path) -> Result<Option<(u64, PathBuf)>, PipelineError> {
    Ok(crate::run::newest_intact_checkpoint(root)?)
}

/// `stage` restored by `load` from the newest checkpoint of `name` in `run`, or as it is when
/// there is none: how every stage resumes.
pub fn restore_latest<S>(
    stage: S,
    run: &RunDir,
    name: &str,
    load: impl FnOnce(S, &Path) -> Result<S, StageError>,
) -> Result<S, PipelineError> {
    match latest_checkpoint(&run.checkpoint_dir(name))? {
        Some((_, dir)) => Ok(load(stage, &dir)?),
        None => Ok(stage),
    }
}

/// The newest checkpoint of `stage`, which must have finished `iterations` steps: what a
/// later stage builds on.
pub(crate) fn finished_checkpoint(
    run: &RunDir,
    stage: &str,
    iterations: u64,
) -> Result<PathBuf, PipelineError> {
    match latest_checkpoint(&run.checkpoint_dir(stage))? {
        Some((step, dir)) if step >= iterations => Ok(dir),
        Some((step, _)) => Err(PipelineError::Invalid(format!(
            "stage {stage} is at step {step} of {iterations}; finish it first \
             (ddc train --stage {stage} --resume)"
        ))),
        None => Err(PipelineError::Invalid(format!(
            "stage {stage} has no checkpoint in {}; train it first (ddc train --stage {stage})",
            run.root().display()
        ))),
    }
}

/// One step's draw: `batch` frames and up to `cameras` cameras of the training capture, every
/// (camera, frame) pair of them, and the pairs' views.
pub(crate) struct Draw {
    /// Indices into [`Capture::frames`].
    pub frames: Vec<usize>,
    /// `(camera, frame)` pairs, frame-major.
    pub pairs: Vec<(usize, usize)>,
    /// The view of each pair.
    pub views: Vec<View>,
}

impl Draw {
    /// Draws from `rng` (the draw order of stage `eg` since its first version).
    pub fn new(
        capture: &Capture,
        rng: &mut Rng,
        batch: usize,
        cameras: usize,
    ) -> Result<Draw, PipelineError> {
        let cams = cameras.min(capture.cameras().len());
        let sample = capture.sample(rng, batch, cams)?;
        let pairs: Vec<(usize, usize)> = sample
            .frames
            .iter()
            .flat_map(|&f| sample.cameras.iter().map(move |&c| (c, f)))
            .collect();
        let views = capture.views(&pairs)?;
        Ok(Draw {
            frames: sample.frames,
            pairs,
            views,
        })
    }

    /// Index into [`Self::frames`] of pair `i`'s frame.
    pub fn sample_of(&self, i: usize) -> usize {
        let f = self.pairs[i].1;
        self.frames.iter().position(|&x| x == f).unwrap_or(0)
    }

    /// The silhouette image (mask and distance) of every view, in view order.
    pub fn silhouettes(&self) -> Result<Vec<SilhouetteImage>, PipelineError> {
        let images = self
            .views
            .iter()
            .map(|v| silhouette_image(&v.mask, &v.distance));
        Ok(images.collect::<Result<Vec<_>, _>>()?)
    }

    /// The network inputs of every drawn frame (see `frame_inputs`): stage `eg`'s samples and
    /// each frame's M_delta `[N, 3(F+1)]`.
    pub fn inputs(
        &self,
        capture: &Capture,
        inputs: &MotionInputs,
        character: &Character,
    ) -> Result<(Vec<EgSample>, Vec<Vec<f32>>), PipelineError> {
        let both = self
            .frames
            .iter()
            .map(|&f| frame_inputs(capture, inputs, character, f));
        Ok(both.collect::<Result<Vec<_>, _>>()?.into_iter().unzip())
    }
}
