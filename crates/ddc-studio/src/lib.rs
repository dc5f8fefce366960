//! The synthetic capture studio: a procedural character with a loose skirt, a motion library,
//! cloth-simulated 3D ground truth, a calibrated camera dome with per-camera lighting, and a
//! dataset writer producing a DynaCap-style capture plus a separate `groundTruth/` folder that
//! only evaluation reads.
//!
//! Entry points: [`synth`] (the studio's own character and motions for a [`Preset`]) and
//! [`synth_character`] (any rigged [`Character`], any motions).
//!
//! # Capture layout
//! ```text
//! out/
//!   capture.toml                      manifest (ddc_formats::capture::CaptureManifest): fps,
//!                                     preset, seed, train/test motions with global frame
//!                                     ranges, cameras
//!   cameras.calibration               Skeletool calibration (mm), cameras named 0 … C−1
//!   character/actor.character         Skeletool character: .skeleton, .obj (mm, uvs, colours,
//!             actor.{skeleton,obj,obj.mtl,skin,motion,png}, segmentation.txt (LIP labels)
//!   motions/<name>.motion             DOFs per frame, frame ids = global frame indices
//!   images/<c>/image_c_<c>_f_<f>.png  8-bit RGB, anti-aliased
//!   foregroundSegmentation/<c>/image_c_<c>_f_<f>.png   8-bit mask (0 / 255)
//!   groundTruth/ground_truth.toml     cloth parameters, capsules, garment/pinned vertices,
//!                                     per-motion deviation and residual statistics
//!   groundTruth/<name>.gtmesh         per-frame positions of every template vertex
//! ```
//! The capture part of the layout is `ddc_formats::capture`'s (one definition for this writer
//! and the training loader); the `groundTruth/` files are `ddc_groundtruth`'s, a crate only
//! the studio and the evaluation depend on.
//!
//! Segmentation ids are LIP human-parsing labels: see [`body::labels`].
//!
//! Everything is plain f32 and sequential where order matters (cloth), so the same preset and
//! seed give byte-identical files; rayon parallelises only independent motions and frames.
#![warn(missing_docs)]

pub mod body;
pub mod cameras;
pub mod character;
pub mod cloth;
pub mod dataset;
pub mod dynamics;
pub mod error;
pub mod framing;
pub mod motions;
mod output;
pub mod performance;
pub mod preset;
pub mod render;
pub mod rig;
pub mod texture;
pub mod tube;
pub mod weights;

pub use character::{procedural_character, Character};
pub use dataset::{
    library_motions, synth, synth_character, FilmOptions, NamedMotion, Progress, Stage, SynthReport,
};
pub use error::{Result, StudioError};
pub use preset::{Preset, PresetParams};
