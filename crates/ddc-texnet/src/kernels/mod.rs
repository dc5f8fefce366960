//! TexNet's kernels on plain slices, channel-major (`[C, H, W]`): the two convolutions
//! ([`ConvLayer`], with the block's activation fused into its input), the instance norm
//! ([`instance_norm`]) and the output head ([`head`]); for training, the convolutions' weight
//! gradient ([`ConvLayer::weight_grad`]; their input gradients are the other convolution).
//! Each is tested against a naive reference (the crate's `tests/kernels.rs`), on every
//! [`crate::Isa`] this CPU runs.

pub mod conv;
pub mod gemm;
mod norm;
mod wgrad;

pub use conv::{ConvKind, ConvLayer};
pub use norm::{head, instance_norm};

/// The activation applied to a convolution's input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Act {
    /// None (the first down block).
    Identity,
    /// max(x, 0) (the up blocks).
    Relu,
    /// x for x ≥ 0, slope · x below (the down blocks after the first; slope 0.2).
    LeakyRelu(f32),
}

impl Act {
    /// The activation of one value.
    pub fn apply(self, x: f32) -> f32 {
        match self {
            Act::Identity => x,
            Act::Relu => x.max(0.0),
            Act::LeakyRelu(s) => {
                if x >= 0.0 {
                    x
                } else {
                    s * x
                }
            }
        }
    }

    /// `dst[i] = act(src[i])` for `i < dst.len()`.
    pub fn apply_into(self, src: &[f32], dst: &mut [f32]) {
        let src = &src[..dst.len()];
        match self {
            Act::Identity => dst.copy_from_slice(src),
            Act::Relu => dst.iter_mut().zip(src).for_each(|(d, &x)| *d = x.max(0.0)),
            Act::LeakyRelu(s) => dst
                .iter_mut()
                .zip(src)
                .for_each(|(d, &x)| *d = if x >= 0.0 { x } else { s * x }),
        }
    }

    /// `even[i] = act(src[2i])`, `odd[i] = act(src[2i + 1])` for `i < even.len()` (= `odd.len()`).
    pub fn deinterleave_into(self, src: &[f32], even: &mut [f32], odd: &mut [f32]) {
        let n = even.len().min(odd.len());
        let pairs = src[..2 * n].chunks_exact(2);
        for ((e, o), p) in even[..n].iter_mut().zip(&mut odd[..n]).zip(pairs) {
            *e = self.apply(p[0]);
            *o = self.apply(p[1]);
        }
    }
}
