//! The typed error of the evaluation.

use ddc_train::capture::CaptureError;
use ddc_train::pipeline::PipelineError;
use ddc_train::stages::StageError;

/// Why an evaluation stopped.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The run could not be read, or a trained stage restored.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// The capture could not be read.
    #[error(transparent)]
    Capture(#[from] CaptureError),
    /// A trained stage rejected its input.
    #[error(transparent)]
    Stage(#[from] StageError),
    /// The character rejected its input.
    #[error(transparent)]
    Character(#[from] ddc_character::CharacterError),
    /// The capture's ground truth could not be read.
    #[error(transparent)]
    GroundTruth(#[from] ddc_groundtruth::GroundTruthError),
    /// A metric rejected its images (sizes that disagree).
    #[error(transparent)]
    Render(#[from] ddc_render::RenderError),
    /// The runtime rejected the trained networks or a frame.
    #[error(transparent)]
    Runtime(#[from] ddc_runtime::RuntimeError),
    /// A network of the window oracle rejected its configuration or input.
    #[error(transparent)]
    Net(#[from] ddc_learn::nets::NetError),
    /// The tensor character of the window oracle rejected its input.
    #[error(transparent)]
    Model(#[from] ddc_learn::model::ModelError),
    /// A file of the evaluation could not be written.
    #[error("{path}: {message}")]
    Io {
        /// The file or folder.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The capture is not what the evaluation can work with.
    #[error("{0}")]
    Invalid(String),
    /// The ground truth and the character disagree in their vertex count.
    #[error("ground truth has {truth} vertices, the character {predicted}")]
    VertexCount {
        /// Vertices of the ground-truth frame.
        truth: usize,
        /// Vertices of the posed character.
        predicted: usize,
    },
}
