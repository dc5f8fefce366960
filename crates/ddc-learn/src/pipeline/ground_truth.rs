//! The capture's 3D ground truth, for evaluation only: the studio's per-frame meshes
//! `groundTruth/<motion>.gtmesh` (listed in `groundTruth/ground_truth.toml`), read with
//! `ddc_studio::gt`, and the vertex error against them.
//!
//! This module is the only code of the crate that opens `groundTruth/`; training reads every
//! file through the capture's [`crate::capture::PathGuard`], which refuses that folder.

use super::PipelineError;
use crate::capture::GROUND_TRUTH_DIR;
use ddc_core::glam::Vec3;
use ddc_studio::gt::GroundTruthFile;
use ddc_studio::manifest::GroundTruthManifest;
use std::collections::BTreeMap;
use std::path::Path;

/// The manifest of the ground-truth folder.
const MANIFEST: &str = "ground_truth.toml";

/// Ground-truth meshes of some motions of a capture.
#[derive(Debug, Clone, Default)]
pub struct GroundTruth {
    /// Template vertex count N.
    pub vertices: usize,
    motions: BTreeMap<String, GroundTruthFile>,
}

fn gt_err(path: &Path, e: impl std::fmt::Display) -> PipelineError {
    PipelineError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

impl GroundTruth {
    /// Reads the ground truth of the named motions of the capture at `root`; `None` when the
    /// capture has no `groundTruth/` folder (real captures). Motions the manifest does not
    /// list are left out.
    pub fn load(root: &Path, motions: &[&str]) -> Result<Option<GroundTruth>, PipelineError> {
        let dir = root.join(GROUND_TRUTH_DIR);
        let path = dir.join(MANIFEST);
        if !path.is_file() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|e| gt_err(&path, e))?;
        let manifest: GroundTruthManifest = toml::from_str(&text).map_err(|e| gt_err(&path, e))?;
        let mut out = GroundTruth {
            vertices: manifest.vertices,
            motions: BTreeMap::new(),
        };
        for m in manifest
            .motions
            .iter()
            .filter(|m| motions.contains(&&*m.name))
        {
            let file = root.join(&m.file);
            let g = ddc_studio::gt::read(&file).map_err(|e| gt_err(&file, e))?;
            if g.frames.iter().any(|f| f.len() != manifest.vertices) {
                return Err(gt_err(
                    &file,
                    format!("a frame without {} vertices", manifest.vertices),
                ));
            }
            out.motions.insert(m.name.clone(), g);
        }
        Ok(Some(out))
    }

    /// The vertices `[N]` of motion `motion` at global frame index `frame_id`.
    pub fn positions(&self, motion: &str, frame_id: i64) -> Option<&[Vec3]> {
        let g = self.motions.get(motion)?;
        let k = usize::try_from(frame_id - g.first_frame as i64).ok()?;
        g.frames.get(k).map(Vec::as_slice)
    }
}

/// Mean and 95th percentile of the per-vertex Euclidean error, millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VertexError {
    /// Mean over frames × vertices.
    pub mean: f64,
    /// 95th percentile over frames × vertices.
    pub p95: f64,
    /// Frames evaluated.
    pub frames: usize,
}

/// Collects per-vertex distances over frames.
#[derive(Debug, Clone, Default)]
pub struct VertexErrors {
    distances: Vec<f32>,
    frames: usize,
}

impl VertexErrors {
    /// Adds one frame: `predicted` and `truth` are the same template's vertices (metres).
    pub fn push(&mut self, predicted: &[Vec3], truth: &[Vec3]) -> Result<(), PipelineError> {
        if predicted.len() != truth.len() {
            return Err(PipelineError::Invalid(format!(
                "ground truth has {} vertices, the character {}",
                truth.len(),
                predicted.len()
            )));
        }
        self.distances
            .extend(predicted.iter().zip(truth).map(|(p, t)| p.distance(*t)));
        self.frames += 1;
        Ok(())
    }

    /// The statistics in millimetres, `None` without frames.
    pub fn finish(&self) -> Option<VertexError> {
        if self.distances.is_empty() {
            return None;
        }
        let mut d = self.distances.clone();
        let mean = d.iter().map(|&x| x as f64).sum::<f64>() / d.len() as f64;
        let k = ((d.len() as f64 * 0.95).ceil() as usize).clamp(1, d.len()) - 1;
        let (_, p95, _) = d.select_nth_unstable_by(k, f32::total_cmp);
        Some(VertexError {
            mean: mean * 1000.0,
            p95: *p95 as f64 * 1000.0,
            frames: self.frames,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertex_error_statistics() {
        let mut e = VertexErrors::default();
        assert!(e.finish().is_none());
        let truth: Vec<Vec3> = (0..20).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect();
        // Vertex i is off by i mm.
        let pred: Vec<Vec3> = truth
            .iter()
            .enumerate()
            .map(|(i, t)| *t + Vec3::new(0.0, i as f32 * 1e-3, 0.0))
            .collect();
        e.push(&pred, &truth).unwrap();
        let s = e.finish().unwrap();
        assert!((s.mean - 9.5).abs() < 1e-3, "{s:?}");
        assert!((s.p95 - 18.0).abs() < 1e-3, "{s:?}");
        assert_eq!(s.frames, 1);
        assert!(e.push(&pred[..3], &truth).is_err());
    }

    #[test]
    fn a_capture_without_ground_truth_has_none() {
        let dir = std::env::temp_dir().join(format!("ddc-gt-none-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert!(GroundTruth::load(&dir, &["walk"]).unwrap().is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
