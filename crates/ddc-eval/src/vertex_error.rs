//! The vertex error of posed geometry against the capture's ground-truth meshes: mean and
//! 95th percentile of the per-vertex Euclidean distance over frames × vertices, in mm.

use crate::error::EvalError;
use ddc_core::glam::Vec3;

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
    pub fn push(&mut self, predicted: &[Vec3], truth: &[Vec3]) -> Result<(), EvalError> {
        if predicted.len() != truth.len() {
            return Err(EvalError::VertexCount {
                truth: truth.len(),
                predicted: predicted.len(),
            });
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
        assert!(matches!(
            e.push(&pred[..3], &truth),
            Err(EvalError::VertexCount {
                truth: 20,
                predicted: 3
            })
        ));
    }
}
