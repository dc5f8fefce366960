//! `capture.toml` (what the pipeline reads) and `groundTruth/ground_truth.toml` (what only
//! evaluation reads).

use crate::cloth::{Capsule, ClothParams};
use crate::motions::MotionKind;
use serde::{Deserialize, Serialize};

/// `capture.toml`: the capture's manifest. Paths are relative to the capture folder; image
/// paths follow `images/<c>/image_c_<c>_f_<f>.png` with global frame indices `f`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaptureManifest {
    pub format: String,
    /// Preset name, or `custom` for [`crate::synth_character`].
    pub preset: String,
    pub seed: u64,
    pub fps: f32,
    pub character: String,
    pub calibration: String,
    pub images: String,
    pub masks: String,
    pub image_width: u32,
    pub image_height: u32,
    /// Total frames over all motions.
    pub frames: usize,
    pub train_cameras: Vec<usize>,
    pub test_cameras: Vec<usize>,
    pub motions: Vec<ManifestMotion>,
}

/// One motion of the capture: frames `first_frame .. first_frame + frame_count`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestMotion {
    pub name: String,
    /// `train` or `test`.
    pub split: String,
    pub file: String,
    pub first_frame: usize,
    pub frame_count: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<MotionKind>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed: Option<f32>,
}

/// `groundTruth/ground_truth.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthManifest {
    pub format: String,
    pub vertices: usize,
    /// Template vertices simulated as cloth.
    pub garment_vertices: Vec<u32>,
    /// Non-garment vertices the cloth is pinned to (they follow the body).
    pub pinned_vertices: Vec<u32>,
    pub cloth: ClothParams,
    pub capsules: Vec<Capsule>,
    pub motions: Vec<GroundTruthMotion>,
}

/// Ground truth of one motion, with the statistics measured while simulating it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthMotion {
    pub name: String,
    pub split: String,
    pub file: String,
    pub first_frame: usize,
    pub frame_count: usize,
    /// Mean and 95th percentile over frames × garment vertices of |gt − LBS|, metres.
    pub garment_deviation_mean: f32,
    pub garment_deviation_p95: f32,
    /// Largest mean and largest single relative stretch residual over frames.
    pub stretch_residual_mean: f32,
    pub stretch_residual_max: f32,
    /// Deepest capsule penetration of a simulated vertex, metres.
    pub max_penetration: f32,
}
