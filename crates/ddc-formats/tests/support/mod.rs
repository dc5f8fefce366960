//! Shared helpers of the fuzz and malformed-input tests.

#![allow(dead_code)]

pub mod fuzz;
pub mod gltf;

use ddc_formats::capture::{CaptureManifest, ManifestMotion};

/// A valid two-motion capture manifest.
pub fn capture_manifest() -> CaptureManifest {
    let motion = |name: &str, split: &str, first: usize| ManifestMotion {
        name: name.into(),
        split: split.into(),
        file: format!("motions/{name}.motion"),
        first_frame: first,
        frame_count: 3,
        kind: Some("walk".into()),
        speed: Some(1.25),
    };
    CaptureManifest {
        format: "ddc-capture-1".into(),
        preset: "tiny".into(),
        seed: 3,
        fps: 25.0,
        character: "character/actor.character".into(),
        calibration: "cameras.calibration".into(),
        images: "images".into(),
        masks: "foregroundSegmentation".into(),
        image_width: 32,
        image_height: 24,
        frames: 6,
        train_cameras: vec![0, 1],
        test_cameras: vec![2],
        motions: vec![motion("walk", "train", 0), motion("spin", "test", 3)],
    }
}
