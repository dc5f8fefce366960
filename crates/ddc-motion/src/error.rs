//! The typed error of this crate.

use ddc_character::CharacterError;

/// What went wrong building motion windows or network inputs. Every function that takes caller
/// data checks it and returns this instead of panicking.
#[derive(Debug, Clone, thiserror::Error)]
pub enum MotionError {
    /// Posing the character failed (bad buffers, skeleton, skin).
    #[error(transparent)]
    Character(#[from] CharacterError),
    /// Two inputs disagree in length (a DOF vector longer than the skeleton's DOF list, an
    /// output buffer of the wrong size, a window of another F).
    #[error("{what}: expected length {expected}, got {got}")]
    Length {
        /// Which argument.
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// A frame or DOF index is out of range.
    #[error("{what}: index {index} out of range (< {bound})")]
    IndexOutOfRange {
        /// What the index refers to, e.g. `"frame"`.
        what: &'static str,
        /// The bad index.
        index: usize,
        /// The exclusive upper bound.
        bound: usize,
    },
    /// The root DOFs could not be detected, or an explicit [`crate::RootDofs`] does not fit
    /// the skeleton or the requested normalisation.
    #[error("root dofs: {0}")]
    Root(String),
    /// A value is unusable (non-finite DOF value, empty motion, inconsistent statistics).
    #[error("{what}: {message}")]
    Invalid {
        /// What kind of input.
        what: &'static str,
        /// What is wrong with it.
        message: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, MotionError>;

/// `Err(Length)` unless `got == expected`.
pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(MotionError::Length {
            what,
            expected,
            got,
        })
    }
}
