//! Training of the geometry stages on a capture (paper Sec. 3.3–3.5):
//!
//! - [`capture`]: the capture loader for training (cameras at training resolution, motion
//!   windows, views with masks and distance images), every file through the path guard of
//!   `ddc_formats::capture`;
//! - [`stages`]: the training stages `eg`, `light` and `delta`, one gradient step at a time;
//! - [`run`]: the run folder, its config (presets tiny / demo / paper), checkpoint layout and
//!   loss plots;
//! - [`pipeline`]: the stages trained end to end through the one stage loop
//!   ([`pipeline::stage_loop`]), resumable bit for bit;
//! - [`profile`]: the time each phase of a stage's steps takes.
//!
//! This crate cannot read ground truth: it does not depend on `ddc-groundtruth` (nor on the
//! studio that writes it), and the loader refuses every path under `groundTruth/`.

#![warn(missing_docs)]

pub mod capture;
pub mod pipeline;
pub mod profile;
pub mod run;
pub mod stages;
