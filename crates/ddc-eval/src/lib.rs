//! Evaluation of a trained run on a capture: per method (`truth`, `skinning`, `eg`,
//! `eg+delta`, `static`, and with an [`Oracle`] the diagnostics `graph-fit` and
//! `window-oracle`) and split (train/test/unseen-kind motion × train/test camera) the AMVIoU and its
//! gap ratio, the static-texture MSE / SSIM and, where the capture has ground truth, the
//! vertex error, the symmetric point-to-surface distance and the acceleration error, each with
//! a garment / body split ([`evaluate`], see [`eval`] for the definitions).
//!
//! | module | what |
//! | --- | --- |
//! | [`eval`] | [`evaluate`]: the frame loop over splits, cameras and methods |
//! | [`rows`] | [`Method`], [`EvalSplit`], [`EvalRow`], the gap ratio |
//! | [`geometry_error`] | mean / p95 with the garment / body split ([`GeometryError`]) |
//! | [`vertex_error`] | per-vertex distance to the ground truth |
//! | [`p2s`] | symmetric point-to-surface distance (surface samples, both ways) |
//! | [`bvh`] | closest point on a triangle, triangle hierarchy for nearest-surface queries |
//! | [`accel`] | acceleration (second difference) error over consecutive frames |
//! | [`graph_fit`] | [`GraphFitter`]: the embedded graph fitted to a ground-truth mesh |
//! | [`oracle`] | [`Oracle`]: the graph fits and EGNet trained supervised on them |
//!
//! This is the one crate that reads ground truth (through `ddc-groundtruth`); training
//! (`ddc-train`) cannot. The oracle trains a network here, from ground truth, and writes only
//! under the run's `eval/` folder, which nothing in training reads.

#![warn(missing_docs)]

pub mod accel;
pub mod bvh;
pub mod error;
pub mod eval;
pub mod geometry_error;
pub mod graph_fit;
pub mod oracle;
pub mod p2s;
pub mod rows;
mod texture;
pub mod vertex_error;

pub use accel::AccelErrors;
pub use error::EvalError;
pub use eval::{evaluate, evaluate_options, evaluate_with, EvalOptions};
pub use geometry_error::{ErrorStats, GarmentMask, GeometryError};
pub use graph_fit::{GraphFit, GraphFitOptions, GraphFitter};
pub use oracle::{Oracle, OracleOptions, OracleProgress, OracleSummary, ORACLE_DIR};
pub use p2s::{P2sErrors, P2S_SAMPLES};
pub use rows::{gap_ratio, EvalRow, EvalSplit, Method};
pub use vertex_error::VertexErrors;
