//! The studio's typed error.

use std::path::PathBuf;

/// What can go wrong while building or writing a synthetic capture.
#[derive(Debug, thiserror::Error)]
pub enum StudioError {
    /// The output folder exists, is not empty, and `overwrite` was not given.
    #[error("output folder {0} is not empty (pass overwrite to replace it)")]
    NotEmpty(PathBuf),
    /// A file-system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A reader or writer of `ddc-formats`, or an atomic file write, failed (the error names
    /// the file).
    #[error(transparent)]
    Format(#[from] ddc_core::InputError),
    /// The character or motion handed to the studio is unusable (empty mesh, bad indices, …).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// Encoding an image failed.
    #[error("image {path}: {message}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// Writing `capture.toml` failed.
    #[error(transparent)]
    Capture(#[from] ddc_formats::capture::CaptureLayoutError),
    /// Writing a ground-truth file failed.
    #[error(transparent)]
    GroundTruth(#[from] ddc_groundtruth::GroundTruthError),
}

impl StudioError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        StudioError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result alias of the studio.
pub type Result<T> = std::result::Result<T, StudioError>;
