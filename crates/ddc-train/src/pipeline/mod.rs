//! The pipeline's training half on a capture folder: train the stages `eg` (EGNet),
//! `light` (SH lighting per camera), `delta` (DeltaNet) and `tex` (TexNet) into a run folder (resumable,
//! metrics, checkpoints, plots; [`stage_loop`] is their one loop), and the helpers that
//! restore trained stages and build network inputs for later readers (the evaluation in
//! `ddc-eval`). Training never reads the capture's ground truth: every file goes through the
//! capture's path guard, and this crate does not depend on the ground-truth format.

mod shipped;
pub mod stage_loop;
mod train_delta;
mod train_eg;
mod train_light;
mod train_tex;

pub use shipped::{trained_standardisation, trained_weights, TrainedWeights};
pub use stage_loop::{latest_checkpoint, StageProgress, StageSummary};
pub use train_delta::{delta_config, delta_samples, load_stage_delta, train_delta};
pub use train_eg::{
    eg_config, load_stage_eg, open_training_capture, run_capture_dir, run_capture_options, train_eg,
};
pub use train_light::{
    finished_stage_eg, fitted_lighting, latest_lighting, light_config, load_stage_light,
    train_light,
};
pub use train_tex::{
    frozen_geometry, load_stage_tex, tex_config, tex_input, texnet_arch, train_tex, trained_texnet,
    FrozenGeometry,
};

use crate::capture::CaptureError;
use crate::run::TrainError;
use crate::stages::StageError;

/// A stage's training function: capture folder, run folder, progress callback.
pub type TrainFn = fn(
    &std::path::Path,
    &crate::run::RunDir,
    &mut dyn FnMut(&StageProgress),
) -> Result<StageSummary, PipelineError>;

/// The stages in training order: the geometry (`eg`, `light`, `delta`), then the texture.
pub const STAGES: [&str; 4] = ["eg", "light", "delta", "tex"];

/// The training function and iteration count of stage `name` (`eg`, `light`, `delta` or
/// `tex`).
pub fn trainer(name: &str, config: &crate::run::TrainConfig) -> Option<(TrainFn, u64)> {
    Some(match name {
        "eg" => (train_eg as TrainFn, config.egnet.iterations),
        "light" => (train_light, config.lighting.iterations),
        "delta" => (train_delta, config.deltanet.iterations),
        "tex" => (train_tex, config.texnet.iterations),
        _ => return None,
    })
}

/// Why the pipeline stopped.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The capture could not be read.
    #[error(transparent)]
    Capture(#[from] CaptureError),
    /// A stage rejected its input or failed to save or load a checkpoint.
    #[error(transparent)]
    Stage(#[from] StageError),
    /// The run folder could not be read or written.
    #[error(transparent)]
    Train(#[from] TrainError),
    /// The motion inputs could not be built.
    #[error(transparent)]
    Motion(#[from] ddc_motion::MotionError),
    /// The character rejected its input.
    #[error(transparent)]
    Character(#[from] ddc_character::CharacterError),
    /// The geometry runtime rejected its weights or input.
    #[error(transparent)]
    Runtime(#[from] ddc_runtime::RuntimeError),
    /// A file of a run could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The run is not in a state the call can work with (a stage not trained, divergence).
    #[error("{0}")]
    Invalid(String),
}

/// The network inputs used by every geometry stage: F = 2 frames before, the paper's
/// normalisation (ẑ_t = 0, α̂_y,t = 0) with the run's translation frame, and the default
/// feature encoding of `ddc-motion`.
pub fn motion_inputs(
    character: &ddc_character::Character,
    inputs: &crate::run::InputConfig,
) -> Result<ddc_motion::MotionInputs, PipelineError> {
    Ok(ddc_motion::MotionInputs::new(
        character,
        2,
        ddc_motion::FeatureConfig::default(),
        inputs.normalise(),
    )?)
}

/// The inputs of frame `frame` of `capture`: stage `eg`'s sample (M_eg of the motion window,
/// the current DOFs, z = 0) and M_delta `[N, 3(F+1)]`.
pub fn frame_inputs(
    capture: &crate::capture::Capture,
    inputs: &ddc_motion::MotionInputs,
    character: &ddc_character::Character,
    frame: usize,
) -> Result<(crate::stages::EgSample, Vec<f32>), PipelineError> {
    let window = capture.window(frame)?;
    let frames = window.dofs.to_vec();
    let (eg, delta) = inputs.geometry(character, &frames, frames.len() - 1)?;
    let [_, _, dofs] = window.dofs;
    Ok((
        crate::stages::EgSample {
            features: eg,
            dofs,
            z: ddc_core::glam::Vec3::ZERO,
        },
        delta,
    ))
}

/// Which network's input [`input_standardisation`] is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NetInput {
    /// EGNet's M_eg `[K, 6(F+1)]`.
    Eg,
    /// DeltaNet's M_delta `[N, 3(F+1)]`.
    Delta,
}

/// μ and σ of a network's input over every frame of `capture` (the training split), per node
/// and feature (`ddc_sagc::InputStandardisation::of`).
pub fn input_standardisation(
    capture: &crate::capture::Capture,
    inputs: &ddc_motion::MotionInputs,
    character: &ddc_character::Character,
    net: NetInput,
) -> Result<ddc_sagc::InputStandardisation, PipelineError> {
    use rayon::prelude::*;
    let features = (0..capture.frames().len())
        .into_par_iter()
        .map(|f| {
            let (eg, delta) = frame_inputs(capture, inputs, character, f)?;
            Ok(match net {
                NetInput::Eg => eg.features,
                NetInput::Delta => delta,
            })
        })
        .collect::<Result<Vec<_>, PipelineError>>()?;
    let nodes = match net {
        NetInput::Eg => character.graph.node_count(),
        NetInput::Delta => character.vertex_count(),
    };
    let per_node = features.first().map_or(0, |f| f.len() / nodes.max(1));
    ddc_sagc::InputStandardisation::of(&features, per_node)
        .map_err(|e| PipelineError::Invalid(format!("{net:?} input standardisation: {e}")))
}

/// `t: [B, R, 3]` as `B` lists of `R` points (detached).
pub fn point_rows(
    t: burn::tensor::Tensor<3>,
) -> Result<Vec<Vec<ddc_core::glam::Vec3>>, PipelineError> {
    let r = t.dims()[1].max(1);
    let points = crate::stages::eg::detached_points(t)?;
    Ok(points.chunks(r).map(<[_]>::to_vec).collect())
}

/// The autodiff device a stage is built on, with burn's random generator seeded by the run's
/// seed and the stage's name: a fresh network starts from the same weights in every run with
/// that seed (burn-flex's generator is process-global, so stages are built one at a time).
pub(crate) fn seeded_device(run: &crate::run::RunDir, stage: &str) -> burn::tensor::Device {
    let device = burn::tensor::Device::flex().autodiff();
    device.seed(run.config().seed ^ stage_loop::name_salt(stage));
    device
}
