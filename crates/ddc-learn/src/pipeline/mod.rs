//! The geometry pipeline end to end on a capture folder: train stage `eg` into a run folder
//! (resumable, metrics, checkpoints, plot) and evaluate silhouettes on the four splits
//! train/test motion × train/test camera. Ground truth is never read here.

mod eval;
mod train_eg;

pub use eval::{evaluate_silhouettes, EvalRow, EvalSplit, Method};
pub use train_eg::{train_eg, EgProgress, EgSummary};

use crate::capture::CaptureError;
use crate::stages::StageError;
use crate::train::TrainError;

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
