//! The typed errors of the ground-truth files, naming the file and the line or field.

use std::path::{Path, PathBuf};

/// Why the bytes of a `.gtmesh` file are not a ground-truth mesh file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Shorter than the 24-byte header.
    #[error("{len} bytes: shorter than the 24-byte header")]
    Truncated {
        /// The file's length in bytes.
        len: usize,
    },
    /// The first 8 bytes are not [`crate::MAGIC`].
    #[error("bad magic (not a ground-truth mesh file)")]
    Magic,
    /// The header states frames of zero vertices: nothing to read, and a count of empty
    /// frames no length check bounds.
    #[error("header says {frames} frames of 0 vertices")]
    NoVertices {
        /// Frame count F of the header.
        frames: usize,
    },
    /// The length disagrees with the header's frame and vertex counts.
    #[error("header says {frames} frames × {vertices} vertices, but the file has {len} bytes")]
    Size {
        /// Frame count F of the header.
        frames: usize,
        /// Vertex count N of the header.
        vertices: usize,
        /// The file's length in bytes.
        len: usize,
    },
}

/// What went wrong reading or writing a capture's ground truth.
#[derive(Debug, Clone, thiserror::Error)]
pub enum GroundTruthError {
    /// A file could not be read, or a folder listed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's message.
        message: String,
    },
    /// A `.gtmesh` file is malformed.
    #[error("{path}: {source}")]
    Mesh {
        /// The file.
        path: PathBuf,
        /// What is wrong with its bytes.
        #[source]
        source: DecodeError,
    },
    /// `ground_truth.toml` is not valid TOML or misses a field (the message names it).
    #[error("{path}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Syntax {
        /// The manifest file.
        path: PathBuf,
        /// 1-based line of the error, when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A field of `ground_truth.toml` has an unusable value.
    #[error("{path}: field `{field}`: {message}")]
    Field {
        /// The manifest file.
        path: PathBuf,
        /// The field, e.g. `format` or `motions[2].file`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A mesh file's frames are not the ones the manifest gives its motion.
    #[error("{path}: frames {got_first}..{got_first}+{got_count}, the manifest says {expected_first}..{expected_first}+{expected_count}")]
    Frames {
        /// The mesh file.
        path: PathBuf,
        /// The manifest's first global frame index.
        expected_first: usize,
        /// The manifest's frame count.
        expected_count: usize,
        /// The file's first global frame index.
        got_first: usize,
        /// The file's frame count.
        got_count: usize,
    },
    /// A mesh file's vertex count disagrees with the manifest's.
    #[error("{path}: {got} vertices per frame, the manifest says {expected}")]
    Vertices {
        /// The mesh file.
        path: PathBuf,
        /// The manifest's vertex count.
        expected: usize,
        /// The file's.
        got: usize,
    },
    /// Writing a file failed (serialising, or the atomic write).
    #[error("{path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl GroundTruthError {
    /// A [`GroundTruthError::Io`] from the bounded reader's error (its path and its message
    /// once, not the whole error text inside another).
    pub(crate) fn input(e: ddc_core::InputError) -> Self {
        GroundTruthError::Io {
            path: e.file,
            message: format!("{}: {}", e.kind.as_str(), e.message),
        }
    }

    /// A [`GroundTruthError::Write`] from the atomic writer's error, naming `path` once.
    pub(crate) fn write(path: &Path, e: ddc_core::InputError) -> Self {
        GroundTruthError::Write {
            path: path.to_path_buf(),
            message: e.message,
        }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, GroundTruthError>;
