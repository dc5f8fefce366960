//! Real-time geometry inference (paper Sec. 3.3–3.5 at test time, the "runtime" row of the
//! architecture): per frame,
//!
//! ```text
//! DOFs ─► motion window ─► M_eg [K, 6(F+1)], M_delta [N, 3(F+1)]   (ddc-motion, into buffers;
//!                          each frame skinned once and re-used by the next F windows)
//!       ─► EGNet, DeltaNet on plain f32 / bf16 / AMX tiles ─► A, T [K, 3], D [N, 3]   (plain)
//!       ─► Eq. 2 + Eq. 3 with DQS (ddc-character `pose_into`) ─► posed vertices [N]
//! ```
//!
//! with every buffer allocated once: [`GeometryRuntime::push`] allocates nothing. Offline,
//! [`GeometryRuntime::frames`] evaluates a batch of frames per call (each weight read once for
//! the batch).
//!
//! | module | contents |
//! | --- | --- |
//! | [`plain`] | [`PlainSagcn`]: a SAGCN forward on slices, f32 or bf16 weights, or bf16 activations on AMX tiles ([`Precision`]), f32 accumulation |
//! | [`runtime`] | [`GeometryRuntime`]: the per-frame pipeline, checkpoint loading |
//! | [`synth`] | a procedural character of any size (tests and the paper-scale bench) |
//! | [`bench`] | [`bench_geometry`]: fps (f32, bf16, batched, burn), memory floors, bf16 accuracy |

#![warn(missing_docs)]

pub mod bench;
pub mod plain;
pub mod runtime;
pub mod synth;

pub use bench::{bench_geometry, memory_bandwidth_gbs, GeometryBench, GeometryBenchConfig};
pub use plain::{PlainSagcn, Precision};
pub use runtime::{
    deltanet_adjacency, egnet_adjacency, GeometryRuntime, NetSource, RuntimeOptions, StageTimes,
};

/// Errors of the runtime.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// A network could not be built, loaded or exported.
    #[error(transparent)]
    Net(#[from] ddc_learn::nets::NetError),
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

pub(crate) fn check(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(RuntimeError::Shape {
            what,
            expected,
            got,
        })
    }
}
