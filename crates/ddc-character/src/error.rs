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
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// An index (joint, bone, vertex, node) is out of range.
    #[error("{what} {index}: index {value} out of range (< {bound})")]
    IndexOutOfRange {
        /// What holds the index, e.g. `"vertex influences"`.
        what: &'static str,
        /// Which element holds the bad index.
        index: usize,
        /// The bad index.
        value: usize,
        /// The exclusive upper bound it had to respect.
        bound: usize,
    },
    /// A value is well formed but unusable (non-finite weight, vertex without influences, a
    /// bone name that matches no joint, a parent after its child).
    #[error("{what} {index}: {message}")]
    Invalid {
        /// What kind of element, e.g. `"joint"`.
        what: &'static str,
        /// Which element.
        index: usize,
        /// What is wrong with it.
        message: String,
    },
    /// The file extension is not one `Character::load` knows.
    #[error("unsupported character file `{0}` (expected .character, .glb or .gltf)")]
    UnsupportedFile(String),
    /// A name that the input it should refer to does not have.
    #[error("{what}: no `{name}`")]
    UnknownName {
        /// What the name should name, e.g. `"bone in the segmentation overrides"`.
        what: &'static str,
        /// The name.
        name: String,
    },
    /// The static texture exists but could not be decoded.
    #[error("texture `{path}`: {message}")]
    Texture {
        /// The image file.
        path: String,
        /// The decoder's message.
        message: String,
    },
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

/// Checks CSR row offsets: `offsets[0] == 0`, non-decreasing, last == `nnz`, and the value
/// array as long as the index array.
pub(crate) fn check_csr(
    what: &'static str,
    offsets: &[u32],
    nnz: usize,
    values: usize,
) -> Result<()> {
    check_len(what, nnz, values)?;
    let bad = offsets.first() != Some(&0)
        || offsets.windows(2).any(|w| w[0] > w[1])
        || offsets.last().map(|&o| o as usize) != Some(nnz);
    if bad {
        return Err(CharacterError::Invalid {
            what,
            index: 0,
            message: "row offsets are not a valid CSR layout".into(),
        });
    }
    Ok(())
}
