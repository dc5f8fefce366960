//! The allowed range of every config value ([`TrainConfig::validate`], [`LIMITS`]): a
//! value that would make a run hang or allocate without bound is refused before anything
//! runs, naming the key and the range.

use super::config::TrainConfig;
use super::error::{Result, TrainError};

impl TrainConfig {
    /// Rejects every value outside its range, naming the key and the range (see
    /// [`LIMITS`]): iterations, batch sizes, cameras per step, resolution, checkpoint
    /// interval and count; learning rates in (0, [`MAX_LR`]]; loss weights finite in
    /// [0, [`MAX_WEIGHT`]]. A value that would make a run hang or allocate without bound is
    /// refused here, before anything runs.
    pub fn validate(&self) -> Result<()> {
        let ints: [(&str, u64); 12] = [
            ("data.resolution", u64::from(self.data.resolution)),
            ("data.cameras_per_step", self.data.cameras_per_step as u64),
            ("checkpoints.every", self.checkpoints.every),
            ("checkpoints.keep", self.checkpoints.keep as u64),
            ("egnet.iterations", self.egnet.iterations),
            ("egnet.batch_size", self.egnet.batch_size as u64),
            ("lighting.iterations", self.lighting.iterations),
            ("lighting.batch_size", self.lighting.batch_size as u64),
            ("deltanet.iterations", self.deltanet.iterations),
            ("deltanet.batch_size", self.deltanet.batch_size as u64),
            ("texnet.iterations", self.texnet.iterations),
            ("texnet.batch_size", self.texnet.batch_size as u64),
        ];
        for (key, v) in ints {
            let (lo, hi) = limit(key);
            if !(lo..=hi).contains(&v) {
                return Err(out_of_range(key, &v.to_string(), &format!("{lo}–{hi}")));
            }
        }
        for (key, f) in [
            ("egnet.lr_final_fraction", self.egnet.lr_final_fraction),
            (
                "lighting.lr_final_fraction",
                self.lighting.lr_final_fraction,
            ),
            (
                "deltanet.lr_final_fraction",
                self.deltanet.lr_final_fraction,
            ),
            ("texnet.lr_final_fraction", self.texnet.lr_final_fraction),
        ] {
            if !(f.is_finite() && f > 0.0 && f <= 1.0) {
                return Err(out_of_range(key, &f.to_string(), "(0, 1]"));
            }
        }
        let lrs = [
            ("egnet.lr", self.egnet.lr),
            ("lighting.lr", self.lighting.lr),
            ("deltanet.lr", self.deltanet.lr),
            ("texnet.lr", self.texnet.lr),
        ];
        for (key, v) in lrs {
            if !(v.is_finite() && v > 0.0 && v <= MAX_LR) {
                return Err(out_of_range(key, &v.to_string(), &format!("(0, {MAX_LR}]")));
            }
        }
        let (e, l, d, t) = (
            &self.egnet.weights,
            &self.lighting.weights,
            &self.deltanet.weights,
            &self.texnet.weights,
        );
        let weights = [
            ("egnet.weights.silhouette", e.silhouette),
            ("egnet.weights.arap", e.arap),
            ("egnet.weights.rigid", e.rigid),
            ("lighting.weights.rgb", l.rgb),
            ("deltanet.weights.chroma", d.chroma),
            ("deltanet.weights.silhouette", d.silhouette),
            ("deltanet.weights.laplacian", d.laplacian),
            ("deltanet.weights.displacement", d.displacement),
            ("texnet.weights.photometric", t.photometric),
        ];
        for (key, v) in weights {
            if !(v.is_finite() && (0.0..=MAX_WEIGHT).contains(&v)) {
                return Err(out_of_range(
                    key,
                    &v.to_string(),
                    &format!("0–{MAX_WEIGHT:e}"),
                ));
            }
        }
        Ok(())
    }
}

/// Allowed ranges `(key, lowest, highest)` of the integer settings, inclusive.
pub const LIMITS: [(&str, u64, u64); 6] = [
    // 8 pixels is the smallest silhouette worth a distance transform; 4096 is 8× the
    // paper's 512 (a 4096² float image per camera is 64 MiB).
    ("data.resolution", 8, 4096),
    // The paper samples 40 of up to ~120 cameras.
    ("data.cameras_per_step", 1, 1024),
    ("checkpoints.every", 1, MAX_ITERATIONS),
    ("checkpoints.keep", 1, 1000),
    ("iterations", 1, MAX_ITERATIONS),
    // The paper's largest batch is 40 frames.
    ("batch_size", 1, 1024),
];

/// Most optimiser steps of one stage (the paper's longest, TexNet, is 720k).
pub const MAX_ITERATIONS: u64 = 1_000_000_000;

/// Largest learning rate accepted (Adam at 1 diverges at once; the paper uses 1e-4).
pub const MAX_LR: f64 = 1.0;

/// Largest loss weight accepted (the paper's largest is the Laplacian's 1e5).
pub const MAX_WEIGHT: f64 = 1e12;

/// The `(lowest, highest)` of `key` in [`LIMITS`] (a stage's `iterations` / `batch_size`
/// by its last component).
fn limit(key: &str) -> (u64, u64) {
    let last = key.rsplit('.').next().unwrap_or(key);
    LIMITS
        .iter()
        .find(|(k, _, _)| *k == key || (*k == last && matches!(last, "iterations" | "batch_size")))
        .map_or((0, u64::MAX), |&(_, lo, hi)| (lo, hi))
}

pub(crate) fn out_of_range(key: &str, value: &str, range: &str) -> TrainError {
    TrainError::Config(format!(
        "`{key}` = {value} is outside the allowed range {range}"
    ))
}
