//! Per-feature standardisation statistics (mean, standard deviation) over a motion set.
//!
//! Networks train better on inputs of zero mean and unit variance; M_eg mixes radians with
//! metres and M_delta holds absolute positions. This is optional: the paper does not say it
//! standardises. Statistics are per **column** of a row-major `[rows, C]` feature matrix,
//! pooling rows: for M_eg (C = 6(F+1)) all nodes share one mean/std per feature, which suits
//! the weight-shared graph convolutions; for per-node statistics pass each sample as a single
//! row of width K·6(F+1).
//!
//! Columns whose std is below `min_std` (constant features such as ẑ_t = 0 at the current
//! frame) get std 1, so standardising them only subtracts the mean instead of amplifying
//! rounding noise.

use crate::error::{check_len, MotionError, Result};
use serde::{Deserialize, Serialize};

/// Streaming mean/variance per column (Welford, in f64).
#[derive(Debug, Clone, PartialEq)]
pub struct StatsAccumulator {
    count: u64,
    mean: Vec<f64>,
    m2: Vec<f64>,
}

/// Mean and std per column `[C]`, serialisable (stored next to a network checkpoint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureStats {
    /// Mean per column `[C]`.
    pub mean: Vec<f32>,
    /// Standard deviation per column `[C]` (population, floored as in the module docs).
    pub std: Vec<f32>,
    /// Rows the statistics were computed from.
    pub count: u64,
}

impl StatsAccumulator {
    /// An empty accumulator for `width` columns.
    pub fn new(width: usize) -> StatsAccumulator {
        StatsAccumulator {
            count: 0,
            mean: vec![0.0; width],
            m2: vec![0.0; width],
        }
    }

    /// Adds the rows of `features: [rows, C]` (length a multiple of C; finite values).
    pub fn add_rows(&mut self, features: &[f32]) -> Result<()> {
        let c = self.mean.len();
        if c == 0 || features.len() % c != 0 {
            return Err(MotionError::Length {
                what: "feature rows (multiple of the width)",
                expected: c,
                got: features.len(),
            });
        }
        if let Some(i) = features.iter().position(|v| !v.is_finite()) {
            return Err(MotionError::Invalid {
                what: "features",
                message: format!("element {i} is {}", features[i]),
            });
        }
        for row in features.chunks_exact(c) {
            self.count += 1;
            let n = self.count as f64;
            for ((m, m2), &x) in self.mean.iter_mut().zip(&mut self.m2).zip(row) {
                let d = x as f64 - *m;
                *m += d / n;
                *m2 += d * (x as f64 - *m);
            }
        }
        Ok(())
    }

    /// Rows added so far.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The statistics; columns with std < `min_std` get std 1. Errors when empty.
    pub fn finish(&self, min_std: f32) -> Result<FeatureStats> {
        if self.count == 0 {
            return Err(MotionError::Invalid {
                what: "feature statistics",
                message: "no rows were added".into(),
            });
        }
        let n = self.count as f64;
        let std = self
            .m2
            .iter()
            .map(|m2| {
                let s = (m2 / n).sqrt() as f32;
                if s < min_std {
                    1.0
                } else {
                    s
                }
            })
            .collect();
        Ok(FeatureStats {
            mean: self.mean.iter().map(|&m| m as f32).collect(),
            std,
            count: self.count,
        })
    }
}

impl FeatureStats {
    /// C, the number of columns.
    pub fn width(&self) -> usize {
        self.mean.len()
    }

    /// Checks equal lengths and finite, positive stds (e.g. after deserialising).
    pub fn validate(&self) -> Result<()> {
        check_len("feature stats std", self.mean.len(), self.std.len())?;
        let bad = self.mean.iter().any(|m| !m.is_finite())
            || self.std.iter().any(|s| !s.is_finite() || *s <= 0.0);
        if bad {
            return Err(MotionError::Invalid {
                what: "feature statistics",
                message: "non-finite mean or non-positive std".into(),
            });
        }
        Ok(())
    }

    /// x ← (x − mean) / std per column of `features: [rows, C]` (in place).
    pub fn standardise(&self, features: &mut [f32]) -> Result<()> {
        self.check_rows(features.len())?;
        for row in features.chunks_exact_mut(self.width()) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = (*x - m) / s;
            }
        }
        Ok(())
    }

    /// x ← x · std + mean, the inverse of [`FeatureStats::standardise`] (in place).
    pub fn unstandardise(&self, features: &mut [f32]) -> Result<()> {
        self.check_rows(features.len())?;
        for row in features.chunks_exact_mut(self.width()) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = *x * s + m;
            }
        }
        Ok(())
    }

    fn check_rows(&self, len: usize) -> Result<()> {
        self.validate()?;
        let c = self.width();
        if c == 0 || len % c != 0 {
            return Err(MotionError::Length {
                what: "feature rows (multiple of the width)",
                expected: c,
                got: len,
            });
        }
        Ok(())
    }
}
