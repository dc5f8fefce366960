//! The statistics every geometry measure reports (vertex error, point-to-surface distance,
//! acceleration error): mean and 95th percentile over all samples in millimetres, and the same
//! two over the character's loose-garment samples (`garment`) and all others (`body`).
//!
//! Which vertex is a garment comes from the character's segmentation
//! ([`ddc_character::rigidity::is_loose_garment`]: dress, coat, scarf, skirt); tight garments
//! (upper clothes, pants, socks) count as body. A triangle is a garment triangle when at least
//! two of its three corners are (the majority of its corners). Without a segmentation the split
//! is absent and only the overall mean and p95 are filled.

use crate::error::EvalError;
use ddc_character::rigidity::is_loose_garment;

/// Mean and 95th percentile of a set of distances, millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    /// Mean.
    pub mean: f64,
    /// 95th percentile (the smallest value with at least 95 % of the samples at or below it).
    pub p95: f64,
}

/// A geometry measure over frames × samples, millimetres, with its garment / body split.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometryError {
    /// Mean over all samples.
    pub mean: f64,
    /// 95th percentile over all samples.
    pub p95: f64,
    /// The loose-garment samples; `None` without a segmentation or without such samples.
    pub garment: Option<ErrorStats>,
    /// All other samples; `None` without a segmentation or without such samples.
    pub body: Option<ErrorStats>,
    /// Frames that contributed.
    pub frames: usize,
}

/// Collects per-sample distances (metres) frame by frame, each with its garment flag where
/// the character has a segmentation.
#[derive(Debug, Clone, Default)]
pub struct ErrorSamples {
    /// Distances `[S]`, metres, in the order pushed.
    distances: Vec<f32>,
    /// Garment flag of each distance `[S]` while every frame came with flags.
    garment: Vec<bool>,
    /// Whether some frame came without flags (no split then).
    unlabelled: bool,
    frames: usize,
}

impl ErrorSamples {
    /// Adds one frame's distances `values: [S]` (metres) with their garment flags `[S]`
    /// (`None`: no segmentation).
    pub fn push_frame(
        &mut self,
        values: impl IntoIterator<Item = f32>,
        garment: Option<&[bool]>,
    ) -> Result<(), EvalError> {
        let start = self.distances.len();
        self.distances.extend(values);
        let added = self.distances.len() - start;
        match garment {
            Some(g) if !self.unlabelled => {
                if g.len() != added {
                    self.distances.truncate(start);
                    return Err(EvalError::Invalid(format!(
                        "{} garment flags for {added} distances",
                        g.len()
                    )));
                }
                self.garment.extend_from_slice(g);
            }
            Some(_) => {}
            None => {
                self.unlabelled = true;
                self.garment.clear();
            }
        }
        self.frames += 1;
        Ok(())
    }

    /// Appends `other`'s frames after this one's (frames evaluated in parallel are merged in
    /// frame order, so the statistics equal a serial pass's).
    pub fn merge(&mut self, other: ErrorSamples) {
        self.distances.extend(other.distances);
        self.unlabelled |= other.unlabelled;
        if self.unlabelled {
            self.garment.clear();
        } else {
            self.garment.extend(other.garment);
        }
        self.frames += other.frames;
    }

    /// The statistics in millimetres; `None` without samples.
    pub fn finish(&self) -> Option<GeometryError> {
        let all = stats(self.distances.clone())?;
        let split = !self.unlabelled && self.garment.len() == self.distances.len();
        let part = |want: bool| {
            let d: Vec<f32> = (self.distances.iter().zip(&self.garment))
                .filter(|(_, &g)| g == want)
                .map(|(&d, _)| d)
                .collect();
            stats(d)
        };
        Some(GeometryError {
            mean: all.mean,
            p95: all.p95,
            garment: if split { part(true) } else { None },
            body: if split { part(false) } else { None },
            frames: self.frames,
        })
    }
}

/// Mean and p95 of `d` (metres) in millimetres; `None` when empty.
fn stats(mut d: Vec<f32>) -> Option<ErrorStats> {
    if d.is_empty() {
        return None;
    }
    let mean = d.iter().map(|&x| x as f64).sum::<f64>() / d.len() as f64;
    let k = ((d.len() as f64 * 0.95).ceil() as usize).clamp(1, d.len()) - 1;
    let (_, p95, _) = d.select_nth_unstable_by(k, f32::total_cmp);
    Some(ErrorStats {
        mean: mean * 1000.0,
        p95: *p95 as f64 * 1000.0,
    })
}

/// The character's loose-garment vertices and triangles.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GarmentMask {
    /// Per vertex `[N]`: a loose-garment label.
    pub vertices: Vec<bool>,
    /// Per triangle `[F]`: at least two of its three corners are garment vertices.
    pub faces: Vec<bool>,
}

impl GarmentMask {
    /// The mask of `labels: [N]` (one human-parsing label per template vertex) on
    /// `faces: [F][3]`; errors when a face names a vertex without a label.
    pub fn new(labels: &[u8], faces: &[[u32; 3]]) -> Result<GarmentMask, EvalError> {
        let vertices: Vec<bool> = labels.iter().map(|&l| is_loose_garment(l)).collect();
        let faces = faces
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let mut n = 0;
                for &v in f {
                    let g = vertices.get(v as usize).ok_or_else(|| {
                        EvalError::Invalid(format!(
                            "segmentation: face {i} names vertex {v}, the segmentation labels {} vertices",
                            vertices.len()
                        ))
                    })?;
                    n += usize::from(*g);
                }
                Ok(n >= 2)
            })
            .collect::<Result<Vec<bool>, EvalError>>()?;
        Ok(GarmentMask { vertices, faces })
    }

    /// The mask of a character: `None` without a segmentation.
    pub fn of_character(
        character: &ddc_character::Character,
    ) -> Result<Option<GarmentMask>, EvalError> {
        let Some(labels) = &character.segmentation else {
            return Ok(None);
        };
        let n = character.mesh.vertex_count();
        if labels.len() != n {
            return Err(EvalError::Invalid(format!(
                "segmentation: {} labels for {n} template vertices",
                labels.len()
            )));
        }
        GarmentMask::new(labels, &character.mesh.faces).map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garment_and_body_statistics_on_a_labelled_mesh() {
        // Two triangles sharing an edge: vertices 0, 1, 2 skirt (12), vertex 3 arm (14), so
        // face 0 is garment (3 of 3) and face 1 = (1, 3, 2) too (2 of 3); face 2 = (1, 3, 4)
        // with vertex 4 hair (2) is body (1 of 3).
        let labels = [12u8, 12, 12, 14, 2];
        let faces = [[0, 1, 2], [1, 3, 2], [1, 3, 4]];
        let mask = GarmentMask::new(&labels, &faces).unwrap();
        assert_eq!(mask.vertices, [true, true, true, false, false]);
        assert_eq!(mask.faces, [true, true, false]);
        assert!(GarmentMask::new(&labels[..2], &faces).is_err());

        // Garment vertices off by 1, 2, 3 mm, body vertices by 10 and 20 mm.
        let mut e = ErrorSamples::default();
        let d = [1e-3f32, 2e-3, 3e-3, 10e-3, 20e-3];
        e.push_frame(d, Some(&mask.vertices)).unwrap();
        let s = e.finish().unwrap();
        let near = |a: f64, b: f64| (a - b).abs() < 1e-4;
        assert!(near(s.mean, 7.2), "mean {} vs 7.2", s.mean);
        assert!(near(s.p95, 20.0), "p95 {} vs 20", s.p95);
        let (g, b) = (s.garment.unwrap(), s.body.unwrap());
        assert!(near(g.mean, 2.0) && near(g.p95, 3.0), "garment {g:?}");
        assert!(near(b.mean, 15.0) && near(b.p95, 20.0), "body {b:?}");
        assert_eq!(s.frames, 1);
        // Flags that do not match the distances are refused and change nothing.
        assert!(e.push_frame(d, Some(&mask.vertices[..2])).is_err());
        assert_eq!(e.finish().unwrap(), s);
    }

    #[test]
    fn without_segmentation_only_mean_and_p95() {
        let mut e = ErrorSamples::default();
        assert!(e.finish().is_none());
        e.push_frame([1e-3f32, 3e-3], None).unwrap();
        let s = e.finish().unwrap();
        assert!((s.mean - 2.0).abs() < 1e-4, "mean {}", s.mean);
        assert!(s.garment.is_none() && s.body.is_none(), "{s:?}");
        // Only garment samples: no body statistics.
        let mut e = ErrorSamples::default();
        e.push_frame([1e-3f32], Some(&[true])).unwrap();
        let s = e.finish().unwrap();
        assert!(s.garment.is_some() && s.body.is_none(), "{s:?}");
    }
}
