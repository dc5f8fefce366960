//! `capture.toml`, the manifest of a capture folder (format `ddc-capture-1`): the one schema
//! ddc-studio writes ([`write_manifest`]) and the capture loader reads ([`read_manifest`]).
//!
//! ```toml
//! format = "ddc-capture-1"
//! preset = "tiny"                    # informational
//! seed = 7                           # informational
//! fps = 25.0
//! character = "character/actor.character"
//! calibration = "cameras.calibration"
//! images = "images"                  # images/<cam>/image_c_<cam>_f_<f>.png
//! masks = "foregroundSegmentation"   # same names
//! image_width = 64
//! image_height = 64
//! frames = 120                       # total over all motions
//! train_cameras = [0, 1, 3]          # indices into the calibration's cameras
//! test_cameras = [2]
//! [[motions]]
//! name = "walk"
//! split = "train"                    # "test", or "unseen-kind"
//! file = "motions/walk.motion"       # frame ids = global frame indices f
//! first_frame = 0
//! frame_count = 60
//! kind = "walk"                      # optional, informational
//! speed = 1.2                        # optional, informational
//! ```
//! Unknown keys are ignored.

use super::error::{CaptureLayoutError, Result};
use super::guard::PathGuard;
use ddc_core::camera::MAX_IMAGE_SIDE;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// File name of the manifest inside a capture folder.
pub const MANIFEST_FILE: &str = "capture.toml";

/// The `format` value of [`CaptureManifest`].
pub const MANIFEST_FORMAT: &str = "ddc-capture-1";

/// `capture.toml`: the capture's manifest. Paths are relative to the capture folder; image
/// paths follow `images/<c>/image_c_<c>_f_<f>.png` with global frame indices `f`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaptureManifest {
    /// `ddc-capture-1`.
    pub format: String,
    /// Preset name, or `custom` for a character of the user's (informational; optional in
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

/// Which part of a capture a motion belongs to (`split` in `capture.toml`).
///
/// The studio films each split as one continuous performance: consecutive motions of a split
/// follow each other without a cut, so a motion window may reach into the previous motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum MotionSplit {
    /// `train`: the motions training sees (the default; every motion without a manifest).
    #[default]
    Train,
    /// `test`: new performances of the trained repertoire, held out for evaluation.
    Test,
    /// `unseen-kind`: kinds of motion training never shows, held out and reported apart.
    UnseenKind,
}

impl MotionSplit {
    /// Every split, in table order.
    pub const ALL: [MotionSplit; 3] = [
        MotionSplit::Train,
        MotionSplit::Test,
        MotionSplit::UnseenKind,
    ];

    /// The split's name in `capture.toml`: `train`, `test`, `unseen-kind`.
    pub fn name(self) -> &'static str {
        match self {
            MotionSplit::Train => "train",
            MotionSplit::Test => "test",
            MotionSplit::UnseenKind => "unseen-kind",
        }
    }

    /// The split named `name` ([`Self::name`]), if any.
    pub fn from_name(name: &str) -> Option<MotionSplit> {
        MotionSplit::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Whether the split is held out from training (`test`, `unseen-kind`).
    pub fn is_held_out(self) -> bool {
        self != MotionSplit::Train
    }
}

/// One motion of the capture: frames `first_frame .. first_frame + frame_count`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestMotion {
    /// Motion name.
    pub name: String,
    /// `train`, `test` or `unseen-kind` ([`MotionSplit::name`]).
    pub split: String,
    /// Path of the `.motion` file.
    pub file: String,
    /// Global index of the motion's first frame.
    pub first_frame: usize,
    /// Number of frames.
    pub frame_count: usize,
    /// What the body does, for motions of the studio's library (`walk`, `kick`, …;
    /// informational).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// Speed in the kind's unit (informational).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed: Option<f32>,
}

impl ManifestMotion {
    /// The motion's split; `train` for a name [`CaptureManifest::validate`] would refuse.
    pub fn motion_split(&self) -> MotionSplit {
        MotionSplit::from_name(&self.split).unwrap_or_default()
    }
}

/// Highest frame rate a manifest may state.
pub const MAX_FPS: f32 = 1000.0;

/// Most cameras a manifest may list (training and held out together).
pub const MAX_CAMERAS: usize = 4096;

/// Most frames a capture may have over all its motions.
pub const MAX_FRAMES: usize = 100_000_000;

impl CaptureManifest {
    /// Checks every value the loader relies on, each error naming the field and the allowed
    /// range: the format; `fps` in (0, [`MAX_FPS`]]; `image_width` and `image_height` in
    /// 1–[`MAX_IMAGE_SIDE`]; `frames` at most [`MAX_FRAMES`]; camera indices below
    /// [`MAX_CAMERAS`], none listed twice or in both lists, at least one training camera;
    /// non-empty paths; at least one motion, each with a `train`/`test`/`unseen-kind` split, at least one
    /// frame, and its frames inside `0..frames`. `path` names the file in the error.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let bad = |field: &str, message: String| {
            CaptureLayoutError::manifest(path, format!("field `{field}`: {message}"))
        };
        if self.format != MANIFEST_FORMAT {
            return Err(bad(
                "format",
                format!("`{}`, expected `{MANIFEST_FORMAT}`", self.format),
            ));
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= MAX_FPS) {
            return Err(bad(
                "fps",
                format!("{} is outside (0, {MAX_FPS}] frames per second", self.fps),
            ));
        }
        for (field, v) in [
            ("image_width", self.image_width),
            ("image_height", self.image_height),
        ] {
            if !(1..=MAX_IMAGE_SIDE).contains(&v) {
                return Err(bad(
                    field,
                    format!("{v} is outside 1–{MAX_IMAGE_SIDE} pixels"),
                ));
            }
        }
        if self.frames > MAX_FRAMES {
            return Err(bad(
                "frames",
                format!("{} is more than {MAX_FRAMES}", self.frames),
            ));
        }
        for (field, v) in [
            ("character", &self.character),
            ("calibration", &self.calibration),
            ("images", &self.images),
            ("masks", &self.masks),
        ] {
            if v.trim().is_empty() {
                return Err(bad(field, "empty path".into()));
            }
        }
        let mut seen = std::collections::HashSet::new();
        for (field, list) in [
            ("train_cameras", &self.train_cameras),
            ("test_cameras", &self.test_cameras),
        ] {
            for &c in list {
                if c >= MAX_CAMERAS {
                    return Err(bad(
                        field,
                        format!("camera {c} is outside 0–{}", MAX_CAMERAS - 1),
                    ));
                }
                if !seen.insert(c) {
                    return Err(bad(
                        field,
                        format!(
                            "camera {c} is listed twice (or is both a training and a test camera)"
                        ),
                    ));
                }
            }
        }
        if self.train_cameras.is_empty() {
            return Err(bad("train_cameras", "no training cameras".into()));
        }
        if self.motions.is_empty() {
            return Err(bad("motions", "no motions".into()));
        }
        for (i, x) in self.motions.iter().enumerate() {
            let field = |f: &str| format!("motions[{i}].{f}");
            if MotionSplit::from_name(&x.split).is_none() {
                return Err(bad(
                    &field("split"),
                    format!(
                        "motion {}: `{}`, expected `train`, `test` or `unseen-kind`",
                        x.name, x.split
                    ),
                ));
            }
            if x.file.trim().is_empty() {
                return Err(bad(
                    &field("file"),
                    format!("motion {}: empty path", x.name),
                ));
            }
            if x.frame_count == 0 {
                return Err(bad(
                    &field("frame_count"),
                    format!("motion {}: 0 frames, at least 1", x.name),
                ));
            }
            let end = x.first_frame.checked_add(x.frame_count);
            if end.is_none_or(|e| e > self.frames) {
                return Err(bad(
                    &field("first_frame"),
                    format!(
                        "motion {}: frames {}..{}+{} are not inside the capture's {} frames \
                         (`frames`)",
                        x.name, x.first_frame, x.first_frame, x.frame_count, self.frames
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The manifest as TOML text (what [`write_manifest`] writes).
    pub fn to_toml_string(&self) -> std::result::Result<String, toml::ser::Error> {
        toml::to_string(self)
    }
}

/// Parses and checks the text of a `capture.toml`; `path` names the file in the errors (TOML
/// errors carry the line and column).
pub fn parse_manifest(text: &str, path: &Path) -> Result<CaptureManifest> {
    let m: CaptureManifest =
        toml::from_str(text).map_err(|e| CaptureLayoutError::manifest(path, e.to_string()))?;
    m.validate(path)?;
    Ok(m)
}

/// Reads and checks `capture.toml` through `guard`.
pub fn read_manifest(path: &Path, guard: &PathGuard) -> Result<CaptureManifest> {
    parse_manifest(&guard.read_text(path)?, path)
}

/// Writes `manifest` as TOML to `path` atomically (temporary file, then rename). The bytes
/// depend only on the manifest: the same manifest always gives the same file.
pub fn write_manifest(path: &Path, manifest: &CaptureManifest) -> Result<()> {
    let text = manifest
        .to_toml_string()
        .map_err(|e| CaptureLayoutError::manifest(path, e.to_string()))?;
    ddc_core::atomic::write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}
