//! The run folder:
//! ```text
//! <run>/config.toml                  the full config (every key), written once
//! <run>/metrics.jsonl                one JSON object per step, all stages
//! <run>/checkpoints/<stage>/step_<n>/   the stage's modules, Adam state and step count
//!                                    (e.g. egnet.bpk, egnet-adam.bpk, egnet-steps.txt)
//! <run>/plots/<stage>.png            loss curves
//! <run>/cache/                       derived data (distance images) for read-only captures
//! <run>/capture.fingerprint          the capture the run trains on (`--resume` checks it)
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

/// The file recording the run's capture ([`RunDir::record_capture`]).
pub const FINGERPRINT_FILE: &str = "capture.fingerprint";

/// The first word of [`FINGERPRINT_FILE`].
const FINGERPRINT_HEADER: &str = "ddc-capture-fingerprint-1";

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

    /// A fresh run in `root` with `config`: creates the folder, or reuses one whose run never
    /// started ([`Self::is_started`]: a start that failed before its first checkpoint or
    /// logged step), replacing its `config.toml`. [`TrainError::RunExists`] when the folder
    /// holds a started run.
    pub fn create_fresh(root: &Path, config: &TrainConfig) -> Result<RunDir> {
        config.validate()?;
        let path = root.join(CONFIG_FILE);
        if path.exists() {
            let old = RunDir {
                root: root.to_path_buf(),
                config: config.clone(),
            };
            if old.is_started()? {
                return Err(TrainError::RunExists(root.to_path_buf()));
            }
        }
        std::fs::create_dir_all(root).map_err(|e| TrainError::io(root, e))?;
        write_atomic(&path, config.to_toml_string()?.as_bytes())?;
        Ok(RunDir {
            root: root.to_path_buf(),
            config: config.clone(),
        })
    }

    /// Whether the run has started: a checkpoint folder of any stage, or a logged step.
    pub fn is_started(&self) -> Result<bool> {
        let dir = self.root.join("checkpoints");
        if dir.is_dir() {
            let rd = std::fs::read_dir(&dir).map_err(|e| TrainError::io(&dir, e))?;
            for stage in rd.filter_map(|e| e.ok()) {
                if !super::checkpoint::list_checkpoints(&stage.path())?.is_empty() {
                    return Ok(true);
                }
            }
        }
        Ok(!self.read_metrics()?.is_empty())
    }

    /// Records the capture at `data` as the run's ([`crate::capture::capture_fingerprint`]
    /// in [`FINGERPRINT_FILE`]).
    pub fn record_capture(&self, data: &Path) -> Result<()> {
        let fp = crate::capture::capture_fingerprint(data)?;
        let path = self.root.join(FINGERPRINT_FILE);
        write_atomic(
            &path,
            format!("{FINGERPRINT_HEADER} {fp:016x}\n").as_bytes(),
        )
    }

    /// The recorded capture fingerprint, `None` for a run that predates them.
    pub fn recorded_capture(&self) -> Result<Option<u64>> {
        let path = self.root.join(FINGERPRINT_FILE);
        if !path.exists() {
            return Ok(None);
        }
        let text = ddc_core::input::read_text_bounded(&path, 4096)
            .map_err(|e| TrainError::io(&path, e.message))?;
        let hex = text
            .trim()
            .strip_prefix(FINGERPRINT_HEADER)
            .map(str::trim)
            .and_then(|h| u64::from_str_radix(h, 16).ok());
        match hex {
            Some(v) => Ok(Some(v)),
            None => Err(TrainError::io(&path, "not a capture fingerprint")),
        }
    }

    /// Refuses to continue on `data` when it is not the run's capture
    /// ([`TrainError::CaptureMismatch`]); a run without a recorded fingerprint adopts
    /// `data`'s.
    pub fn check_capture(&self, data: &Path) -> Result<()> {
        let Some(expected) = self.recorded_capture()? else {
            return self.record_capture(data);
        };
        let found = crate::capture::capture_fingerprint(data)?;
        if found != expected {
            return Err(TrainError::CaptureMismatch {
                run: self.root.clone(),
                capture: data.to_path_buf(),
                expected,
                found,
            });
        }
        Ok(())
    }

    /// Removes what a killed run left: temporary checkpoint folders
    /// (`checkpoints/<stage>/.tmp_step_<n>_<pid>`) and temporary files of the atomic writer
    /// (`.<name>.<pid>.<n>.tmp`) anywhere in the run folder, of processes no longer running
    /// (never this one's). Returns what was removed.
    pub fn clean_stale(&self) -> Result<Vec<PathBuf>> {
        let mut removed = Vec::new();
        let mut stack = vec![self.root.clone()];
        while let Some(dir) = stack.pop() {
            let Ok(rd) = std::fs::read_dir(&dir) else {
                continue;
            };
            for e in rd.filter_map(|e| e.ok()) {
                let name = e.file_name().to_string_lossy().into_owned();
                let Ok(kind) = e.file_type() else { continue };
                let stale = stale_pid(&name).is_some_and(|pid| !process_alive(pid));
                if stale {
                    let p = e.path();
                    let r = if kind.is_dir() {
                        std::fs::remove_dir_all(&p)
                    } else {
                        std::fs::remove_file(&p)
                    };
                    r.map_err(|err| TrainError::io(&p, err))?;
                    removed.push(p);
                } else if kind.is_dir() {
                    stack.push(e.path());
                }
            }
        }
        Ok(removed)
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

/// The process id in a temporary name: `.tmp_step_<n>_<pid>` (a checkpoint being written)
/// or `.<name>.<pid>.<n>.tmp` (the atomic writer's).
fn stale_pid(name: &str) -> Option<u32> {
    if let Some(rest) = name.strip_prefix(".tmp_step_") {
        return rest.rsplit('_').next()?.parse().ok();
    }
    let inner = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let mut parts = inner.rsplitn(3, '.');
    let _counter: u64 = parts.next()?.parse().ok()?;
    parts.next()?.parse().ok()
}

/// Whether process `pid` is running (this process always is). Where `/proc` is not
/// mounted, every other process counts as gone.
fn process_alive(pid: u32) -> bool {
    pid == std::process::id()
        || (Path::new("/proc/self").exists() && Path::new(&format!("/proc/{pid}")).exists())
}

/// Writes `bytes` to a temporary file beside `path`, then renames it over `path`.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    ddc_core::atomic::write_atomic_bytes(path, bytes).map_err(|e| TrainError::io(path, e))
}
