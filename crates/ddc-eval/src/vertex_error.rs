//! The vertex error of posed geometry against the capture's ground-truth meshes: mean and
//! 95th percentile of the per-vertex Euclidean distance over frames × vertices, in mm, split
//! into garment and body vertices ([`crate::geometry_error`]).

use crate::error::EvalError;
use crate::geometry_error::{ErrorSamples, GeometryError};
use ddc_core::glam::Vec3;

/// Collects per-vertex distances over frames.
#[derive(Debug, Clone, Default)]
pub struct VertexErrors {
    samples: ErrorSamples,
}

impl VertexErrors {
    /// Appends `other`'s frames after this one's.
    pub fn merge(&mut self, other: VertexErrors) {
        self.samples.merge(other.samples);
    }

    /// Adds one frame: `predicted: [N]` and `truth: [N]` are the same template's vertices
    /// (metres); `garment: [N]` flags the loose-garment vertices (`None`: no segmentation).
    pub fn push(
        &mut self,
        predicted: &[Vec3],
        truth: &[Vec3],
        garment: Option<&[bool]>,
    ) -> Result<(), EvalError> {
        if predicted.len() != truth.len() {
            return Err(EvalError::VertexCount {
                truth: truth.len(),
                predicted: predicted.len(),
            });
        }
        let d = predicted.iter().zip(truth).map(|(p, t)| p.distance(*t));
        self.samples.push_frame(d, garment)
    }

    /// The statistics in millimetres, `None` without frames.
    pub fn finish(&self) -> Option<GeometryError> {
        self.samples.finish()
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
        // The first five vertices are garment.
        let garment: Vec<bool> = (0..20).map(|i| i < 5).collect();
        e.push(&pred, &truth, Some(&garment)).unwrap();
        let s = e.finish().unwrap();
        assert!((s.mean - 9.5).abs() < 1e-3, "{s:?}");
        assert!((s.p95 - 18.0).abs() < 1e-3, "{s:?}");
        let (g, b) = (s.garment.unwrap(), s.body.unwrap());
        assert!(
            (g.mean - 2.0).abs() < 1e-3 && (g.p95 - 4.0).abs() < 1e-3,
            "{g:?}"
        );
        assert!(
            (b.mean - 12.0).abs() < 1e-3 && (b.p95 - 19.0).abs() < 1e-3,
            "{b:?}"
        );
        assert_eq!(s.frames, 1);
        assert!(matches!(
            e.push(&pred[..3], &truth, None),
            Err(EvalError::VertexCount {
                truth: 20,
                predicted: 3
            })
        ));
    }
}
