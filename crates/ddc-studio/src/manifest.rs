//! `capture.toml` (what the pipeline reads) and `groundTruth/ground_truth.toml` (what only
//! evaluation reads).

use crate::cloth::{Capsule, ClothParams};
use crate::motions::MotionKind;
use serde::{Deserialize, Serialize};

/// `capture.toml`: the capture's manifest. Paths are relative to the capture folder; image
/// paths follow `images/<c>/image_c_<c>_f_<f>.png` with global frame indices `f`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaptureManifest {
    /// `ddc-capture-1`.
    pub format: String,
    /// Preset name, or `custom` for [`crate::synth_character`] (informational; optional in
    /// hand-written manifests).
    #[serde(default)]
    pub preset: String,
    /// Seed of the capture (informational; optional).
    #[serde(default)]
    pub seed: u64,
    /// Frames per second.
    pub fps: f32,
    /// Path of the `.character` file.
    pub character: String,
    /// Path of the `.calibration` file.
    pub calibration: String,
    /// Folder of the RGB images.
    pub images: String,
    /// Folder of the foreground masks.
    pub masks: String,
    /// Image width, pixels.
    pub image_width: u32,
    /// Image height, pixels.
    pub image_height: u32,
    /// Total frames over all motions.
    pub frames: usize,
    /// Training camera indices.
    pub train_cameras: Vec<usize>,
    /// Held-out camera indices.
    pub test_cameras: Vec<usize>,
    /// Motions in global frame order.
    pub motions: Vec<ManifestMotion>,
}

/// One motion of the capture: frames `first_frame .. first_frame + frame_count`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestMotion {
    /// Motion name.
    pub name: String,
    /// `train` or `test`.
    pub split: String,
    /// Path of the `.motion` file.
    pub file: String,
    /// Global index of the motion's first frame.
    pub first_frame: usize,
    /// Number of frames.
    pub frame_count: usize,
    /// Kind of a studio motion (absent for motions of a filmed character).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<MotionKind>,
    /// Speed of a studio motion, in the unit its [`MotionKind`] states.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed: Option<f32>,
}

/// `groundTruth/ground_truth.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthManifest {
    /// `ddc-groundtruth-1`.
    pub format: String,
    /// Template vertex count N.
    pub vertices: usize,
    /// Template vertices simulated as cloth.
    pub garment_vertices: Vec<u32>,
    /// Non-garment vertices the cloth is pinned to (they follow the body).
    pub pinned_vertices: Vec<u32>,
    /// Cloth parameters used.
    pub cloth: ClothParams,
    /// Collision capsules used.
    pub capsules: Vec<Capsule>,
    /// Per-motion ground truth.
    pub motions: Vec<GroundTruthMotion>,
    /// The lighting each camera's images were rendered with.
    pub lighting: Vec<GroundTruthLight>,
}

/// Lighting of one camera: pixel = albedo · Σ_j sh[j·3 + c] · Y_j(n) · fold darkening
/// + specular · white_balance[c] · max(n·h, 0)^shininess (ddc-render's SH basis, no gamma).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthLight {
    /// Camera index.
    pub camera: usize,
    /// 27 SH coefficients, `[j * 3 + c]`, white balance included.
    pub sh: Vec<f32>,
    /// Per-channel white-balance gains.
    pub white_balance: [f32; 3],
    /// Direction towards the specular key light.
    pub key_dir: [f32; 3],
    /// Specular strength.
    pub specular: f32,
    /// Blinn–Phong exponent.
    pub shininess: f32,
}

/// Ground truth of one motion, with the statistics measured while simulating it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthMotion {
    /// Motion name.
    pub name: String,
    /// `train` or `test`.
    pub split: String,
    /// Path of the `.gtmesh` file.
    pub file: String,
    /// Global index of the first frame.
    pub first_frame: usize,
    /// Number of frames.
    pub frame_count: usize,
    /// Mean and 95th percentile over frames × garment vertices of |gt − LBS|, metres.
    pub garment_deviation_mean: f32,
    /// 95th percentile of the same distances, metres.
    pub garment_deviation_p95: f32,
    /// Largest mean and largest single relative stretch residual over frames.
    pub stretch_residual_mean: f32,
    /// Largest single relative stretch residual.
    pub stretch_residual_max: f32,
    /// Deepest capsule penetration of a simulated vertex, metres.
    pub max_penetration: f32,
}
