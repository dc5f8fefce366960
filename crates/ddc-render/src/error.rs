//! The typed error of in-memory rendering and metric functions.
//!
//! File problems (PNG read/write) are reported as [`ddc_core::InputError`] instead, so that the
//! CLI prints every bad-file message in one format.

/// What was wrong with the arguments of a rendering or metric function.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// Two images that must have the same size do not.
    #[error("size mismatch for {what}: expected {expected_w}x{expected_h}, got {got_w}x{got_h}")]
    SizeMismatch {
        /// Which argument disagreed (e.g. `"mask"`).
        what: &'static str,
        /// Expected width in pixels.
        expected_w: u32,
        /// Expected height in pixels.
        expected_h: u32,
        /// Actual width in pixels.
        got_w: u32,
        /// Actual height in pixels.
        got_h: u32,
    },
    /// A pixel buffer's length is not `width * height`.
    #[error("pixel buffer has {got} entries, {width}x{height} needs {expected}")]
    DataLength {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
        /// `width * height`.
        expected: usize,
        /// Actual buffer length.
        got: usize,
    },
    /// An image is too small for the operation (e.g. smaller than the SSIM window).
    #[error("image {width}x{height} is too small: {reason}")]
    TooSmall {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
        /// Why the size is not enough.
        reason: String,
    },
    /// An argument is outside its valid range (zero supersampling factor, empty input list...).
    #[error("invalid argument `{name}`: {message}")]
    InvalidArgument {
        /// The argument's name.
        name: &'static str,
        /// What is wrong with it.
        message: String,
    },
}

impl RenderError {
    /// A [`RenderError::SizeMismatch`] between `expected` and `got` (width, height).
    pub fn size_mismatch(what: &'static str, expected: (u32, u32), got: (u32, u32)) -> Self {
        RenderError::SizeMismatch {
            what,
            expected_w: expected.0,
            expected_h: expected.1,
            got_w: got.0,
            got_h: got.1,
        }
    }
}
