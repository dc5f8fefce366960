//! The loss terms of the paper on burn tensors.
//!
//! * [`silhouette_loss`]: both directions of the silhouette loss (Eq. 8, `eq:lossSil`);
//! * [`Arap`]: as-rigid-as-possible on the embedded graph (Eq. 9, `eq:lossARAP`);
//! * [`lighting_loss`] (Eq. 13, `eq:losslight`), [`chroma_loss`] (Eq. 16, unlabelled),
//!   [`photometric_loss`] (Eq. 18, `eq:lossTexture`) on rendered colours;
//! * [`Laplacian`] (Eq. 17, `eq:lossLaplace`).
//!
//! Equation numbers count the numbered equations of the paper's source in order.

mod image;
mod regular;
mod silhouette;

pub use image::{chroma_loss, erode_mask, lighting_loss, photometric_loss, rgb_to_uv, BT601_UV};
pub use regular::{euler_matrices, Arap, Laplacian};
pub use silhouette::{
    boundary_edges, silhouette_loss, SilhouetteImage, SilhouetteLoss, SilhouetteOptions,
    SilhouetteStep, SilhouetteView,
};

use burn::tensor::{Device, Int, Tensor, TensorData};

/// Errors of loss inputs: shapes that disagree, indices out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LossError {
    /// A tensor or slice of the wrong shape.
    #[error("{what}: expected shape {expected:?}, got {got:?}")]
    Shape {
        /// The input.
        what: &'static str,
        /// The shape it must have.
        expected: Vec<usize>,
        /// The shape it has.
        got: Vec<usize>,
    },
    /// An index outside its table.
    #[error("{what}: index {index} out of range (< {len})")]
    Index {
        /// The table indexed.
        what: &'static str,
        /// The index.
        index: usize,
        /// The table's length.
        len: usize,
    },
    /// A failure of the shared projection / sampling code.
    #[error(transparent)]
    Shade(#[from] crate::shading::ShadeError),
}

/// Checks that `b` has the shape of `a`.
pub(crate) fn check_rows(
    what: &'static str,
    a: &Tensor<2>,
    b: &Tensor<2>,
) -> Result<(), LossError> {
    if a.dims() == b.dims() {
        Ok(())
    } else {
        Err(LossError::Shape {
            what,
            expected: a.dims().to_vec(),
            got: b.dims().to_vec(),
        })
    }
}

/// A one-dimensional shape error.
pub(crate) fn shape(what: &'static str, expected: usize, got: usize) -> LossError {
    LossError::Shape {
        what,
        expected: vec![expected],
        got: vec![got],
    }
}

/// A constant float tensor from row-major values.
pub(crate) fn floats<const D: usize>(v: Vec<f32>, shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(v, shape), device)
}

/// A constant index tensor.
pub(crate) fn ints(v: &[u32], device: &Device) -> Tensor<1, Int> {
    let d: Vec<i64> = v.iter().map(|&i| i as i64).collect();
    let n = d.len();
    Tensor::from_data(TensorData::new(d, [n]), device)
}
