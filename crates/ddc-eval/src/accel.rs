//! The acceleration error (`accel_err_mm`): how well the predicted geometry moves, not only
//! where it is. Per vertex, the second difference over consecutive frames
//! a_t = x_{t+1} − 2 x_t + x_{t−1} of the prediction and of the ground truth; the error is
//! |a_pred − a_gt| in mm per frame², with mean and p95 over vertices × frames and the
//! garment / body split of [`crate::geometry_error`].
//!
//! Frame t contributes only where both neighbours are the frames before and after it in time
//! ([`accel_frames`]): the previous and next rows of its motion, or across the boundary to the
//! adjacent motion of a continuous performance (consecutive frame ids, the later frame a
//! motion's first); never across a gap in the frame ids.

use crate::error::EvalError;
use crate::geometry_error::{ErrorSamples, GeometryError};
use ddc_core::glam::Vec3;
use ddc_train::capture::FrameRef;

/// `[f − 1, f, f + 1]` where frames `f − 1` and `f + 1` of `frames` (the list of
/// `Capture::frames`) are the frames before and after `f` in time: consecutive frame ids,
/// each pair the consecutive rows of one motion or the last row of a motion and the first of
/// the next (a continuous performance); `None` across a gap, at the ends of the list, and for
/// `f` out of range.
pub fn accel_frames(frames: &[FrameRef], f: usize) -> Option<[usize; 3]> {
    let cur = frames.get(f)?;
    let prev = frames.get(f.checked_sub(1)?)?;
    let next = frames.get(f + 1)?;
    let follows = |a: &FrameRef, b: &FrameRef| {
        let rows = if a.motion == b.motion {
            a.row + 1 == b.row
        } else {
            b.row == 0
        };
        rows && a.frame_id.checked_add(1) == Some(b.frame_id)
    };
    (follows(prev, cur) && follows(cur, next)).then_some([f - 1, f, f + 1])
}

/// Collects per-vertex acceleration errors over frames.
#[derive(Debug, Clone, Default)]
pub struct AccelErrors {
    samples: ErrorSamples,
}

impl AccelErrors {
    /// Appends `other`'s frames after this one's.
    pub fn merge(&mut self, other: AccelErrors) {
        self.samples.merge(other.samples);
    }

    /// Adds frame t: `predicted` and `truth` are the template's vertices `[N]` (metres) at
    /// t − 1, t and t + 1; `garment: [N]` flags the loose-garment vertices (`None`: no
    /// segmentation).
    pub fn push(
        &mut self,
        predicted: [&[Vec3]; 3],
        truth: [&[Vec3]; 3],
        garment: Option<&[bool]>,
    ) -> Result<(), EvalError> {
        let n = truth[1].len();
        for v in predicted.iter().chain(&truth) {
            if v.len() != n {
                return Err(EvalError::VertexCount {
                    truth: n,
                    predicted: v.len(),
                });
            }
        }
        // The second difference of the error e = x_pred − x_gt (a_pred − a_gt, with the
        // large common positions cancelled first).
        let e = |k: usize, i: usize| predicted[k][i] - truth[k][i];
        let d = (0..n).map(|i| (e(2, i) - 2.0 * e(1, i) + e(0, i)).length());
        self.samples.push_frame(d, garment)
    }

    /// The statistics in mm per frame², `None` without frames.
    pub fn finish(&self) -> Option<GeometryError> {
        self.samples.finish()
    }
}

/// The acceleration error of whole sequences: `frames: [T]` as `Capture::frames` lists them,
/// `predicted` and `truth` the vertices of each frame `[T][N]`; every frame with both
/// neighbours ([`accel_frames`]) contributes. `None` when no frame does.
pub fn sequence_accel_error(
    frames: &[FrameRef],
    predicted: &[Vec<Vec3>],
    truth: &[Vec<Vec3>],
    garment: Option<&[bool]>,
) -> Result<Option<GeometryError>, EvalError> {
    if predicted.len() != frames.len() || truth.len() != frames.len() {
        return Err(EvalError::Invalid(format!(
            "acceleration error: {} frames, {} predicted and {} true meshes",
            frames.len(),
            predicted.len(),
            truth.len()
        )));
    }
    let mut errors = AccelErrors::default();
    for f in 0..frames.len() {
        if let Some(w) = accel_frames(frames, f) {
            let p = w.map(|k| predicted[k].as_slice());
            let t = w.map(|k| truth[k].as_slice());
            errors.push(p, t, garment)?;
        }
    }
    Ok(errors.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames of motions with `lengths` rows each, frame ids continuing across motions.
    fn frames(lengths: &[usize]) -> Vec<FrameRef> {
        let mut out = Vec::new();
        for (motion, &n) in lengths.iter().enumerate() {
            for row in 0..n {
                let frame_id = out.len() as i64;
                out.push(FrameRef {
                    motion,
                    row,
                    frame_id,
                });
            }
        }
        out
    }

    /// `n` vertices at `x0 + v t + ½ a t²`, for t in `0..len`.
    fn trajectory(n: usize, len: usize, v: Vec3, a: Vec3) -> Vec<Vec<Vec3>> {
        (0..len)
            .map(|t| {
                let t = t as f32;
                (0..n)
                    .map(|i| Vec3::new(i as f32 * 0.1, 1.0, 0.0) + v * t + a * (0.5 * t * t))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn accel_constant_velocity_is_zero() {
        let f = frames(&[12]);
        let pred = trajectory(5, 12, Vec3::new(0.01, 0.0, 0.02), Vec3::ZERO);
        let truth = trajectory(5, 12, Vec3::new(-0.03, 0.01, 0.0), Vec3::ZERO);
        let s = sequence_accel_error(&f, &pred, &truth, None)
            .unwrap()
            .unwrap();
        assert_eq!(s.frames, 10, "every frame but the first and the last");
        assert!(s.mean < 1e-3 && s.p95 < 1e-3, "{s:?}");
    }

    #[test]
    fn accel_quadratic_has_its_second_difference() {
        // The prediction accelerates by 2 mm per frame² (the second difference of ½ a t² is
        // a), the truth moves at constant velocity: every vertex is off by 2 mm / frame².
        let f = frames(&[9]);
        let a = Vec3::new(0.0, 0.002, 0.0);
        let pred = trajectory(4, 9, Vec3::X * 0.01, a);
        let truth = trajectory(4, 9, Vec3::X * 0.01, Vec3::ZERO);
        let garment = [true, true, false, false];
        let s = sequence_accel_error(&f, &pred, &truth, Some(&garment))
            .unwrap()
            .unwrap();
        for (what, got) in [
            ("mean", s.mean),
            ("p95", s.p95),
            ("garment", s.garment.unwrap().mean),
            ("body", s.body.unwrap().mean),
        ] {
            assert!(
                (got - 2.0).abs() < 1e-3,
                "{what}: {got}, difference {}",
                got - 2.0
            );
        }
    }

    #[test]
    fn accel_crosses_a_continuous_boundary_but_not_a_cut() {
        // Two motions of one continuous performance (frame ids continue): the boundary frames
        // have both neighbours.
        let f = frames(&[6, 7]);
        assert_eq!(
            accel_frames(&f, 5),
            Some([4, 5, 6]),
            "last frame of motion 0"
        );
        assert_eq!(
            accel_frames(&f, 6),
            Some([5, 6, 7]),
            "first frame of motion 1"
        );
        assert_eq!(accel_frames(&f, 0), None);
        assert_eq!(accel_frames(&f, 12), None);
        // A cut between the motions (frame ids jump): the truth is shifted by 1 m after it,
        // within each motion the accelerations agree; nothing is measured across the cut.
        let mut cut = frames(&[6, 7]);
        for r in cut.iter_mut().filter(|r| r.motion == 1) {
            r.frame_id += 10;
        }
        let pred = trajectory(3, 13, Vec3::Y * 0.01, Vec3::ZERO);
        let truth: Vec<Vec<Vec3>> = (pred.iter().zip(&cut))
            .map(|(p, r)| p.iter().map(|x| *x + Vec3::X * r.motion as f32).collect())
            .collect();
        let s = sequence_accel_error(&cut, &pred, &truth, None)
            .unwrap()
            .unwrap();
        assert_eq!(s.frames, 4 + 5, "interior frames of each motion");
        assert!(s.p95 < 1e-3, "an error across the cut: {s:?}");
        assert_eq!(accel_frames(&cut, 5), None, "last frame before the cut");
        assert_eq!(accel_frames(&cut, 6), None, "first frame after the cut");
        assert_eq!(accel_frames(&cut, 7), Some([6, 7, 8]));
        // A gap in the frame ids inside a motion is no pair of consecutive frames either.
        let mut gap = frames(&[5]);
        gap[3].frame_id += 1;
        assert_eq!(accel_frames(&gap, 2), None);
        assert_eq!(accel_frames(&gap, 1), Some([0, 1, 2]));
    }

    #[test]
    fn accel_rejects_mismatched_meshes() {
        let f = frames(&[3]);
        let pred = trajectory(3, 3, Vec3::ZERO, Vec3::ZERO);
        let truth = trajectory(2, 3, Vec3::ZERO, Vec3::ZERO);
        assert!(matches!(
            sequence_accel_error(&f, &pred, &truth, None),
            Err(EvalError::VertexCount { .. })
        ));
        assert!(sequence_accel_error(&f, &pred[..2], &truth, None).is_err());
    }
}
