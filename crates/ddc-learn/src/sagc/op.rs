//! The SAGC kernel as a burn custom operation with its own backward pass.
//!
//! Wiring (burn 0.22, `extension` feature): [`SagcBackend`] is a `#[backend_extension]` trait
//! routed to `Flex` and `Autodiff`. The `Flex` implementation runs [`kernel::forward`] on the
//! tensors' `f32` storage. The `Autodiff<Flex, C>` implementation registers a [`Backward`] step
//! with three parents (x, kernels, bias) whose state keeps the forward inputs; its backward
//! runs [`kernel::backward_into`] and registers each requested gradient. Other backends never
//! reach this trait: [`super::Sagc::forward`] sends them to the composed formulation.
//!
//! Output and gradient buffers come from a small pool ([`BufferPool`]): a buffer handed to
//! burn is shared with the pool, and once burn has dropped every handle to it the next call
//! overwrites it in place instead of allocating (a fresh multi-megabyte allocation costs a page
//! fault per 4 KiB on first write, which at this size is as much as the kernel itself). A
//! pooled buffer is never written while burn can see it (exclusive access is checked through
//! the reference count), and burn's own in-place operations see it as shared and copy.

use std::borrow::Cow;
use std::sync::{Arc, Mutex};

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::{FlexTensor, Layout};
use burn::backend::tensor::FloatTensor;
use burn::backend::{backend_extension, Autodiff, Backend, Flex};
use burn::tensor::{Bytes, DType, Shape, TensorData};

use ddc_sagc::kernel::{self, SagcDims, SagcGradsMut};
use ddc_sagc::SagcTopology;

/// Backend extension carrying the fused SAGC forward (Eq. 5, unlabelled).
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

/// Reusable f32 buffers shared with the tensors built on them (see the module docs).
struct BufferPool {
    buffers: Mutex<Vec<Arc<Bytes>>>,
}

/// At most this many bytes stay pooled; beyond it buffers are left to burn alone.
const POOL_BYTES: usize = 256 << 20;

static POOL: BufferPool = BufferPool {
    buffers: Mutex::new(Vec::new()),
};

impl BufferPool {
    /// A buffer of `len` f32 values that nothing else references (contents unspecified).
    fn take(&self, len: usize) -> Arc<Bytes> {
        let bytes = len * std::mem::size_of::<f32>();
        let found = self.buffers.lock().ok().and_then(|mut pool| {
            let i = pool
                .iter_mut()
                .position(|b| b.len() == bytes && Arc::get_mut(b).is_some())?;
            Some(pool.swap_remove(i))
        });
        match found {
            Some(b) => b,
            None => Arc::new(Bytes::from_elems(vec![0f32; len])),
        }
    }

    /// Keeps a handle to `buf` for reuse once every tensor built on it is gone.
    fn give(&self, buf: &Arc<Bytes>) {
        let Ok(mut pool) = self.buffers.lock() else {
            return;
        };
        let held: usize = pool.iter().map(|b| b.len()).sum();
        if held + buf.len() > POOL_BYTES {
            // Make room by dropping buffers nobody else uses; if still full, do not pool.
            pool.retain(|b| Arc::strong_count(b) > 1);
            let held: usize = pool.iter().map(|b| b.len()).sum();
            if held + buf.len() > POOL_BYTES {
                return;
            }
        }
        pool.push(buf.clone());
    }
}

/// The f32 values of a buffer from [`BufferPool::take`].
fn values_mut(buf: &mut Arc<Bytes>) -> &mut [f32] {
    let Some(b) = Arc::get_mut(buf) else {
        return &mut [];
    };
    // SAFETY: every bit pattern is a valid f32; `align_to_mut` only returns correctly aligned
    // elements in the middle part.
    let (head, mid, tail) = unsafe { b[..].align_to_mut::<f32>() };
    // Pooled buffers are built from `Vec<f32>`, so nothing is left over.
    if head.is_empty() && tail.is_empty() {
        mid
    } else {
        &mut []
    }
}

/// Fills a pooled buffer of `shape` with `fill` and wraps it as a contiguous f32 tensor.
fn pooled(shape: Vec<usize>, fill: impl FnOnce(&mut [f32]) -> bool) -> FlexTensor {
    let len = shape.iter().product();
    let mut buf = POOL.take(len);
    if !fill(values_mut(&mut buf)) {
        // Internal invariant violation (shapes were checked by the caller): zeros.
        return FlexTensor::from_data(TensorData::new(vec![0f32; len], shape));
    }
    POOL.give(&buf);
    FlexTensor::from_arc(buf, Layout::contiguous(Shape::from(shape)), DType::F32)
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
    let (xv, wv, bv) = (f32_values(x), f32_values(kernels), f32_values(bias));
    pooled(vec![d.batch, d.nodes, d.fout], |y| {
        kernel::with_scratch(y.len(), |h| {
            kernel::forward_into(topo, &d, &xv, &wv, &bv, h, y).is_ok()
        })
    })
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
        let (xv, wv, gy) = (f32_values(&x), f32_values(&kernels), f32_values(&grad_out));
        let shapes = [
            vec![d.batch, d.nodes, d.fin],
            vec![d.nodes, d.fin, d.fout],
            vec![d.nodes, d.fout],
        ];
        let mut bufs = shapes
            .clone()
            .map(|s| POOL.take(s.iter().product::<usize>()));
        let [bx, bk, bb] = &mut bufs;
        let done = kernel::backward_into(
            &topo,
            &d,
            &xv,
            &wv,
            &gy,
            SagcGradsMut {
                x: values_mut(bx),
                kernels: values_mut(bk),
                bias: values_mut(bb),
            },
        );
        if done.is_err() {
            return;
        }
        for ((parent, buf), shape) in ops.parents.into_iter().zip(bufs).zip(shapes) {
            if let Some(node) = parent {
                POOL.give(&buf);
                let layout = Layout::contiguous(Shape::from(shape));
                grads.register::<Flex>(node.id, FlexTensor::from_arc(buf, layout, DType::F32));
            }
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
