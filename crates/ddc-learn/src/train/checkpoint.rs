//! Checkpoints: `checkpoints/<stage>/step_<n>/` holding the model (`model.bpk`, burnpack via
//! `Module::save_file`), the optimiser state (`optim.bpk`, `ModuleOptimizer::to_record`) and
//! `state.json` (step, RNG state). A checkpoint is built in a hidden temporary folder and
//! renamed into place, so a folder named `step_<n>` is always complete.

use super::error::{Result, TrainError};
use crate::capture::Rng;
use burn::module::Module;
use burn::optim::{ModuleOptimizer, OptimizerRecord};
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `state.json` of a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointState {
    /// `ddc-checkpoint-1`.
    pub format: String,
    /// Stage name.
    pub stage: String,
    /// Steps done (the next step is `step + 1`).
    pub step: u64,
    /// The stage's iteration count when written.
    pub iterations: u64,
    /// The stage RNG after `step`.
    pub rng: Rng,
    /// Steps skipped so far for non-finite losses or gradients.
    pub skipped: u64,
}

const FORMAT: &str = "ddc-checkpoint-1";

/// The folder of the checkpoint after `step`.
pub fn checkpoint_path(stage_dir: &Path, step: u64) -> PathBuf {
    stage_dir.join(format!("step_{step:08}"))
}

/// The complete checkpoints of a stage folder, `(step, folder)` ascending.
pub fn list_checkpoints(stage_dir: &Path) -> Result<Vec<(u64, PathBuf)>> {
    if !stage_dir.is_dir() {
        return Ok(Vec::new());
    }
    let rd = std::fs::read_dir(stage_dir).map_err(|e| TrainError::io(stage_dir, e))?;
    let mut v: Vec<(u64, PathBuf)> = rd
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let step = name.strip_prefix("step_")?.parse().ok()?;
            Some((step, e.path()))
        })
        .collect();
    v.sort();
    Ok(v)
}

fn ckpt_err(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Checkpoint {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes a checkpoint of `model`, `optim` and `state` atomically, then keeps only the
/// `keep` newest checkpoints of the stage. Returns its folder.
pub fn save_checkpoint<M: Module + Clone>(
    stage_dir: &Path,
    model: &M,
    optim: &ModuleOptimizer,
    state: &CheckpointState,
    keep: usize,
) -> Result<PathBuf> {
    std::fs::create_dir_all(stage_dir).map_err(|e| TrainError::io(stage_dir, e))?;
    let dest = checkpoint_path(stage_dir, state.step);
    let tmp = stage_dir.join(format!(
        ".tmp_step_{:08}_{}",
        state.step,
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| TrainError::io(&tmp, e))?;
    let fill = || -> Result<()> {
        model
            .clone()
            .save_file(tmp.join("model.bpk"))
            .map_err(|e| ckpt_err(&tmp, e))?;
        optim
            .to_record()
            .save(tmp.join("optim.bpk"))
            .map_err(|e| ckpt_err(&tmp, e))?;
        let json = serde_json::to_vec_pretty(state).map_err(|e| ckpt_err(&tmp, e))?;
        super::run::write_atomic(&tmp.join("state.json"), &json)?;
        // A checkpoint of the same step from a crashed session is replaced.
        if dest.exists() {
            std::fs::remove_dir_all(&dest).map_err(|e| TrainError::io(&dest, e))?;
        }
        std::fs::rename(&tmp, &dest).map_err(|e| TrainError::io(&dest, e))
    };
    if let Err(e) = fill() {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    let all = list_checkpoints(stage_dir)?;
    for (_, old) in all.iter().take(all.len().saturating_sub(keep.max(1))) {
        let _ = std::fs::remove_dir_all(old);
    }
    Ok(dest)
}

/// Loads the checkpoint in `dir` into `model` and `optim` (built as for a fresh run, same
/// architecture): the loaded model keeps the saved parameter ids, so the optimiser state
/// (keyed by them) attaches to the right parameters.
pub fn load_checkpoint<M: Module>(
    dir: &Path,
    model: M,
    optim: ModuleOptimizer,
) -> Result<(M, ModuleOptimizer, CheckpointState)> {
    let state_path = dir.join("state.json");
    let bytes = std::fs::read(&state_path).map_err(|e| TrainError::io(&state_path, e))?;
    let state: CheckpointState =
        serde_json::from_slice(&bytes).map_err(|e| ckpt_err(&state_path, e))?;
    if state.format != FORMAT {
        return Err(ckpt_err(
            &state_path,
            format!("format `{}`, expected `{FORMAT}`", state.format),
        ));
    }
    // Read the files into memory: a burnpack loaded from its path reads tensor bytes lazily,
    // and this checkpoint folder may be pruned or replaced while the loaded model lives on.
    let bytes = |name: &str| -> Result<Bytes> {
        let p = dir.join(name);
        let v = std::fs::read(&p).map_err(|e| TrainError::io(&p, e))?;
        Ok(Bytes::from_bytes_vec(v))
    };
    let record = ModuleRecord::from_bytes(bytes("model.bpk")?).map_err(|e| ckpt_err(dir, e))?;
    let model = model
        .try_load_record(record)
        .map_err(|e| ckpt_err(dir, e))?;
    let record = OptimizerRecord::from_bytes(bytes("optim.bpk")?).map_err(|e| ckpt_err(dir, e))?;
    Ok((model, optim.load_record(record), state))
}

impl CheckpointState {
    pub(crate) fn new(stage: &str, step: u64, iterations: u64, rng: &Rng, skipped: u64) -> Self {
        CheckpointState {
            format: FORMAT.into(),
            stage: stage.into(),
            step,
            iterations,
            rng: rng.clone(),
            skipped,
        }
    }
}
