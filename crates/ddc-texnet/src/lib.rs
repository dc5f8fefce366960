//! TexNet, the dynamic texture network of Sec. 3.6 of the paper ("Dynamic Texture
//! Regression"), without a tensor framework.
//!
//! TexNet maps the texture-space input `T_input = [T_norm, T_cam]`, `[3(F+1) + 6, S, S]` (the
//! posed normal maps of F+1 frames and the camera position and orientation per texel), to the
//! dynamic texture `T_dyn`, `[3, S, S]` in (0, 1). It is a pix2pix UNet (Isola et al.) that
//! predicts a residual on the static texture T_st:
//!
//! ```text
//! d_0 = Conv(x)                                   down: 4×4 stride-2 convolutions, pad 1
//! d_i = Norm(Conv(LReLU_0.2(d_{i-1})))            0 < i < D−1 (the innermost has no Norm)
//! u_{D−1} = Norm(ConvT(ReLU(d_{D−1})))            up: 4×4 stride-2 transposed convolutions
//! u_i = Norm(ConvT(ReLU([d_i, u_{i+1}])))         0 < i < D−1, [·,·] = channel concatenation
//! h = ConvT(ReLU([d_0, u_1]))                     the head, [3, S, S]
//! T_dyn = sigmoid(logit(clamp(T_st, ε, 1−ε)) + h)
//! ```
//!
//! Norm is an instance norm with affine γ, β (per image, per channel over space, ε = 1e-5): it
//! does not depend on the batch, so training with batches of 1–4 and inference agree, and
//! training's eval mode is inference. Dropout (training only) follows the norm of the first
//! [`TexNetArch::up_dropout_blocks`] up blocks in execution order (u_{D−1}, u_{D−2}, …).
//! The head's layer is initialised to zero by the trainer, so an untrained network reproduces
//! the static texture (up to the clamp [`STATIC_EPSILON`]).
//!
//! | module | contents |
//! | --- | --- |
//! | [`arch`] | [`TexNetArch`]: widths, depth, the `tiny` / `demo` / `paper` choices, multiply-adds |
//! | [`weights`] | [`TexNetWeights`]: every tensor, saved and loaded as `.safetensors` |
//! | [`isa`] | [`Isa`]: the instruction-set dispatch (portable, AVX2 + FMA) |
//! | [`kernels`] | the convolution, transposed convolution, instance norm and head on slices |
//! | [`plain`] | [`PlainTexNet`]: the network evaluated for inference, allocation-free per call |
//!
//! The burn twin used for training is ddc-learn's `nets::texnet::TexNet`; both sides share
//! [`static_logit`] and the weight layout (burn's `Conv2d` / `ConvTranspose2d` shapes).

#![warn(missing_docs)]

pub mod arch;
pub mod isa;
pub mod kernels;
pub mod plain;
pub mod weights;

use std::path::PathBuf;

pub use arch::{LayerShape, TexNetArch};
pub use isa::{Isa, IsaLevel};
pub use plain::PlainTexNet;
pub use weights::{BlockWeights, ConvWeights, NormWeights, TexNetWeights};

/// ε of the static texture's clamp before the logit: `T_st` is clamped to `[ε, 1 − ε]`, so an
/// untrained TexNet (h = 0) reproduces the static texture within ε, and the logit stays finite
/// (|logit| ≤ 6.9).
pub const STATIC_EPSILON: f32 = 1e-3;

/// ε of the instance norms (added to the variance).
pub const NORM_EPSILON: f32 = 1e-5;

/// Slope of the LeakyReLU before the down convolutions.
pub const LEAKY_SLOPE: f32 = 0.2;

/// `clamp(t, ε, 1 − ε)` with ε = [`STATIC_EPSILON`] (NaN becomes ε).
pub fn clamp_static(t: f32) -> f32 {
    if t.is_nan() {
        return STATIC_EPSILON;
    }
    t.clamp(STATIC_EPSILON, 1.0 - STATIC_EPSILON)
}

/// `logit(clamp(t, ε, 1 − ε))` of every texel of a static texture `texture: [3, S, S]` (any
/// layout: element-wise), the `static_logit` input of the burn TexNet. Computed in f64, then
/// rounded.
pub fn static_logit(texture: &[f32]) -> Vec<f32> {
    let mut out = vec![0.0; texture.len()];
    static_logit_into(texture, &mut out);
    out
}

/// [`static_logit`] into `out` (of `texture`'s length; extra entries are left alone).
pub fn static_logit_into(texture: &[f32], out: &mut [f32]) {
    for (o, &t) in out.iter_mut().zip(texture) {
        let p = f64::from(clamp_static(t));
        *o = (p / (1.0 - p)).ln() as f32;
    }
}

/// Errors of TexNet: an unusable architecture, weights that do not fit it, weight files that
/// cannot be read or written, inputs of the wrong size.
#[derive(Debug, thiserror::Error)]
pub enum TexNetError {
    /// A field of [`TexNetArch`] is unusable.
    #[error("invalid TexNet architecture: `{field}`: {message}")]
    Arch {
        /// The field.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// An array of an in-memory [`TexNetWeights`] does not fit its architecture.
    #[error("inconsistent TexNet weights: tensor `{tensor}`: expected {expected:?}, got {got:?}")]
    Inconsistent {
        /// The tensor's name (as in the file).
        tensor: String,
        /// The shape (or length) the architecture implies.
        expected: Vec<usize>,
        /// What is there.
        got: Vec<usize>,
    },
    /// A slice handed to a kernel or to [`PlainTexNet::forward`] has the wrong length.
    #[error("TexNet input `{what}`: expected {expected} values, got {got}")]
    Input {
        /// The argument.
        what: &'static str,
        /// The length its shape implies.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// Reading or writing the file failed.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The failure.
        message: String,
    },
    /// The file is not a safetensors file.
    #[error("{}: not a safetensors file: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A metadata key is missing or its value unusable.
    #[error("{}: metadata `{key}`: {message}", path.display())]
    Metadata {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// A tensor the architecture implies is not in the file.
    #[error("{}: tensor `{tensor}` is missing", path.display())]
    MissingTensor {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
    },
    /// The file holds a tensor the architecture does not account for.
    #[error("{}: unexpected tensor `{tensor}` (the metadata describes another network)", path.display())]
    UnexpectedTensor {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
    },
    /// A tensor of the file has the wrong shape.
    #[error("{}: tensor `{tensor}`: expected shape {expected:?}, got {got:?}", path.display())]
    Shape {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// The shape the architecture implies.
        expected: Vec<usize>,
        /// The shape in the file.
        got: Vec<usize>,
    },
    /// A tensor of the file is not `f32`.
    #[error("{}: tensor `{tensor}`: expected F32, got {got}", path.display())]
    Dtype {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// The dtype in the file.
        got: String,
    },
}

/// Checks that `what` has `expected` values.
pub(crate) fn check_len(
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), TexNetError> {
    if got == expected {
        Ok(())
    } else {
        Err(TexNetError::Input {
            what,
            expected,
            got,
        })
    }
}
