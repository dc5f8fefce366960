//! Stage `eg` on a capture: EGNet trained with L_sil + L_arap (paper Sec. 3.3.4).

use super::stage_loop::{restore_latest, run_loop_prefetched, Draw, LoopSpec, StepOutcome};
use super::{
    input_standardisation, motion_inputs, NetInput, PipelineError, StageProgress, StageSummary,
};
use crate::capture::{Capture, LoadOptions, Rng};
use crate::run::{RunDir, TrainConfig};
use crate::stages::{EgBatch, EgConfig, EgView, StageEg};
use ddc_learn::losses::SilhouetteImage;
use ddc_learn::nets::SagcnConfig;
use std::path::{Path, PathBuf};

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
        rigid_weight: config.egnet.weights.rigid as f32,
        ..EgConfig::default()
    }
}

/// Opens the capture's training split at the run's resolution, distances cached in the run.
pub fn open_training_capture(data: &Path, run: &RunDir) -> Result<Capture, PipelineError> {
    Ok(Capture::open(data, &run_capture_options(run))?)
}

/// The capture folder of `run`: `data` when given, else the one its config names. Error: a
/// run that names none and no `data`.
pub fn run_capture_dir(run: &RunDir, data: Option<&Path>) -> Result<PathBuf, PipelineError> {
    match data {
        Some(d) => Ok(d.to_path_buf()),
        None if !run.config().data.capture.is_empty() => {
            Ok(PathBuf::from(&run.config().data.capture))
        }
        None => Err(PipelineError::Invalid(format!(
            "{}: the run does not name its capture: give --data",
            run.root().display()
        ))),
    }
}

/// How `run` opens its capture: at the run's resolution, with its cache, with the run's
/// guard flag (`allow_outside_capture`); the training split. Evaluation changes only the
/// split, so every split is opened as training opened it.
pub fn run_capture_options(run: &RunDir) -> LoadOptions {
    LoadOptions {
        resolution: Some(run.config().data.resolution),
        cache_dir: Some(run.cache_dir()),
        allow_outside_capture: run.config().data.allow_outside_capture,
        ..LoadOptions::default()
    }
}

/// Builds stage `eg` for the capture's character and restores the newest checkpoint of `run`.
pub fn load_stage_eg(capture: &Capture, run: &RunDir) -> Result<StageEg, PipelineError> {
    let character = capture.load_character(&ddc_character::load::LoadOptions::default())?;
    let device = super::seeded_device(run, "eg");
    let stage = StageEg::new(character, eg_config(run.config()), &device)?;
    restore_latest(stage, run, "eg", StageEg::load)
}

/// Trains stage `eg` of `run` on the capture at `data`, resuming from the newest checkpoint.
/// Each step draws its frames and cameras from an RNG seeded by (run seed, step), so a resumed
/// run draws exactly what an uninterrupted one would.
pub fn train_eg(
    data: &Path,
    run: &RunDir,
    progress: &mut dyn FnMut(&StageProgress),
) -> Result<StageSummary, PipelineError> {
    let config = run.config().clone();
    let capture = open_training_capture(data, run)?;
    let mut stage = load_stage_eg(&capture, run)?;
    let inputs = motion_inputs(stage.character(), &config.inputs)?;
    if config.inputs.standardise && stage.steps() == 0 {
        let s = input_standardisation(&capture, &inputs, stage.character(), NetInput::Eg)?;
        stage.set_input_standardisation(Some(s))?;
    }
    let spec = LoopSpec {
        name: "eg",
        iterations: config.egnet.iterations,
        lr: config.egnet.lr,
        lr_final_fraction: config.egnet.lr_final_fraction,
        salt: 0,
    };
    let character = stage.character().clone();
    // Drawn on the prefetch thread: the views' silhouettes and the frames' network inputs.
    let draw = |rng: &mut Rng| {
        let draw = Draw::new(
            &capture,
            rng,
            config.egnet.batch_size,
            config.data.cameras_per_step,
        )?;
        let images = draw.silhouettes()?;
        let (samples, _) = draw.inputs(&capture, &inputs, &character)?;
        Ok((draw, images, samples))
    };
    let step = |stage: &mut StageEg, (draw, images, samples): (Draw, Vec<SilhouetteImage>, _)| {
        let views = draw
            .pairs
            .iter()
            .zip(&images)
            .enumerate()
            .map(|(i, (&(c, _), image))| EgView {
                camera: &capture.cameras()[c].camera,
                sample: draw.sample_of(i),
                image,
            })
            .collect();
        let l = stage.step(&EgBatch { samples, views })?;
        Ok(StepOutcome {
            total: l.total,
            terms: vec![
                ("silhouette", l.silhouette),
                ("model_to_data", l.model_to_data),
                ("data_to_model", l.data_to_model),
                ("arap", l.arap),
                ("rigid", l.rigid),
            ],
        })
    };
    run_loop_prefetched(run, spec, &mut stage, draw, step, progress)
}
