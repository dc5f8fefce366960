//! The training kernels: SAGC (Eq. 5 of the paper, unlabelled) forward and backward on `f32`
//! slices, the fused op behind ddc-learn's burn layer.
//!
//! Layouts (row-major): inputs `x: [B, N, H]`, kernels `w: [N, H, H']` (row l holds K_lᵀ, the
//! burn `Linear` convention `d_input × d_output`, so that K_l f_l is an axpy over contiguous
//! rows), biases `bias: [N, H']`, outputs `y: [B, N, H']`.
//!
//! Forward is two passes: first h_l = K_l f_l for every node l and all batch rows at once
//! (each kernel is read once per call, the rows' accumulators stay in registers), then each
//! node k reads its neighbour list once and gathers the neighbours' h blocks for all batch
//! rows (h is kept node-major, `[N, B, H']`, so a block is contiguous). Backward is one pass
//! over the source nodes l: dL/dh_l is gathered through the transposed CSR that
//! [`SagcTopology`] precomputed, and dL/dx_l, dL/dK_l and dL/db_l follow while it is still in
//! registers, so every output element has exactly one writer and rayon needs no atomics.
//!
//! The node-major paths cover H' = 16 on sparse rings (every hidden layer of the networks);
//! other widths and the dense block run the row-by-row loops. Each pass is compiled for the
//! baseline target and for AVX2 + FMA; the `*_with` functions take the [`Isa`] to run with
//! (tests force the portable build), the others use [`Isa::detect`].

#[macro_use]
mod common;
mod nodes;
mod rows;

use crate::graph::{Mixing, SagcTopology};
use crate::{Isa, SagcError};
use rows::{backward_rows, mix_forward, per_node_product};

/// Sizes of one SAGC application.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SagcDims {
    /// Batch size B.
    pub batch: usize,
    /// Number of nodes N.
    pub nodes: usize,
    /// Input features per node H.
    pub fin: usize,
    /// Output features per node H'.
    pub fout: usize,
}

impl SagcDims {
    fn check(&self, what: &'static str, len: usize, expected: usize) -> Result<(), SagcError> {
        if len == expected {
            Ok(())
        } else {
            Err(SagcError::Shape {
                what,
                expected: format!("{expected} values for {self:?}"),
                got: format!("{len}"),
            })
        }
    }
}

/// Gradients of a loss with respect to the three inputs of a SAGC layer.
#[derive(Clone, Debug, PartialEq)]
pub struct SagcGrads {
    /// dL/dx, `[B, N, H]`.
    pub x: Vec<f32>,
    /// dL/dw, `[N, H, H']`.
    pub kernels: Vec<f32>,
    /// dL/dbias, `[N, H']`.
    pub bias: Vec<f32>,
}

fn check_topology(topo: &SagcTopology, d: &SagcDims) -> Result<(), SagcError> {
    if topo.n != d.nodes {
        return Err(SagcError::Shape {
            what: "node count",
            expected: format!("{} nodes of the graph", topo.n),
            got: format!("{}", d.nodes),
        });
    }
    Ok(())
}

/// Forward pass of Eq. 5 (unlabelled) into caller-owned buffers (no allocation): `h` is
/// scratch of `[B, N, H']`, `y` receives `[B, N, H']`.
pub fn forward_into(
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    bias: &[f32],
    h: &mut [f32],
    y: &mut [f32],
) -> Result<(), SagcError> {
    forward_into_with(Isa::detect(), topo, d, x, w, bias, h, y)
}

/// [`forward_into`] with the instruction set `isa`.
#[allow(clippy::too_many_arguments)]
pub fn forward_into_with(
    isa: Isa,
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    bias: &[f32],
    h: &mut [f32],
    y: &mut [f32],
) -> Result<(), SagcError> {
    check_topology(topo, d)?;
    let (b, n, fi, fo) = (d.batch, d.nodes, d.fin, d.fout);
    d.check("x", x.len(), b * n * fi)?;
    d.check("kernels", w.len(), n * fi * fo)?;
    d.check("bias", bias.len(), n * fo)?;
    d.check("scratch", h.len(), b * n * fo)?;
    d.check("y", y.len(), b * n * fo)?;
    if b * n * fo == 0 {
        return Ok(());
    }
    if node_major(topo, d) {
        match d.fin {
            16 => nodes::forward_nodes::<16>(isa, topo, d, x, w, bias, h, y),
            _ => nodes::forward_nodes::<0>(isa, topo, d, x, w, bias, h, y),
        }
        return Ok(());
    }
    specialised!(d, per_node_product(isa, d, x, w, h));
    specialised!(d, mix_forward(isa, topo, d, bias, h, y));
    Ok(())
}

/// Whether the node-major passes apply: sparse rings and H' = 16.
fn node_major(topo: &SagcTopology, d: &SagcDims) -> bool {
    d.fout == 16 && matches!(topo.mixing, Mixing::Sparse { .. })
}

thread_local! {
    /// Per-thread scratch for h (forward) and dL/dh (backward), kept between calls so that
    /// training steps do not page-fault a fresh buffer every layer.
    static SCRATCH: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Runs `f` on this thread's scratch buffer of `len` values (contents unspecified): the `h`
/// of [`forward_into`] without a fresh allocation per call (the burn custom op uses it).
pub fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f32]) -> R) -> R {
    let mut buf = SCRATCH.with(|s| std::mem::take(&mut *s.borrow_mut()));
    buf.resize(len, 0.0);
    let r = f(&mut buf[..len]);
    SCRATCH.with(|s| *s.borrow_mut() = buf);
    r
}

/// Forward pass of Eq. 5 (unlabelled), allocating its output `[B, N, H']`.
pub fn forward(
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    bias: &[f32],
) -> Result<Vec<f32>, SagcError> {
    forward_with(Isa::detect(), topo, d, x, w, bias)
}

/// [`forward`] with the instruction set `isa`.
pub fn forward_with(
    isa: Isa,
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    bias: &[f32],
) -> Result<Vec<f32>, SagcError> {
    let len = d.batch * d.nodes * d.fout;
    let mut y = vec![0f32; len];
    with_scratch(len, |h| {
        forward_into_with(isa, topo, d, x, w, bias, h, &mut y)
    })?;
    Ok(y)
}

/// Backward pass of Eq. 5 (unlabelled): given dL/dy `[B, N, H']`, returns dL/dx, dL/dw and
/// dL/dbias.
pub fn backward(
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
) -> Result<SagcGrads, SagcError> {
    backward_with(Isa::detect(), topo, d, x, w, gy)
}

/// [`backward`] with the instruction set `isa`.
pub fn backward_with(
    isa: Isa,
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
) -> Result<SagcGrads, SagcError> {
    let (b, n, fi, fo) = (d.batch, d.nodes, d.fin, d.fout);
    let mut grads = SagcGrads {
        x: vec![0f32; b * n * fi],
        kernels: vec![0f32; n * fi * fo],
        bias: vec![0f32; n * fo],
    };
    backward_into_with(
        isa,
        topo,
        d,
        x,
        w,
        gy,
        SagcGradsMut {
            x: &mut grads.x,
            kernels: &mut grads.kernels,
            bias: &mut grads.bias,
        },
    )?;
    Ok(grads)
}

/// Caller-owned gradient buffers for [`backward_into`]; their previous contents are ignored.
#[derive(Debug)]
pub struct SagcGradsMut<'a> {
    /// dL/dx, `[B, N, H]`.
    pub x: &'a mut [f32],
    /// dL/dw, `[N, H, H']`.
    pub kernels: &'a mut [f32],
    /// dL/dbias, `[N, H']`.
    pub bias: &'a mut [f32],
}

/// Backward pass of Eq. 5 (unlabelled) into caller-owned buffers (overwritten, so they may be
/// reused without clearing); allocates nothing on the node-major path (H' = 16, sparse rings).
pub fn backward_into(
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
    grads: SagcGradsMut<'_>,
) -> Result<(), SagcError> {
    backward_into_with(Isa::detect(), topo, d, x, w, gy, grads)
}

/// [`backward_into`] with the instruction set `isa`.
pub fn backward_into_with(
    isa: Isa,
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
    mut grads: SagcGradsMut<'_>,
) -> Result<(), SagcError> {
    check_topology(topo, d)?;
    let (b, n, fi, fo) = (d.batch, d.nodes, d.fin, d.fout);
    d.check("x", x.len(), b * n * fi)?;
    d.check("kernels", w.len(), n * fi * fo)?;
    d.check("grad of y", gy.len(), b * n * fo)?;
    d.check("grad of x", grads.x.len(), b * n * fi)?;
    d.check("grad of kernels", grads.kernels.len(), n * fi * fo)?;
    d.check("grad of bias", grads.bias.len(), n * fo)?;
    if b * n * fo == 0 {
        grads.x.fill(0.0);
        grads.kernels.fill(0.0);
        grads.bias.fill(0.0);
        return Ok(());
    }
    if node_major(topo, d) {
        match d.fin {
            16 => nodes::backward_nodes::<16>(isa, topo, d, x, w, gy, &mut grads),
            _ => nodes::backward_nodes::<0>(isa, topo, d, x, w, gy, &mut grads),
        }
        return Ok(());
    }
    // The row-by-row loops accumulate into dL/dw and dL/dbias.
    grads.kernels.fill(0.0);
    grads.bias.fill(0.0);
    with_scratch(b * n * fo, |gh| {
        specialised!(d, backward_rows(isa, topo, d, x, w, gy, gh, &mut grads))
    });
    Ok(())
}
