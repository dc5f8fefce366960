//! The typed error of training runs.

use std::path::PathBuf;

/// What went wrong with a run folder: its config, its files, its plots.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The config TOML does not parse or holds unknown keys or bad values.
    #[error("config: {0}")]
    Config(String),
    /// The run folder holds a `config.toml` different from the one given.
    #[error("{0}: the run folder's config.toml differs from this config (use another folder, or open the run to resume it)")]
    ConfigMismatch(PathBuf),
    /// The run folder holds a run that has started (checkpoints or logged steps), and the
    /// caller asked for a fresh one.
    #[error("{0}: already holds a run; pass --resume to continue it")]
    RunExists(PathBuf),
    /// `--resume` onto a capture other than the one the run was trained on: the
    /// fingerprints of their `capture.toml` and calibration differ.
    #[error(
        "{capture}: not the capture run {run} was trained on (capture fingerprint {found:016x}, \
         the run's {expected:016x}); resume with the run's capture or train a new run"
    )]
    CaptureMismatch {
        /// The run folder.
        run: PathBuf,
        /// The capture given.
        capture: PathBuf,
        /// The fingerprint the run recorded.
        expected: u64,
        /// The given capture's fingerprint.
        found: u64,
    },
    /// The capture could not be read to fingerprint it.
    #[error(transparent)]
    Capture(#[from] crate::capture::CaptureError),
    /// A file of the run folder could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The system's message.
        message: String,
    },
    /// A loss plot could not be drawn or written.
    #[error("plot {path}: {message}")]
    Plot {
        /// The PNG file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

impl TrainError {
    pub(crate) fn io(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        TrainError::Io {
            path: path.into(),
            message: e.to_string(),
        }
    }
}

/// Result alias of the run folder.
pub type Result<T> = std::result::Result<T, TrainError>;
