//! TexNet's two convolutions (4×4, stride 2, padding 1) as a burn custom operation on the Flex
//! CPU backend, running ddc-texnet's kernels, with its own backward pass.
//!
//! burn-flex computes these convolutions' weight gradients as convolutions whose "channels"
//! are the batch (1–4 here) and whose "kernel" is the whole output gradient, a shape its kernels
//! are slow at. Measured on the demo TexNet (base 16, max 64, depth 8; 256², batch 2, 2 cores,
//! `examples/texnet_measure.rs`) a training step takes ~0.5 s with burn's convolutions and
//! ~0.19 s with this op. It computes:
//!
//! - forward: `ddc_texnet::kernels::ConvLayer::run` per image;
//! - input gradient: the other convolution with the same weight (a convolution's adjoint is
//!   the transposed convolution with the same `[C_out, C_in, 4, 4]` array, and vice versa);
//! - weight gradient: `ConvLayer::weight_grad`, summed over the batch;
//! - bias gradient: the output gradient summed over batch and texels.
//!
//! Wiring follows [`crate::sagc::op`]: [`TexConvBackend`] is a `#[backend_extension]` trait
//! routed to `Flex` and `Autodiff`; other backends (and non-f32 tensors) use burn's own
//! convolutions ([`super::ConvImpl`]).

use std::borrow::Cow;

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{backend_extension, Autodiff, Backend, Flex};
use burn::tensor::TensorData;

use ddc_texnet::kernels::{Act, ConvKind, ConvLayer};
use ddc_texnet::{Isa, LayerShape};

/// Backend extension carrying TexNet's convolutions.
#[backend_extension(Flex, Autodiff)]
pub trait TexConvBackend: Backend {
    /// `transposed = false`: `x: [B, C_in, 2H, 2H]`, `weight: [C_out, C_in, 4, 4]` →
    /// `[B, C_out, H, H]`; `transposed = true`: `x: [B, C_in, H, H]`,
    /// `weight: [C_in, C_out, 4, 4]` → `[B, C_out, 2H, 2H]`; `bias: [C_out]`.
    fn tex_conv(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        transposed: bool,
    ) -> FloatTensor<Self>;
}

/// Contiguous `f32` view of a Flex tensor, copying only when its layout is strided.
fn f32_values(t: &FlexTensor) -> Cow<'_, [f32]> {
    match t.as_slice::<f32>() {
        Some(s) => Cow::Borrowed(s),
        None => Cow::Owned(t.to_contiguous().as_slice::<f32>().unwrap_or(&[]).to_vec()),
    }
}

/// Batch, the convolution's shape and kind for `x` and `weight`.
fn geometry(
    x: &FlexTensor,
    weight: &FlexTensor,
    transposed: bool,
) -> (usize, LayerShape, ConvKind) {
    let xs = x.layout().shape();
    let ws = weight.layout().shape();
    let (batch, side_in) = (xs[0], xs[2]);
    if transposed {
        let shape = LayerShape {
            c_in: ws[0],
            c_out: ws[1],
            side_in,
            side_out: 2 * side_in,
            norm: false,
        };
        (batch, shape, ConvKind::Up)
    } else {
        let shape = LayerShape {
            c_in: ws[1],
            c_out: ws[0],
            side_in,
            side_out: side_in / 2,
            norm: false,
        };
        (batch, shape, ConvKind::Down)
    }
}

/// The shape of the adjoint convolution (the input gradient's), of the other kind.
fn adjoint(s: LayerShape, kind: ConvKind) -> (LayerShape, ConvKind) {
    let shape = LayerShape {
        c_in: s.c_out,
        c_out: s.c_in,
        side_in: s.side_out,
        side_out: s.side_in,
        norm: false,
    };
    let kind = match kind {
        ConvKind::Down => ConvKind::Up,
        ConvKind::Up => ConvKind::Down,
    };
    (shape, kind)
}

/// `layer` on every image of `x: [B, c_in, side_in²]` into `[B, c_out, side_out²]`; `None`
/// when a size does not fit (an internal invariant: the module checks shapes first).
fn per_image(layer: &mut ConvLayer, batch: usize, x: &[f32]) -> Option<Vec<f32>> {
    let s = layer.shape();
    let (n_in, n_out) = (s.input_len(), s.output_len());
    let mut out = vec![0f32; batch * n_out];
    for (xb, yb) in x.chunks_exact(n_in).zip(out.chunks_exact_mut(n_out)) {
        layer.run(Isa::detect(), &[xb], Act::Identity, yb).ok()?;
    }
    (x.len() == batch * n_in).then_some(out)
}

fn tensor(values: Vec<f32>, shape: Vec<usize>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}

/// The forward on Flex. A size mismatch breaks an invariant the module checks before any
/// convolution runs, so it panics naming the shapes rather than training on zeros.
fn flex_forward(
    x: &FlexTensor,
    weight: &FlexTensor,
    bias: &FlexTensor,
    transposed: bool,
) -> FlexTensor {
    let (batch, s, kind) = geometry(x, weight, transposed);
    let out_shape = vec![batch, s.c_out, s.side_out, s.side_out];
    let (xv, wv, bv) = (f32_values(x), f32_values(weight), f32_values(bias));
    let out = ConvLayer::new(kind, s, &wv, &bv)
        .ok()
        .and_then(|mut layer| per_image(&mut layer, batch, &xv));
    let out = out.unwrap_or_else(|| {
        panic!(
            "TexNet convolution {s:?} ({kind:?}) does not fit x {:?} and weight {:?}",
            x.layout().shape(),
            weight.layout().shape()
        )
    });
    tensor(out, out_shape)
}

impl TexConvBackend for Flex {
    fn tex_conv(
        x: FlexTensor,
        weight: FlexTensor,
        bias: FlexTensor,
        transposed: bool,
    ) -> FlexTensor {
        flex_forward(&x, &weight, &bias, transposed)
    }
}

/// Backward step of the convolution; its state is (x, weight, transposed).
#[derive(Debug)]
struct TexConvBackward;

/// The three gradients (x, weight, bias), each `None` where a size did not fit.
fn gradients(
    x: &FlexTensor,
    weight: &FlexTensor,
    grad_out: &FlexTensor,
    transposed: bool,
    want_x: bool,
) -> (Option<Vec<f32>>, Option<Vec<f32>>, Vec<f32>) {
    let (batch, s, kind) = geometry(x, weight, transposed);
    let (xv, wv, gy) = (f32_values(x), f32_values(weight), f32_values(grad_out));
    let (adj_shape, adj_kind) = adjoint(s, kind);
    let mut adj = ConvLayer::new(adj_kind, adj_shape, &wv, &vec![0.0; s.c_in]).ok();
    let dx = match (&mut adj, want_x) {
        (Some(layer), true) => per_image(layer, batch, &gy),
        _ => None,
    };
    // The weight gradient is a Down layer's: the forward's (Down) or the adjoint (Up).
    let mut dw = vec![0f32; s.weight_len()];
    let dw_ok = (|| {
        let isa = Isa::detect();
        let (n_in, n_out) = (s.input_len(), s.output_len());
        match kind {
            ConvKind::Down => {
                let mut fwd = ConvLayer::new(kind, s, &wv, &vec![0.0; s.c_out]).ok()?;
                for b in 0..batch {
                    let (xb, gb) = (&xv[b * n_in..][..n_in], &gy[b * n_out..][..n_out]);
                    fwd.weight_grad(isa, xb, gb, &mut dw, b > 0).ok()?;
                }
            }
            ConvKind::Up => {
                let layer = adj.as_mut()?;
                for b in 0..batch {
                    let (xb, gb) = (&xv[b * n_in..][..n_in], &gy[b * n_out..][..n_out]);
                    layer.weight_grad(isa, gb, xb, &mut dw, b > 0).ok()?;
                }
            }
        }
        Some(())
    })();
    let texels = s.side_out * s.side_out;
    let mut db = vec![0f32; s.c_out];
    for (i, ch) in gy.chunks_exact(texels).enumerate() {
        db[i % s.c_out] += ch.iter().map(|&v| f64::from(v)).sum::<f64>() as f32;
    }
    (dx, dw_ok.map(|_| dw), db)
}

impl Backward<Flex, 3> for TexConvBackward {
    type State = (FlexTensor, FlexTensor, bool);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad_out = grads.consume::<Flex>(&ops.node);
        let (x, weight, transposed) = ops.state;
        let [px, pw, pb] = ops.parents;
        let (dx, dw, db) = gradients(&x, &weight, &grad_out, transposed, px.is_some());
        let shape = |t: &FlexTensor| t.layout().shape().to_vec();
        let (x_shape, w_shape) = (shape(&x), shape(&weight));
        // A missing gradient breaks the same invariant as in the forward: panic, naming it.
        let missing = format!("for x {x_shape:?}, weight {w_shape:?}");
        if let Some(node) = px {
            let v = dx.unwrap_or_else(|| panic!("TexNet convolution: no input gradient {missing}"));
            grads.register::<Flex>(node.id, tensor(v, x_shape));
        }
        if let Some(node) = pw {
            let v =
                dw.unwrap_or_else(|| panic!("TexNet convolution: no weight gradient {missing}"));
            grads.register::<Flex>(node.id, tensor(v, w_shape));
        }
        if let Some(node) = pb {
            let n = db.len();
            grads.register::<Flex>(node.id, tensor(db, vec![n]));
        }
    }
}

impl<C: CheckpointStrategy> TexConvBackend for Autodiff<Flex, C> {
    fn tex_conv(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        transposed: bool,
    ) -> FloatTensor<Self> {
        let prep = TexConvBackward
            .prepare::<C>([x.node(), weight.node(), bias.node()])
            .compute_bound()
            .stateful();
        let out = flex_forward(
            x.primitive(),
            weight.primitive(),
            bias.primitive(),
            transposed,
        );
        match prep {
            OpsKind::Tracked(prep) => {
                let state = (
                    x.primitive().clone(),
                    weight.primitive().clone(),
                    transposed,
                );
                prep.finish(state, out)
            }
            OpsKind::UnTracked(prep) => prep.finish(out),
        }
    }
}
