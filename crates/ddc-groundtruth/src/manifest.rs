//! `groundTruth/ground_truth.toml`: what the studio simulated (cloth parameters, collision
//! capsules, garment and pinned vertices), the per-motion ground-truth mesh files with the
//! statistics measured while simulating them, and the lighting each camera was rendered with.
//!
//! ```toml
//! format = "ddc-groundtruth-1"
//! vertices = 1234
//! garment_vertices = [10, 11, …]
//! pinned_vertices = [3, 4, …]
//! [cloth]
//! gravity = 9.81                      # … every field of ClothRecord
//! [[capsules]]
//! bone = 2
//! a = [0.0, 1.0, 0.0]
//! b = [0.0, 0.6, 0.0]
//! r = 0.12
//! [[motions]]
//! name = "walk"
//! split = "train"
//! file = "groundTruth/walk.gtmesh"    # relative to the capture folder
//! first_frame = 0
//! frame_count = 60
//! garment_deviation_mean = 0.01       # … the statistics of GroundTruthMotion
//! [[lighting]]
//! camera = 0
//! sh = [ … 27 values … ]
//! ```

use crate::error::{GroundTruthError, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// File name of the manifest inside `groundTruth/`.
pub const MANIFEST_FILE: &str = "ground_truth.toml";

/// The `format` value of [`GroundTruthManifest`].
pub const MANIFEST_FORMAT: &str = "ddc-groundtruth-1";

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
    pub cloth: ClothRecord,
    /// Collision capsules used.
    pub capsules: Vec<CapsuleRecord>,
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
    /// `train`, `test` or `unseen-kind`.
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

/// The cloth parameters a ground truth was simulated with (SI units; the studio's
/// `ClothParams`, recorded field for field).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClothRecord {
    /// Gravity along −y, m/s².
    pub gravity: f32,
    /// Linear drag rate, 1/s.
    pub drag: f32,
    /// XPBD compliance of stretch constraints, m/N.
    pub stretch_compliance: f32,
    /// XPBD compliance of bending constraints, m/N.
    pub bend_compliance: f32,
    /// Substeps per 25 fps frame.
    pub substeps: usize,
    /// Constraint sweeps per substep.
    pub iterations: usize,
    /// Extra clearance kept from every capsule, metres.
    pub collision_margin: f32,
    /// Fraction of tangential motion removed at contact.
    pub friction: f32,
}

/// A collision capsule of the simulation: segment `a`–`b` in the template pose (metres),
/// radius `r`, following skin bone `bone`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CapsuleRecord {
    /// Skin bone the capsule follows.
    pub bone: usize,
    /// Segment start, template pose, metres.
    pub a: [f32; 3],
    /// Segment end, template pose, metres.
    pub b: [f32; 3],
    /// Radius, metres.
    pub r: f32,
}

/// 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Parses and checks the text of a `ground_truth.toml`; `path` names the file in the errors.
pub fn parse_manifest(text: &str, path: &Path) -> Result<GroundTruthManifest> {
    let m: GroundTruthManifest = toml::from_str(text).map_err(|e| GroundTruthError::Syntax {
        path: path.to_path_buf(),
        line: e.span().map(|s| line_of(text, s.start)),
        message: e.message().to_string(),
    })?;
    let field = |field: String, message: String| GroundTruthError::Field {
        path: path.to_path_buf(),
        field,
        message,
    };
    if m.format != MANIFEST_FORMAT {
        return Err(field(
            "format".into(),
            format!("`{}`, expected `{MANIFEST_FORMAT}`", m.format),
        ));
    }
    m.validate().map_err(|(f, message)| field(f, message))?;
    Ok(m)
}

/// Largest template vertex count a manifest may state.
pub const MAX_VERTICES: usize = 100_000_000;

impl GroundTruthManifest {
    /// Checks the values the evaluation indexes with: `vertices` in 1–[`MAX_VERTICES`];
    /// garment and pinned vertices below `vertices`; every motion with a `train`/`test`
    /// split, a non-empty file and `first_frame + frame_count` representable; every lighting
    /// row with 27 finite SH coefficients and finite gains, no camera lit twice; finite cloth
    /// and capsule values. `Err((field, message))`.
    pub fn validate(&self) -> std::result::Result<(), (String, String)> {
        let err = |f: String, m: String| Err((f, m));
        if !(1..=MAX_VERTICES).contains(&self.vertices) {
            return err(
                "vertices".into(),
                format!("{} is outside 1–{MAX_VERTICES}", self.vertices),
            );
        }
        for (name, list) in [
            ("garment_vertices", &self.garment_vertices),
            ("pinned_vertices", &self.pinned_vertices),
        ] {
            if let Some((i, v)) = list
                .iter()
                .enumerate()
                .find(|(_, &v)| v as usize >= self.vertices)
            {
                return err(
                    format!("{name}[{i}]"),
                    format!("vertex {v} is outside 0–{}", self.vertices - 1),
                );
            }
        }
        for (i, x) in self.motions.iter().enumerate() {
            if x.file.is_empty() {
                return err(
                    format!("motions[{i}].file"),
                    format!("motion {}: empty path", x.name),
                );
            }
            if ddc_formats::capture::MotionSplit::from_name(&x.split).is_none() {
                return err(
                    format!("motions[{i}].split"),
                    format!(
                        "motion {}: `{}`, expected `train`, `test` or `unseen-kind`",
                        x.name, x.split
                    ),
                );
            }
            if x.first_frame.checked_add(x.frame_count).is_none() {
                return err(
                    format!("motions[{i}].frame_count"),
                    format!("motion {}: first_frame + frame_count overflows", x.name),
                );
            }
        }
        let mut lit = std::collections::HashSet::new();
        for (i, l) in self.lighting.iter().enumerate() {
            if !lit.insert(l.camera) {
                return err(
                    format!("lighting[{i}].camera"),
                    format!("camera {} is lit twice", l.camera),
                );
            }
            if l.sh.len() != 27 {
                return err(
                    format!("lighting[{i}].sh"),
                    format!("{} coefficients, expected 27", l.sh.len()),
                );
            }
            let values = l.sh.iter().chain(&l.white_balance).chain(&l.key_dir);
            if !values
                .chain([&l.specular, &l.shininess])
                .all(|v| v.is_finite())
            {
                return err(format!("lighting[{i}]"), "a value is not finite".into());
            }
        }
        let c = &self.cloth;
        let cloth = [
            c.gravity,
            c.drag,
            c.stretch_compliance,
            c.bend_compliance,
            c.collision_margin,
            c.friction,
        ];
        if !cloth.iter().all(|v| v.is_finite()) {
            return err("cloth".into(), "a value is not finite".into());
        }
        for (i, k) in self.capsules.iter().enumerate() {
            if !k.a.iter().chain(&k.b).chain([&k.r]).all(|v| v.is_finite()) {
                return err(format!("capsules[{i}]"), "a value is not finite".into());
            }
        }
        Ok(())
    }
}

/// Reads and checks `ground_truth.toml`.
pub fn read_manifest(path: &Path) -> Result<GroundTruthManifest> {
    let text = ddc_core::input::read_text_bounded(path, ddc_core::input::MAX_TEXT_BYTES)
        .map_err(GroundTruthError::input)?;
    parse_manifest(&text, path)
}

/// Writes `manifest` as TOML to `path` atomically (temporary file, then rename). The bytes
/// depend only on the manifest.
pub fn write_manifest(path: &Path, manifest: &GroundTruthManifest) -> Result<()> {
    let write = |message: String| GroundTruthError::Write {
        path: path.to_path_buf(),
        message,
    };
    let text = toml::to_string(manifest).map_err(|e| write(e.to_string()))?;
    ddc_core::atomic::write_atomic(path, |w| w.write_all(text.as_bytes()))
        .map_err(|e| GroundTruthError::write(path, e))
}
