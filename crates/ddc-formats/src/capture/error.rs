//! The typed error of the capture layout: the path guard, `capture.toml` and discovery.

use ddc_core::InputError;
use std::path::PathBuf;

/// What went wrong resolving or reading a capture's layout. Nothing here panics on bad input.
#[derive(Debug, Clone, thiserror::Error)]
pub enum CaptureLayoutError {
    /// A path resolves into the capture's `groundTruth/` folder, which only evaluation may
    /// read. Raised by [`super::PathGuard`] before anything is opened.
    #[error("{0}: refusing to read under groundTruth/ (evaluation data, never training input)")]
    GroundTruth(PathBuf),
    /// A file of the capture names a path outside the capture folder (after resolving `..`
    /// and symlinks), and the guard was not told to allow that
    /// ([`super::PathGuard::allowing_outside`]).
    #[error(
        "{path}: named by {named_by}, lies outside the capture (pass --allow-outside-capture to read it)"
    )]
    OutsideCapture {
        /// The path named.
        path: PathBuf,
        /// The file that names it.
        named_by: PathBuf,
    },
    /// A file could not be read (or is not UTF-8 text).
    #[error(transparent)]
    Input(#[from] InputError),
    /// `capture.toml` is malformed or inconsistent (the message names the field or line).
    #[error("{path}: {message}")]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The folder does not look like a capture (missing or ambiguous files or folders).
    #[error("{path}: {message}")]
    Layout {
        /// The folder or file concerned.
        path: PathBuf,
        /// What is missing or ambiguous.
        message: String,
    },
    /// An I/O failure outside the typed readers (listing folders, the working directory).
    #[error("{path}: {message}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The system's message.
        message: String,
    },
}

impl CaptureLayoutError {
    /// An [`CaptureLayoutError::Io`] naming `path`.
    pub fn io(path: impl Into<PathBuf>, e: &std::io::Error) -> Self {
        CaptureLayoutError::Io {
            path: path.into(),
            message: e.to_string(),
        }
    }

    /// A [`CaptureLayoutError::Layout`] naming `path`.
    pub fn layout(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        CaptureLayoutError::Layout {
            path: path.into(),
            message: message.into(),
        }
    }

    /// A [`CaptureLayoutError::Manifest`] naming `path`.
    pub fn manifest(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        CaptureLayoutError::Manifest {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// Result alias of the capture layout.
pub type Result<T> = std::result::Result<T, CaptureLayoutError>;
