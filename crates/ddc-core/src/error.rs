//! The typed error every reader returns for bad input.

use std::fmt;
use std::path::{Path, PathBuf};

/// What went wrong with an input file. Stable: tests and callers match on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// The file could not be read (permissions, not a file, I/O failure).
    Io,
    /// A file referenced by another one (mesh of a `.character`, texture of an `.obj`) is missing.
    MissingFile,
    /// The file ends before a required section, line or token.
    Truncated,
    /// A header or keyword is not what the format requires.
    BadHeader,
    /// A token could not be parsed as the number or keyword the field needs.
    Syntax,
    /// A declared count (joints, vertices, cameras, tokens on a line) disagrees with the data.
    CountMismatch,
    /// A number is NaN or infinite.
    NonFinite,
    /// A name (joint, bone, DOF, parent) refers to nothing defined.
    UnknownName,
    /// An index (vertex, joint, uv, accessor element) is outside its valid range.
    IndexOutOfRange,
    /// A value is well formed but invalid (negative size, zero-length axis, non-monotonic time).
    InvalidValue,
    /// A well-formed feature this reader does not support (e.g. a glTF sparse accessor).
    Unsupported,
    /// A size the file states or has is beyond what the reader accepts (file bytes, element
    /// counts, clip frames, image pixels): refused before anything of that size is allocated.
    TooLarge,
}

impl ErrorKind {
    /// Short lowercase name, used in messages and JSON reports.
    pub fn as_str(self) -> &'static str {
        match self {
            ErrorKind::Io => "io",
            ErrorKind::MissingFile => "missing-file",
            ErrorKind::Truncated => "truncated",
            ErrorKind::BadHeader => "bad-header",
            ErrorKind::Syntax => "syntax",
            ErrorKind::CountMismatch => "count-mismatch",
            ErrorKind::NonFinite => "non-finite",
            ErrorKind::UnknownName => "unknown-name",
            ErrorKind::IndexOutOfRange => "index-out-of-range",
            ErrorKind::InvalidValue => "invalid-value",
            ErrorKind::Unsupported => "unsupported",
            ErrorKind::TooLarge => "too-large",
        }
    }
}

/// Where in the file the problem is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// 1-based line number of a text file.
    Line(usize),
    /// Index of a glTF accessor (or other numbered element of a binary file).
    Accessor(usize),
    /// Byte offset into a binary file.
    Byte(usize),
    /// The file as a whole.
    File,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(l) => write!(f, "line {l}"),
            Location::Accessor(a) => write!(f, "accessor {a}"),
            Location::Byte(b) => write!(f, "byte {b}"),
            Location::File => write!(f, "file"),
        }
    }
}

/// A typed error naming the file, the place in it and the field.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{}: {location}: field `{field}`: {kind_str}: {message}", file.display(), kind_str = kind.as_str())]
pub struct InputError {
    /// What kind of problem it is.
    pub kind: ErrorKind,
    /// The file the problem is in (for writers: the file being written).
    pub file: PathBuf,
    /// Where in the file.
    pub location: Location,
    /// The field being read, e.g. `joints`, `vertex weights`, `intrinsic`.
    pub field: String,
    /// Human-readable detail.
    pub message: String,
}

impl InputError {
    /// An error of `kind` in `file` at `location`, while reading `field`.
    pub fn new(
        kind: ErrorKind,
        file: impl AsRef<Path>,
        location: Location,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            kind,
            file: file.as_ref().to_path_buf(),
            location,
            field: field.into(),
            message: message.into(),
        }
    }

    /// Shorthand for an error at a 1-based text line.
    pub fn at_line(
        kind: ErrorKind,
        file: impl AsRef<Path>,
        line: usize,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::new(kind, file, Location::Line(line), field, message)
    }

    /// An I/O failure on `file`, classified as [`ErrorKind::MissingFile`] when it does not exist.
    pub fn io(file: impl AsRef<Path>, err: &std::io::Error) -> Self {
        let kind = if err.kind() == std::io::ErrorKind::NotFound {
            ErrorKind::MissingFile
        } else {
            ErrorKind::Io
        };
        Self::new(kind, file, Location::File, "file", err.to_string())
    }
}

/// Result alias for readers.
pub type Result<T> = std::result::Result<T, InputError>;
