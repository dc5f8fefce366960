//! The checkpoint layout of a stage: `checkpoints/<stage>/step_<n>/`, one folder per
//! checkpoint, written by the stage itself (its modules as burnpack, its optimiser state and
//! step counter; see `crate::stages`) into a hidden temporary folder renamed into place, so a
//! folder named `step_<n>` is always complete.

use super::error::{Result, TrainError};
use std::path::{Path, PathBuf};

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
