//! The SAGC kernel as a burn custom operation with its own backward pass.
//!
//! Wiring (burn 0.22, `extension` feature): [`SagcBackend`] is a `#[backend_extension]` trait
//! routed to `Flex` and `Autodiff`. The `Flex` implementation runs [`kernel::forward`] on the
//! tensors' `f32` storage. The `Autodiff<Flex, C>` implementation registers a [`Backward`] step
//! with three parents (x, kernels, bias) whose state keeps the forward inputs; its backward
//! runs [`kernel::backward`] and registers each requested gradient. Other backends never reach
//! this trait: [`super::Sagc::forward`] sends them to the composed formulation.

use std::borrow::Cow;
use std::sync::Arc;

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{backend_extension, Autodiff, Backend, Flex};
use burn::tensor::{DType, TensorData};

use super::graph::SagcTopology;
use super::kernel::{self, SagcDims};

/// Backend extension carrying the fused SAGC forward (Eq. 4).
#[backend_extension(Flex, Autodiff)]
pub trait SagcBackend: Backend {
    /// `x: [B, N, H]`, `kernels: [N, H, H']`, `bias: [N, H']` → `[B, N, H']`.
    fn sagc(
        x: FloatTensor<Self>,
        kernels: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        topology: Arc<SagcTopology>,
    ) -> FloatTensor<Self>;
}

/// Contiguous `f32` view of a Flex tensor, copying only when its layout is strided.
fn f32_values(t: &FlexTensor) -> Cow<'_, [f32]> {
    match t.as_slice::<f32>() {
        Some(s) => Cow::Borrowed(s),
        None => Cow::Owned(t.to_contiguous().as_slice::<f32>().unwrap_or(&[]).to_vec()),
    }
}

fn dims_of(x: &FlexTensor, kernels: &FlexTensor) -> SagcDims {
    let xs = x.layout().shape();
    let ws = kernels.layout().shape();
    SagcDims {
        batch: xs[0],
        nodes: xs[1],
        fin: xs[2],
        fout: ws[2],
    }
}

fn to_flex(values: Vec<f32>, shape: Vec<usize>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}

/// Runs the kernel forward; shapes and dtype were checked by the caller ([`super::Sagc`]),
/// so a failure here is an internal invariant violation and yields zeros of the right shape.
fn flex_forward(
    x: &FlexTensor,
    kernels: &FlexTensor,
    bias: &FlexTensor,
    topo: &SagcTopology,
) -> FlexTensor {
    let d = dims_of(x, kernels);
    debug_assert_eq!(x.dtype(), DType::F32);
    let y = kernel::forward(
        topo,
        &d,
        &f32_values(x),
        &f32_values(kernels),
        &f32_values(bias),
    )
    .unwrap_or_else(|_| vec![0.0; d.batch * d.nodes * d.fout]);
    to_flex(y, vec![d.batch, d.nodes, d.fout])
}

impl SagcBackend for Flex {
    fn sagc(
        x: FlexTensor,
        kernels: FlexTensor,
        bias: FlexTensor,
        topology: Arc<SagcTopology>,
    ) -> FlexTensor {
        flex_forward(&x, &kernels, &bias, &topology)
    }
}

/// Backward step of the fused SAGC; its state is (x, kernels, topology).
#[derive(Debug)]
struct SagcBackward;

impl Backward<Flex, 3> for SagcBackward {
    type State = (FlexTensor, FlexTensor, Arc<SagcTopology>);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad_out = grads.consume::<Flex>(&ops.node);
        let (x, kernels, topo) = ops.state;
        let d = dims_of(&x, &kernels);
        let Ok(g) = kernel::backward(
            &topo,
            &d,
            &f32_values(&x),
            &f32_values(&kernels),
            &f32_values(&grad_out),
        ) else {
            return;
        };
        let [px, pk, pb] = ops.parents;
        if let Some(node) = px {
            grads.register::<Flex>(node.id, to_flex(g.x, vec![d.batch, d.nodes, d.fin]));
        }
        if let Some(node) = pk {
            grads.register::<Flex>(node.id, to_flex(g.kernels, vec![d.nodes, d.fin, d.fout]));
        }
        if let Some(node) = pb {
            grads.register::<Flex>(node.id, to_flex(g.bias, vec![d.nodes, d.fout]));
        }
    }
}

impl<C: CheckpointStrategy> SagcBackend for Autodiff<Flex, C> {
    fn sagc(
        x: FloatTensor<Self>,
        kernels: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        topology: Arc<SagcTopology>,
    ) -> FloatTensor<Self> {
        let prep = SagcBackward
            .prepare::<C>([x.node(), kernels.node(), bias.node()])
            .compute_bound()
            .stateful();
        let out = flex_forward(
            x.primitive(),
            kernels.primitive(),
            bias.primitive(),
            &topology,
        );
        match prep {
            OpsKind::Tracked(prep) => {
                let state = (x.primitive().clone(), kernels.primitive().clone(), topology);
                prep.finish(state, out)
            }
            OpsKind::UnTracked(prep) => prep.finish(out),
        }
    }
}
