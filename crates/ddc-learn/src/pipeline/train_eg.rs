//! Stage `eg` on a capture: EGNet trained with L_sil + L_arap (paper Sec. 3.3.4).

use super::{motion_inputs, PipelineError};
use crate::capture::{Capture, LoadOptions, Rng};
use crate::nets::SagcnConfig;
use crate::stages::{silhouette_image, EgBatch, EgConfig, EgSample, EgView, StageEg, StageError};
use crate::train::checkpoint::checkpoint_path;
use crate::train::{list_checkpoints, plot_stage, RunDir, StepRecord, TrainConfig};
use burn::tensor::Device;
use ddc_core::glam::Vec3;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One progress report: `step` of `total`, the step's losses and the speed.
#[derive(Debug, Clone, Copy)]
pub struct EgProgress {
    pub step: u64,
    pub total: u64,
    pub loss: f32,
    pub silhouette: f32,
    pub arap: f32,
    pub iters_per_sec: f64,
}

/// What a finished (or resumed-and-finished) stage `eg` did.
#[derive(Debug, Clone)]
pub struct EgSummary {
    /// Steps taken in this call (0 when the stage was already complete).
    pub steps_run: u64,
    /// Steps skipped because the loss was not finite.
    pub skipped: u64,
    /// Loss of the first and the last step of this call.
    pub first_loss: Option<f32>,
    pub last_loss: Option<f32>,
    /// The final checkpoint folder.
    pub checkpoint: PathBuf,
}

/// `eg` stage configuration from the run's config (the paper's weights, the preset's lr).
///
/// EGNet's output layer starts near zero (`output_gain = 1e-3`), so training starts at the
/// skinned template (A ≈ T ≈ 0) and the silhouette loss only ever has to improve on skinning;
/// with a random output layer the first deformations are noise that ARAP and the silhouette
/// take hundreds of steps to undo.
pub fn eg_config(config: &TrainConfig) -> EgConfig {
    EgConfig {
        net: SagcnConfig {
            output_gain: 1e-3,
            ..SagcnConfig::egnet(2)
        },
        learning_rate: config.egnet.lr,
        silhouette_weight: config.egnet.weights.silhouette as f32,
        arap_weight: config.egnet.weights.arap as f32,
        ..EgConfig::default()
    }
}

/// Opens the capture's training split at the run's resolution, distances cached in the run.
pub fn open_training_capture(data: &Path, run: &RunDir) -> Result<Capture, PipelineError> {
    let options = LoadOptions {
        resolution: Some(run.config().data.resolution),
        cache_dir: Some(run.cache_dir()),
        ..LoadOptions::default()
    };
    Ok(Capture::open(data, &options)?)
}

/// Builds stage `eg` for the capture's character and restores the newest checkpoint of `run`.
pub fn load_stage_eg(capture: &Capture, run: &RunDir) -> Result<StageEg, PipelineError> {
    let character = capture.load_character(&ddc_character::load::LoadOptions::default())?;
    let device = Device::flex().autodiff();
    let stage = StageEg::new(character, eg_config(run.config()), &device)?;
    match latest_checkpoint(&run.checkpoint_dir("eg"))? {
        Some((_, dir)) => Ok(stage.load(&dir)?),
        None => Ok(stage),
    }
}

/// Trains stage `eg` of `run` on the capture at `data`, resuming from the newest checkpoint.
/// Each step draws its frames and cameras from an RNG seeded by (run seed, step), so a resumed
/// run draws exactly what an uninterrupted one would.
pub fn train_eg(
    data: &Path,
    run: &RunDir,
    progress: &mut dyn FnMut(EgProgress),
) -> Result<EgSummary, PipelineError> {
    let config = run.config().clone();
    let capture = open_training_capture(data, run)?;
    let mut stage = load_stage_eg(&capture, run)?;
    let inputs = motion_inputs(stage.character())?;
    let total = config.egnet.iterations;
    let cams = config.data.cameras_per_step.min(capture.cameras().len());
    let ckpt_root = run.checkpoint_dir("eg");
    let started = Instant::now();
    let mut summary = EgSummary {
        steps_run: 0,
        skipped: 0,
        first_loss: None,
        last_loss: None,
        checkpoint: ckpt_root.clone(),
    };
    // Consecutive non-finite steps redraw their batch (`retry` enters the seed); too many in a
    // row means training diverged.
    let mut retry = 0u64;
    while stage.steps() < total {
        let step = stage.steps() + 1;
        let seed = config.seed
            ^ step.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ retry.wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut rng = Rng::new(seed);
        let sample = capture.sample(&mut rng, config.egnet.batch_size, cams)?;
        let pairs: Vec<(usize, usize)> = sample
            .frames
            .iter()
            .flat_map(|&f| sample.cameras.iter().map(move |&c| (c, f)))
            .collect();
        let views = capture.views(&pairs)?;
        let images = views
            .iter()
            .map(|v| silhouette_image(&v.mask, &v.distance))
            .collect::<Result<Vec<_>, _>>()?;
        let mut samples = Vec::with_capacity(sample.frames.len());
        for &f in &sample.frames {
            let window = capture.window(f)?;
            let frames = window.dofs.to_vec();
            let (eg, _) = inputs.geometry(stage.character(), &frames, frames.len() - 1)?;
            samples.push(EgSample {
                features: eg,
                dofs: window.dofs[2].clone(),
                z: Vec3::ZERO,
            });
        }
        let batch_views = pairs
            .iter()
            .zip(&images)
            .map(|(&(c, f), image)| EgView {
                camera: &capture.cameras()[c].camera,
                sample: sample.frames.iter().position(|&x| x == f).unwrap_or(0),
                image,
            })
            .collect();
        let batch = EgBatch {
            samples,
            views: batch_views,
        };
        let record = match stage.step(&batch) {
            Ok(l) => {
                retry = 0;
                summary.first_loss.get_or_insert(l.total);
                summary.last_loss = Some(l.total);
                summary.steps_run += 1;
                let rate = summary.steps_run as f64 / started.elapsed().as_secs_f64().max(1e-9);
                progress(EgProgress {
                    step,
                    total,
                    loss: l.total,
                    silhouette: l.silhouette,
                    arap: l.arap,
                    iters_per_sec: rate,
                });
                let mut terms = BTreeMap::new();
                terms.insert("silhouette".into(), Some(l.silhouette as f64));
                terms.insert("model_to_data".into(), Some(l.model_to_data as f64));
                terms.insert("data_to_model".into(), Some(l.data_to_model as f64));
                terms.insert("arap".into(), Some(l.arap as f64));
                StepRecord {
                    stage: "eg".into(),
                    step,
                    loss: Some(l.total as f64),
                    losses: terms,
                    lr: config.egnet.lr,
                    iters_per_sec: rate,
                    skipped: false,
                }
            }
            // A non-finite loss: no update, logged, never checkpointed; the step is redrawn.
            Err(StageError::Batch(msg)) if msg.starts_with("non-finite") => {
                eprintln!("warning: eg step {step}: {msg}; skipped");
                summary.skipped += 1;
                retry += 1;
                if retry > 20 {
                    return Err(PipelineError::Invalid(format!(
                        "eg step {step}: 20 non-finite losses in a row; training diverged"
                    )));
                }
                StepRecord {
                    stage: "eg".into(),
                    step,
                    loss: None,
                    losses: BTreeMap::new(),
                    lr: config.egnet.lr,
                    iters_per_sec: 0.0,
                    skipped: true,
                }
            }
            Err(e) => return Err(e.into()),
        };
        run.append_metrics(&record)?;
        let last = stage.steps() >= total;
        if !record.skipped && (step % config.checkpoints.every == 0 || last) {
            summary.checkpoint =
                save_checkpoint(&stage, &ckpt_root, step, config.checkpoints.keep)?;
        }
    }
    if summary.steps_run > 0 {
        plot_stage(run, "eg")?;
    }
    if let Some((_, dir)) = latest_checkpoint(&ckpt_root)? {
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
fn save_checkpoint(
    stage: &StageEg,
    root: &Path,
    step: u64,
    keep: usize,
) -> Result<PathBuf, PipelineError> {
    std::fs::create_dir_all(root).map_err(|e| io_err(root, e))?;
    let tmp = root.join(format!(".tmp_step_{step:08}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    stage.save(&tmp)?;
    let dir = checkpoint_path(root, step);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::rename(&tmp, &dir).map_err(|e| io_err(&dir, e))?;
    let all = list_checkpoints(root)?;
    for (_, old) in all.iter().take(all.len().saturating_sub(keep.max(1))) {
        let _ = std::fs::remove_dir_all(old);
    }
    Ok(dir)
}

/// The newest complete checkpoint under `root`, if any.
pub fn latest_checkpoint(root: &Path) -> Result<Option<(u64, PathBuf)>, PipelineError> {
    Ok(list_checkpoints(root)?.pop())
}
