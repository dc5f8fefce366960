//! Motion windows, their normalisations and the network inputs of "Real-time Deep Dynamic
//! Characters" (Habermann et al. 2021), on plain f32 (no tensor framework).
//!
//! Data flow (paper Sec. 3.2, 3.3.1, 3.5.1, 3.6):
//!
//! ```text
//! motion [T][D] ──window (F+1 frames, first-frame padding)──► M_t [(F+1), D]
//!   ├─ geometry normalisation (ẑ_t = 0, α̂_y,t = 0) ─► M̂_t ─┬─ DQS graph ─► M_eg    [K, 6(F+1)]
//!   │                                                     ├─ DQS mesh  ─► M_delta [N, 3(F+1)]
//!   │                                                     └─ DOFs ─────► FC input [(F+1)·D']
//!   └─ texture normalisation (ẑ_t = 0) ─► M̃_t ─ DQS mesh ─► posed meshes [(F+1), N] (TexNet)
//! ```
//!
//! Shapes: `F` frames before the current one (the paper: 2), `D` DOFs, `K` graph nodes, `N`
//! template vertices. Every row-major layout keeps frames oldest first; see [`features`] for
//! the exact column order the networks' first layers depend on.
//!
//! | module | contents |
//! | --- | --- |
//! | [`window`] | [`Window`]: F+1 DOF vectors, offline fill and streaming push |
//! | [`root`] | [`RootDofs`]: which DOFs are z and α, detected from the root chain |
//! | [`normalise`] | [`Normaliser`]: the geometry and texture normalisations |
//! | [`rotation`] | 3-number rotation encodings for M_eg |
//! | [`features`] | M_eg, M_delta and posed windows, allocation-free with [`FeatureWorkspace`] |
//! | [`fc`] | [`FcLayout`]: the FC-baseline input |
//! | [`stats`] | [`FeatureStats`]: optional per-feature standardisation |
//! | [`inputs`] | [`MotionInputs`]: all of the above for one character |

#![warn(missing_docs)]

pub mod error;
pub mod fc;
pub mod features;
pub mod inputs;
pub mod normalise;
pub mod posed;
pub mod root;
pub mod rotation;
pub mod stats;
pub mod window;

pub use error::{MotionError, Result};
pub use fc::FcLayout;
pub use features::{
    delta_features, delta_features_into, delta_len, eg_features, eg_features_into, eg_len,
    geometry_features_into, pose_window_into, FeatureConfig, FeatureWorkspace, NodeTranslation,
    DELTA_FEATURES_PER_FRAME, EG_FEATURES_PER_FRAME,
};
pub use inputs::{InputWorkspace, MotionInputs, DEFAULT_FRAMES_BEFORE};
pub use normalise::{NormaliseConfig, Normaliser, Target, TranslationFrame};
pub use posed::PosedFrame;
pub use root::{root_chain, RootDofs};
pub use rotation::RotationEncoding;
pub use stats::{FeatureStats, StatsAccumulator};
pub use window::{window_frame_indices, Window};
