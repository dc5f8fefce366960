//! The training stages of the paper (Sec. 3.3–3.5), one gradient step at a time:
//!
//! | stage | module | trains | losses (weights, Sec. 3.7) |
//! | --- | --- | --- | --- |
//! | `eg` | [`eg`] | EGNet → A, T | silhouette (100) + ARAP (1500) |
//! | `light` | [`light`] | 27 SH coefficients per camera | lighting (Eq. 13, `eq:losslight`) |
//! | `delta` | [`delta`] | DeltaNet → D | chroma (0.03775) + silhouette (500) + Laplacian (1e5) |
//! | `tex` | [`tex`] | TexNet → T_dyn | photometric (Eq. 18, `eq:lossTexture`) |
//!
//! A stage owns its network(s) and optimiser and exposes `new`, `step(batch) → losses`,
//! `save` / `load`; the stage loop (sampling, run folder, metrics) is
//! [`crate::pipeline::stage_loop`].

pub mod delta;
pub mod eg;
pub mod features;
mod io;
pub mod light;
mod silhouette_fit;
pub(crate) mod standardised;
pub mod tex;

pub use delta::{
    DeltaBatch, DeltaConfig, DeltaLosses, DeltaSample, DeltaView, StageDelta, DELTANET_WEIGHTS_FILE,
};
pub use eg::{EgBatch, EgConfig, EgLosses, EgSample, EgView, StageEg, EGNET_WEIGHTS_FILE};
pub use features::{posed_graph_features, posed_mesh_features, silhouette_image};
pub use light::{CameraLighting, LightBatch, LightConfig, LightLosses, LightView, StageLight};
pub use tex::{StageTex, TexConfig, TexLosses, TexSample, TEXNET_WEIGHTS_FILE};

use ddc_character::CharacterError;
use ddc_learn::losses::LossError;
use ddc_learn::model::ModelError;
use ddc_learn::nets::NetError;

/// Errors of a training stage.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// The tensor character rejected its input.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A network rejected its input or configuration.
    #[error(transparent)]
    Net(#[from] NetError),
    /// A loss rejected its input.
    #[error(transparent)]
    Loss(#[from] LossError),
    /// The plain-f32 character rejected its input.
    #[error(transparent)]
    Character(#[from] CharacterError),
    /// A batch that does not fit the stage (sizes, indices, empty).
    #[error("batch: {0}")]
    Batch(String),
    /// An unusable stage configuration.
    #[error("stage configuration: {0}")]
    Config(String),
    /// Saving or loading a checkpoint failed.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}
