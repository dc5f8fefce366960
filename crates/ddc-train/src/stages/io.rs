//! Checkpoint file helpers shared by the stages: every stage folder holds its module(s) as
//! burnpack, its Adam state and a step counter.
//!
//! Files are read into memory before loading: a burnpack loaded straight from its path reads
//! tensor bytes lazily, so overwriting or removing the checkpoint (the next `save` into the
//! same run folder) would break the loaded module.

use super::StageError;
use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use std::path::Path;

/// A [`StageError::Checkpoint`] naming `path`.
pub(crate) fn error(path: &Path, e: &dyn std::fmt::Display) -> StageError {
    StageError::Checkpoint {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn read_bytes(path: &Path) -> Result<Bytes, StageError> {
    let v = std::fs::read(path).map_err(|e| error(path, &e))?;
    Ok(Bytes::from_bytes_vec(v))
}

/// Creates the checkpoint folder `dir`.
pub(crate) fn create_dir(dir: &Path) -> Result<(), StageError> {
    std::fs::create_dir_all(dir).map_err(|e| error(dir, &e))
}

/// Loads `module`'s parameters from the burnpack file `path` (read into memory first).
pub(crate) fn load_module<M: Module>(module: M, path: &Path) -> Result<M, StageError> {
    let record = ModuleRecord::from_bytes(read_bytes(path)?).map_err(|e| error(path, &e))?;
    module.try_load_record(record).map_err(|e| error(path, &e))
}

/// Writes the optimiser state and the step counter.
pub(crate) fn save_optim_and_steps(
    optim: &ModuleOptimizer,
    optim_path: &Path,
    steps: u64,
    steps_path: &Path,
) -> Result<(), StageError> {
    optim.save(optim_path).map_err(|e| error(optim_path, &e))?;
    std::fs::write(steps_path, steps.to_string()).map_err(|e| error(steps_path, &e))
}

/// Reads what [`save_optim_and_steps`] wrote.
pub(crate) fn load_optim_and_steps(
    optim: ModuleOptimizer,
    optim_path: &Path,
    steps_path: &Path,
) -> Result<(ModuleOptimizer, u64), StageError> {
    let optim = optim
        .from_bytes(read_bytes(optim_path)?)
        .map_err(|e| error(optim_path, &e))?;
    let text = std::fs::read_to_string(steps_path).map_err(|e| error(steps_path, &e))?;
    let steps = text.trim().parse().map_err(|e| error(steps_path, &e))?;
    Ok((optim, steps))
}
