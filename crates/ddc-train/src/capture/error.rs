//! The typed error of capture loading.

use ddc_core::InputError;
use ddc_formats::capture::CaptureLayoutError;
use std::path::PathBuf;

/// What went wrong reading a capture. Every loader function returns this instead of panicking.
#[derive(Debug, Clone, thiserror::Error)]
pub enum CaptureError {
    /// A path resolves into the capture's `groundTruth/` folder, which only evaluation may
    /// read. Raised by [`super::PathGuard`] before anything is opened.
    #[error("{0}: refusing to read under groundTruth/ (evaluation data, never training input)")]
    GroundTruth(PathBuf),
    /// A file could not be read or parsed (Skeletool files, images).
    #[error(transparent)]
    Input(#[from] InputError),
    /// `capture.toml` is malformed or inconsistent with the files it names.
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
    /// The character could not be built from its files.
    #[error(transparent)]
    Character(#[from] ddc_character::CharacterError),
    /// An I/O failure outside the typed readers (listing folders, writing the cache).
    #[error("{path}: {message}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The system's message.
        message: String,
    },
    /// A caller argument is unusable (camera or frame index out of range, zero batch).
    #[error("{0}")]
    Invalid(String),
}

/// The layout's errors (`ddc_formats::capture`: guard, manifest, discovery) are the loader's,
/// variant for variant.
impl From<CaptureLayoutError> for CaptureError {
    fn from(e: CaptureLayoutError) -> Self {
        match e {
            CaptureLayoutError::GroundTruth(p) => CaptureError::GroundTruth(p),
            CaptureLayoutError::Input(e) => CaptureError::Input(e),
            CaptureLayoutError::Manifest { path, message } => {
                CaptureError::Manifest { path, message }
            }
            CaptureLayoutError::Layout { path, message } => CaptureError::Layout { path, message },
            CaptureLayoutError::Io { path, message } => CaptureError::Io { path, message },
        }
    }
}

impl CaptureError {
    pub(crate) fn io(path: impl Into<PathBuf>, e: &std::io::Error) -> Self {
        CaptureError::Io {
            path: path.into(),
            message: e.to_string(),
        }
    }

    pub(crate) fn layout(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        CaptureError::Layout {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, CaptureError>;
