//! The geometry pipeline end to end on a capture folder: train the stages `eg` (EGNet),
//! `light` (SH lighting per camera) and `delta` (DeltaNet) into a run folder (resumable,
//! metrics, checkpoints, plots; [`stage_loop`] is their shared loop) and evaluate on the four
//! splits train/test motion × train/test camera ([`eval`]). Training never reads the
//! capture's ground truth; only the evaluation module [`ground_truth`] does.

pub mod eval;
pub mod ground_truth;
mod stage_loop;
mod train_delta;
mod train_eg;
mod train_light;

pub use eval::{evaluate, EvalRow, EvalSplit, Method, VertexError};
pub use stage_loop::{latest_checkpoint, StageProgress, StageSummary};
pub use train_delta::{delta_config, train_delta};
pub use train_eg::{eg_config, train_eg};
pub use train_light::{light_config, train_light};

use crate::capture::CaptureError;
use crate::stages::StageError;
use crate::train::TrainError;

/// A stage's training function: capture folder, run folder, progress callback.
pub type TrainFn = fn(
    &std::path::Path,
    &crate::train::RunDir,
    &mut dyn FnMut(&StageProgress),
) -> Result<StageSummary, PipelineError>;

/// The geometry stages in training order.
pub const STAGES: [&str; 3] = ["eg", "light", "delta"];

/// The training function and iteration count of stage `name` (`eg`, `light` or `delta`).
pub fn trainer(name: &str, config: &crate::train::TrainConfig) -> Option<(TrainFn, u64)> {
    Some(match name {
        "eg" => (train_eg as TrainFn, config.egnet.iterations),
        "light" => (train_light, config.lighting.iterations),
        "delta" => (train_delta, config.deltanet.iterations),
        _ => return None,
    })
}

/// Why the pipeline stopped.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Capture(#[from] CaptureError),
    #[error(transparent)]
    Stage(#[from] StageError),
    #[error(transparent)]
    Train(#[from] TrainError),
    #[error(transparent)]
    Motion(#[from] ddc_motion::MotionError),
    #[error(transparent)]
    Character(#[from] ddc_character::CharacterError),
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{0}")]
    Invalid(String),
}

/// The network inputs used by every geometry stage: F = 2 frames before, the paper's
/// normalisation (ẑ_t = 0, α̂_y,t = 0) and the default feature encoding of `ddc-motion`.
pub(crate) fn motion_inputs(
    character: &ddc_character::Character,
) -> Result<ddc_motion::MotionInputs, PipelineError> {
    Ok(ddc_motion::MotionInputs::new(
        character,
        2,
        ddc_motion::FeatureConfig::default(),
        ddc_motion::NormaliseConfig::default(),
    )?)
}

/// The inputs of frame `frame` of `capture`: stage `eg`'s sample (M_eg of the motion window,
/// the current DOFs, z = 0) and M_delta `[N, 3(F+1)]`.
pub(crate) fn frame_inputs(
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

/// `[B, R, 3]` as `B` lists of `R` points (detached).
pub(crate) fn point_rows(
    t: burn::tensor::Tensor<3>,
) -> Result<Vec<Vec<ddc_core::glam::Vec3>>, PipelineError> {
    let r = t.dims()[1].max(1);
    let points = crate::stages::eg::detached_points(t)?;
    Ok(points.chunks(r).map(<[_]>::to_vec).collect())
}
