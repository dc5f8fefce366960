//! Stage `delta` on a capture: DeltaNet's per-vertex displacements on top of the frozen,
//! finished EGNet, supervised by the chroma loss (static texture, fitted lighting), the
//! silhouette loss and the Laplacian against V_co (paper Sec. 3.5).

use super::stage_loop::{
    name_salt, restore_latest, run_loop_prefetched, Draw, LoopSpec, StepOutcome,
};
use super::train_eg::open_training_capture;
use super::train_light::{finished_stage_eg, fitted_lighting};
use super::{
    input_standardisation, motion_inputs, point_rows, NetInput, PipelineError, StageProgress,
    StageSummary,
};
use crate::capture::{Capture, Rng};
use crate::run::{RunDir, TrainConfig};
use crate::stages::{
    DeltaBatch, DeltaConfig, DeltaSample, DeltaView, EgSample, StageDelta, StageEg,
};
use ddc_learn::losses::SilhouetteImage;
use ddc_learn::nets::SagcnConfig;
use std::path::Path;

/// `delta` stage configuration from the run's config: the `[deltanet]` learning rate and
/// weights (`chroma = 0.0` trains a silhouette-only DeltaNet). DeltaNet's output layer starts
/// near zero (`output_gain = 1e-3`), so training starts at V_fi ≈ V_co, as stage `eg` starts
/// at skinning.
pub fn delta_config(config: &TrainConfig) -> DeltaConfig {
    // The config's chroma weight is the paper's, for 0–255 colours; ours are 0–1.
    const CHROMA_SCALE: f64 = 255.0 * 255.0;
    let w = &config.deltanet.weights;
    DeltaConfig {
        net: SagcnConfig {
            output_gain: 1e-3,
            ..SagcnConfig::deltanet(2)
        },
        learning_rate: config.deltanet.lr,
        chroma_weight: (w.chroma * CHROMA_SCALE) as f32,
        silhouette_weight: w.silhouette as f32,
        laplacian_weight: w.laplacian as f32,
        displacement_weight: w.displacement as f32,
        ..DeltaConfig::default()
    }
}

/// Builds stage `delta` with the lighting table (training cameras) and restores the newest
/// checkpoint of `run`.
pub fn load_stage_delta(
    capture: &Capture,
    run: &RunDir,
    lighting: &[[f32; 27]],
) -> Result<StageDelta, PipelineError> {
    let character = capture.load_character(&ddc_character::load::LoadOptions::default())?;
    let device = super::seeded_device(run, "delta");
    let stage = StageDelta::new(character, delta_config(run.config()), lighting, &device)?;
    restore_latest(stage, run, "delta", StageDelta::load)
}

/// DeltaNet's samples for stage `eg`'s samples and their M_delta: EGNet's A, T attached.
pub fn delta_samples(
    eg: &StageEg,
    samples: Vec<EgSample>,
    features: Vec<Vec<f32>>,
) -> Result<Vec<DeltaSample>, PipelineError> {
    let (a, t) = eg.predict(&samples)?;
    let (a, t) = (point_rows(a)?, point_rows(t)?);
    Ok(samples
        .into_iter()
        .zip(features)
        .zip(a.into_iter().zip(t))
        .map(|((s, features), (a, t))| DeltaSample {
            features,
            dofs: s.dofs,
            z: s.z,
            a,
            t,
        })
        .collect())
}

/// Trains stage `delta` of `run` (after `eg` and `light`), resuming from the newest
/// checkpoint; each step draws `deltanet.batch_size` frames and up to
/// `data.cameras_per_step` cameras from an RNG seeded by (run seed, stage, step).
pub fn train_delta(
    data: &Path,
    run: &RunDir,
    progress: &mut dyn FnMut(&StageProgress),
) -> Result<StageSummary, PipelineError> {
    let config = run.config().clone();
    let capture = open_training_capture(data, run)?;
    let eg = finished_stage_eg(&capture, run)?;
    let lighting = fitted_lighting(run)?;
    let inputs = motion_inputs(eg.character(), &config.inputs)?;
    let mut stage = load_stage_delta(&capture, run, &lighting)?;
    if config.inputs.standardise_delta && stage.steps() == 0 {
        let s = input_standardisation(&capture, &inputs, eg.character(), NetInput::Delta)?;
        stage.set_input_standardisation(Some(s))?;
    }
    let spec = LoopSpec {
        name: "delta",
        iterations: config.deltanet.iterations,
        lr: config.deltanet.lr,
        lr_final_fraction: config.deltanet.lr_final_fraction,
        salt: name_salt("delta"),
    };
    let character = eg.character().clone();
    // Drawn on the prefetch thread: the views (images, masks), their silhouettes and the
    // frames' network inputs.
    let draw = |rng: &mut Rng| {
        let draw = Draw::new(
            &capture,
            rng,
            config.deltanet.batch_size,
            config.data.cameras_per_step,
        )?;
        let silhouettes = draw.silhouettes()?;
        let (samples, features) = draw.inputs(&capture, &inputs, &character)?;
        Ok((draw, silhouettes, samples, features))
    };
    let step =
        |stage: &mut StageDelta,
         (draw, silhouettes, samples, features): (Draw, Vec<SilhouetteImage>, _, _)| {
            let samples = delta_samples(&eg, samples, features)?;
            let views = (draw.pairs.iter().zip(&draw.views).zip(&silhouettes))
                .enumerate()
                .map(|(i, ((&(c, _), view), silhouette))| DeltaView {
                    camera_index: c,
                    camera: &capture.cameras()[c].camera,
                    sample: draw.sample_of(i),
                    silhouette,
                    image: &view.image,
                })
                .collect();
            let l = stage.step(&DeltaBatch { samples, views })?;
            Ok(StepOutcome {
                total: l.total,
                terms: vec![
                    ("chroma", l.chroma),
                    ("silhouette", l.silhouette),
                    ("laplacian", l.laplacian),
                    ("displacement", l.displacement),
                ],
            })
        };
    run_loop_prefetched(run, spec, &mut stage, draw, step, progress)
}
