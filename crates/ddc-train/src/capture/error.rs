//! The typed error of capture loading.

use ddc_core::InputError;
use ddc_formats::capture::CaptureLayoutError;
use std::path::PathBuf;

/// What went wrong reading a capture. Every loader function returns this instead of panicking.
///
/// The layout's own errors (the ground-truth guard, the manifest, discovery, listing folders)
/// are wrapped whole in [`CaptureError::Layout`], so each kind is defined once, in
/// `ddc_formats::capture`.
#[derive(Debug, Clone, thiserror::Error)]
pub enum CaptureError {
    /// The capture's layout: a path under `groundTruth/`
    /// ([`CaptureLayoutError::GroundTruth`]), a malformed manifest, a missing or ambiguous
    /// file or folder, or an I/O failure outside the typed readers.
    /// (A layout error that is an unreadable file becomes [`CaptureError::Input`].)
    #[error(transparent)]
    Layout(CaptureLayoutError),
    /// A file could not be read or parsed (Skeletool files, images).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The character could not be built from its files.
    #[error(transparent)]
    Character(#[from] ddc_character::CharacterError),
    /// The capture has no frames or no cameras in the split asked for (a DynaCap-style capture
    /// without `capture.toml` has only its training split; a manifest may list no held-out
    /// cameras or motions). Evaluation skips such a split; every other error is reported.
    #[error("{}: {what}", root.display())]
    NoSuchSplit {
        /// The capture folder.
        root: PathBuf,
        /// What the split lacks.
        what: String,
    },
    /// A caller argument is unusable (camera or frame index out of range, zero batch).
    #[error("{0}")]
    Invalid(String),
}

/// The layout's errors are wrapped whole, except an unreadable file, which is an
/// [`CaptureError::Input`] wherever it was read.
impl From<CaptureLayoutError> for CaptureError {
    fn from(e: CaptureLayoutError) -> Self {
        match e {
            CaptureLayoutError::Input(e) => CaptureError::Input(e),
            e => CaptureError::Layout(e),
        }
    }
}

impl CaptureError {
    /// True when the error is the ground-truth guard's refusal.
    pub fn is_ground_truth(&self) -> bool {
        matches!(
            self,
            CaptureError::Layout(CaptureLayoutError::GroundTruth(_))
        )
    }

    /// True when the capture lacks the split asked for ([`CaptureError::NoSuchSplit`]).
    pub fn is_no_such_split(&self) -> bool {
        matches!(self, CaptureError::NoSuchSplit { .. })
    }

    pub(crate) fn no_such_split(root: &std::path::Path, what: &str) -> Self {
        CaptureError::NoSuchSplit {
            root: root.to_path_buf(),
            what: what.to_string(),
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, e: &std::io::Error) -> Self {
        CaptureLayoutError::io(path, e).into()
    }

    pub(crate) fn layout(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        CaptureLayoutError::layout(path, message).into()
    }

    pub(crate) fn manifest(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        CaptureLayoutError::manifest(path, message).into()
    }
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, CaptureError>;
