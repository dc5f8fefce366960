//! Evaluation of a trained run on a capture: per method (`skinning`, `eg`, `eg+delta`,
//! `static`) and split (train/test motion × train/test camera) the AMVIoU, the static-texture
//! MSE / SSIM and, where the capture has ground truth, the vertex error ([`evaluate`], see
//! [`eval`] for the definitions).
//!
//! This is the one crate that reads ground truth (through `ddc-groundtruth`); training
//! (`ddc-train`) cannot.

#![warn(missing_docs)]

pub mod error;
pub mod eval;
pub mod vertex_error;

pub use error::EvalError;
pub use eval::{evaluate, EvalRow, EvalSplit, Method};
pub use vertex_error::{VertexError, VertexErrors};
