//! Stage `light` on a capture: 27 SH coefficients per training camera fitted so that the
//! static texture on the finished stage-`eg` geometry V_co matches the images (paper
//! Sec. 3.4, Eq. 13, `eq:losslight`).

use super::stage_loop::{
    finished_checkpoint, latest_checkpoint, name_salt, restore_latest, run_loop_prefetched, Draw,
    LoopSpec, StepOutcome,
};
use super::train_eg::{load_stage_eg, open_training_capture};
use super::{motion_inputs, point_rows, PipelineError, StageProgress, StageSummary};
use crate::capture::{Capture, Rng};
use crate::run::{RunDir, TrainConfig};
use crate::stages::{EgSample, LightBatch, LightConfig, LightView, StageEg, StageLight};
use std::path::Path;

/// `light` stage configuration from the run's config.
pub fn light_config(config: &TrainConfig) -> LightConfig {
    LightConfig {
        learning_rate: config.lighting.lr,
    }
}

/// Stage `eg` restored from its finished checkpoint: the frozen geometry of the later stages,
/// its parameters untracked ([`StageEg::untracked`]) so that evaluating it every step leaves
/// nothing in the autodiff graph.
pub fn finished_stage_eg(capture: &Capture, run: &RunDir) -> Result<StageEg, PipelineError> {
    finished_checkpoint(run, "eg", run.config().egnet.iterations)?;
    Ok(load_stage_eg(capture, run)?.untracked())
}

/// Builds stage `light` for the capture's training cameras and restores the newest checkpoint
/// of `run`.
pub fn load_stage_light(capture: &Capture, run: &RunDir) -> Result<StageLight, PipelineError> {
    let character = capture.load_character(&ddc_character::load::LoadOptions::default())?;
    let texture = character.texture.as_ref().ok_or_else(|| {
        PipelineError::Invalid("the capture's character has no static texture".into())
    })?;
    let device = super::seeded_device(run, "light");
    let stage = StageLight::new(
        character.mesh.clone(),
        texture,
        capture.cameras().len(),
        light_config(run.config()),
        &device,
    )?;
    restore_latest(stage, run, "light", StageLight::load)
}

/// Trains stage `light` of `run` (after `eg`), resuming from the newest checkpoint; each step
/// draws `lighting.batch_size` frames and up to `data.cameras_per_step` cameras from an RNG
/// seeded by (run seed, stage, step).
pub fn train_light(
    data: &Path,
    run: &RunDir,
    progress: &mut dyn FnMut(&StageProgress),
) -> Result<StageSummary, PipelineError> {
    let config = run.config().clone();
    let capture = open_training_capture(data, run)?;
    let eg = finished_stage_eg(&capture, run)?;
    let inputs = motion_inputs(eg.character(), &config.inputs)?;
    let mut stage = load_stage_light(&capture, run)?;
    let spec = LoopSpec {
        name: "light",
        iterations: config.lighting.iterations,
        lr: config.lighting.lr,
        lr_final_fraction: config.lighting.lr_final_fraction,
        salt: name_salt("light"),
    };
    let character = eg.character().clone();
    // Drawn on the prefetch thread: the views and the frames' network inputs.
    let draw = |rng: &mut Rng| {
        let draw = Draw::new(
            &capture,
            rng,
            config.lighting.batch_size,
            config.data.cameras_per_step,
        )?;
        let (samples, _) = draw.inputs(&capture, &inputs, &character)?;
        Ok((draw, samples))
    };
    let step = |stage: &mut StageLight, (draw, samples): (Draw, Vec<EgSample>)| {
        let frames = point_rows(eg.coarse_vertices(&samples)?)?;
        let views = draw
            .pairs
            .iter()
            .zip(&draw.views)
            .enumerate()
            .map(|(i, (&(c, _), view))| LightView {
                camera_index: c,
                camera: &capture.cameras()[c].camera,
                frame: draw.sample_of(i),
                image: &view.image,
            })
            .collect();
        let l = stage.step(&LightBatch { frames, views })?;
        Ok(StepOutcome {
            total: l.lighting,
            terms: vec![("lighting", l.lighting)],
        })
    };
    run_loop_prefetched(run, spec, &mut stage, draw, step, progress)
}

/// The fitted lighting table `[C][27]` (training cameras) of `run`'s finished stage `light`,
/// read from the checkpoint's `lighting.json`.
pub fn fitted_lighting(run: &RunDir) -> Result<Vec<[f32; 27]>, PipelineError> {
    let dir = finished_checkpoint(run, "light", run.config().lighting.iterations)?;
    read_lighting(&dir)
}

/// The newest lighting table of `run`, finished or not (`None` without a light checkpoint).
pub fn latest_lighting(run: &RunDir) -> Result<Option<Vec<[f32; 27]>>, PipelineError> {
    match latest_checkpoint(&run.checkpoint_dir("light"))? {
        Some((_, dir)) => Ok(Some(read_lighting(&dir)?)),
        None => Ok(None),
    }
}

fn read_lighting(dir: &Path) -> Result<Vec<[f32; 27]>, PipelineError> {
    let path = dir.join("lighting.json");
    let err = |m: String| PipelineError::Io {
        path: path.display().to_string(),
        message: m,
    };
    let text = std::fs::read_to_string(&path).map_err(|e| err(e.to_string()))?;
    let rows: Vec<Vec<f32>> = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
    rows.iter()
        .map(|r| {
            <[f32; 27]>::try_from(r.as_slice())
                .map_err(|_| err(format!("a row of {} coefficients, want 27", r.len())))
        })
        .collect()
}
