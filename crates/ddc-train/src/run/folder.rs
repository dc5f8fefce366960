//! The run folder:
//! ```text
//! <run>/config.toml                  the full config (every key), written once
//! <run>/metrics.jsonl                one JSON object per step, all stages
//! <run>/checkpoints/<stage>/step_<n>/   the stage's modules, Adam state and step count
//!                                    (e.g. egnet.bpk, egnet-adam.bpk, egnet-steps.txt)
//! <run>/plots/<stage>.png            loss curves
//! <run>/cache/                       derived data (distance images) for read-only captures
//! ```

use super::config::TrainConfig;
use super::error::{Result, TrainError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One line of `metrics.jsonl`. Non-finite losses are written as `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Stage name.
    pub stage: String,
    /// Step number, 1-based.
    pub step: u64,
    /// The total (weighted) loss the optimiser saw.
    pub loss: Option<f64>,
    /// Named loss terms (weighted, as the step function reports them).
    pub losses: BTreeMap<String, Option<f64>>,
    /// Learning rate of the step.
    pub lr: f64,
    /// Steps per second of this session so far.
    pub iters_per_sec: f64,
    /// `true` when the step was skipped (non-finite loss or gradient): no update.
    pub skipped: bool,
}

/// A run folder with its config.
#[derive(Debug, Clone)]
pub struct RunDir {
    root: PathBuf,
    config: TrainConfig,
}

const CONFIG_FILE: &str = "config.toml";
const METRICS_FILE: &str = "metrics.jsonl";

impl RunDir {
    /// Creates the run folder with `config`, or reopens it to resume when its `config.toml`
    /// equals `config` ([`TrainError::ConfigMismatch`] otherwise).
    pub fn create(root: &Path, config: &TrainConfig) -> Result<RunDir> {
        config.validate()?;
        let path = root.join(CONFIG_FILE);
        if path.is_file() {
            let run = RunDir::open(root)?;
            if &run.config != config {
                return Err(TrainError::ConfigMismatch(path));
            }
            return Ok(run);
        }
        std::fs::create_dir_all(root).map_err(|e| TrainError::io(root, e))?;
        write_atomic(&path, config.to_toml_string()?.as_bytes())?;
        Ok(RunDir {
            root: root.to_path_buf(),
            config: config.clone(),
        })
    }

    /// Opens an existing run folder (reads its `config.toml`).
    pub fn open(root: &Path) -> Result<RunDir> {
        let path = root.join(CONFIG_FILE);
        let config = TrainConfig::read_file(&path)?;
        Ok(RunDir {
            root: root.to_path_buf(),
            config,
        })
    }

    /// The run folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The run's config.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// `<run>/metrics.jsonl`.
    pub fn metrics_path(&self) -> PathBuf {
        self.root.join(METRICS_FILE)
    }

    /// `<run>/checkpoints/<stage>`.
    pub fn checkpoint_dir(&self, stage: &str) -> PathBuf {
        self.root.join("checkpoints").join(stage)
    }

    /// `<run>/plots/<stage>.png`.
    pub fn plot_path(&self, stage: &str) -> PathBuf {
        self.root.join("plots").join(format!("{stage}.png"))
    }

    /// `<run>/cache`: where derived data of a read-only capture goes.
    pub fn cache_dir(&self) -> PathBuf {
        self.root.join("cache")
    }

    /// Appends one step record.
    pub fn append_metrics(&self, record: &StepRecord) -> Result<()> {
        let path = self.metrics_path();
        let line = serde_json::to_string(record).map_err(|e| TrainError::io(&path, e))?;
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| TrainError::io(&path, e))?;
        writeln!(f, "{line}").map_err(|e| TrainError::io(&path, e))
    }

    /// Every step record, in file order (a torn last line from a crash is ignored).
    pub fn read_metrics(&self) -> Result<Vec<StepRecord>> {
        let path = self.metrics_path();
        if !path.exists() {
            return Ok(Vec::new());
        }
        let text = std::fs::read_to_string(&path).map_err(|e| TrainError::io(&path, e))?;
        Ok(text
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect())
    }

    /// The records of one stage.
    pub fn stage_metrics(&self, stage: &str) -> Result<Vec<StepRecord>> {
        Ok(self
            .read_metrics()?
            .into_iter()
            .filter(|r| r.stage == stage)
            .collect())
    }

    /// Drops `stage`'s records after `step` (steps a crashed session ran past its last
    /// checkpoint, which the resumed session runs again), keeping one record per step.
    pub(crate) fn truncate_metrics(&self, stage: &str, step: u64) -> Result<()> {
        let all = self.read_metrics()?;
        if !all.iter().any(|r| r.stage == stage && r.step > step) {
            return Ok(());
        }
        let mut text = String::new();
        for r in all.iter().filter(|r| r.stage != stage || r.step <= step) {
            let line =
                serde_json::to_string(r).map_err(|e| TrainError::io(self.metrics_path(), e))?;
            text.push_str(&line);
            text.push('\n');
        }
        write_atomic(&self.metrics_path(), text.as_bytes())
    }
}

/// Writes `bytes` to a temporary file beside `path`, then renames it over `path`.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    ddc_core::atomic::write_atomic_bytes(path, bytes).map_err(|e| TrainError::io(path, e))
}
