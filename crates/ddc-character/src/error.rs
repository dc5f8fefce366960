//! The typed error of this crate.

use ddc_core::InputError;

/// What went wrong building or evaluating the character model. Every function that takes
/// caller data (DOF vectors, buffers, skins, graphs) checks it and returns this instead of
/// panicking.
#[derive(Debug, Clone, thiserror::Error)]
pub enum CharacterError {
    /// A file could not be read or parsed (from `ddc-formats`).
    #[error(transparent)]
    Input(#[from] InputError),
    /// Two inputs disagree in length, e.g. a DOF vector longer than the skeleton's DOF list or
    /// an output buffer of the wrong size.
    #[error("{what}: expected length {expected}, got {got}")]
    Length {
        /// Which argument.
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// An index (joint, bone, vertex, node) is out of range.
    #[error("{what} {index}: index {value} out of range (< {bound})")]
    IndexOutOfRange {
        /// What holds the index, e.g. `"vertex influences"`.
        what: &'static str,
        /// Which element holds the bad index.
        index: usize,
        value: usize,
        bound: usize,
    },
    /// A value is well formed but unusable (non-finite weight, vertex without influences, a
    /// bone name that matches no joint, a parent after its child).
    #[error("{what} {index}: {message}")]
    Invalid {
        what: &'static str,
        index: usize,
        message: String,
    },
    /// The file extension is not one `Character::load` knows.
    #[error("unsupported character file `{0}` (expected .character, .glb or .gltf)")]
    UnsupportedFile(String),
    /// The static texture exists but could not be decoded.
    #[error("texture `{path}`: {message}")]
    Texture { path: String, message: String },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, CharacterError>;

/// `Err(Length)` unless `got == expected`.
pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(CharacterError::Length {
            what,
            expected,
            got,
        })
    }
}
