//! Real-time geometry inference (paper Sec. 3.3–3.5 at test time, the "runtime" row of the
//! architecture): per frame,
//!
//! ```text
//! DOFs ─► motion window ─► M_eg [K, 6(F+1)], M_delta [N, 3(F+1)]   (ddc-motion, into buffers;
//!                          each frame skinned once and re-used by the next F windows)
//!       ─► EGNet, DeltaNet on plain f32 / bf16 / AMX tiles ─► A, T [K, 3], D [N, 3]   (ddc-sagc)
//!       ─► Eq. 2–3 (`eq:vnr`, `eq:vi`) with DQS (ddc-character `pose_into`) ─► posed vertices [N]
//! ```
//!
//! with every buffer allocated once: [`GeometryRuntime::push`] allocates nothing. Offline,
//! [`GeometryRuntime::frames`] evaluates a batch of frames per call (each weight read once for
//! the batch). The networks come as plain weights ([`SagcnWeights`], in memory or as the
//! `.safetensors` files the checkpoints write): no tensor framework is involved.
//!
//! | module | contents |
//! | --- | --- |
//! | [`runtime`] | [`GeometryRuntime`]: the per-frame pipeline, [`NetSource`] (plain weights in memory or in a file) |
//! | [`bundle`] | [`Bundle`]: a trained character in one versioned file (`.ddcb`), read into a ready runtime |
//! | [`synth`] | a procedural character of any size, public for the tests and the `ddc bench geometry` benchmark |
//! | [`texture`] | [`TextureRuntime`]: the dynamic texture, TexNet on plain weights over the uv-space inputs of `ddc-render` |
//! | [`textured`] | [`TexturedRuntime`]: a textured frame of any pose from any camera (geometry → TexNet → render) |
//!
//! The network evaluator itself is `ddc_sagc::PlainSagcn` (re-exported with [`Precision`]).

#![warn(missing_docs)]

pub mod bundle;
pub mod runtime;
pub mod synth;
pub mod texture;
pub mod textured;

pub use bundle::{Bundle, BundleError};
pub use ddc_sagc::{IsaLevel, PlainSagcn, Precision, SagcnWeights};
pub use runtime::{
    deltanet_adjacency, egnet_adjacency, GeometryRuntime, NetSource, RuntimeOptions, StageTimes,
};
pub use texture::TextureRuntime;
pub use textured::TexturedRuntime;

/// Errors of the runtime.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// A network could not be built or evaluated.
    #[error(transparent)]
    Sagc(#[from] ddc_sagc::SagcError),
    /// A weight file could not be read, or its weights are inconsistent.
    #[error(transparent)]
    Weights(#[from] ddc_sagc::WeightsError),
    /// A network's weights do not fit the character or the options.
    #[error("{net} ({origin}): {what}: expected {expected}, got {got}")]
    Mismatch {
        /// Which network.
        net: &'static str,
        /// Where its weights came from (the file, or in-memory weights).
        origin: String,
        /// Which quantity.
        what: &'static str,
        /// What the character and options need.
        expected: usize,
        /// What the weights have.
        got: usize,
    },
    /// Building the network inputs failed.
    #[error(transparent)]
    Motion(#[from] ddc_motion::MotionError),
    /// Posing the character failed.
    #[error(transparent)]
    Character(#[from] ddc_character::CharacterError),
    /// Sizes do not fit together.
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// Which quantity.
        what: &'static str,
        /// What was expected.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// Anything else that is unusable in a configuration.
    #[error("invalid runtime configuration: {0}")]
    Config(String),
}

/// Result alias of the runtime.
pub type Result<T, E = RuntimeError> = std::result::Result<T, E>;
