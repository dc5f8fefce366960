//! `select` and `select_assign(…, Add)` along any dimension, computed as row gathers and
//! row scatters of a 2-D view of the tensor.
//!
//! Why: burn-flex serves 2-D `select` / `select_add` with bulk row copies, but decodes every
//! element's N-D coordinates with a division and a remainder per dimension otherwise. The
//! backward pass of a `select` is a `select_add`, so the N-D path sat under the embedded
//! deformation's per-slot gathers, the camera's per-view gather and the normals' scatter of
//! every training step (measured: `select_add` was 14 % of a demo `eg` step). Selecting
//! along `dim` of `[d_0, …, d_{D−1}]` is a row select of `[outer · d_dim, inner]` with the
//! indices repeated per outer block (`outer = Π d_<dim`, `inner = Π d_>dim`), which both
//! directions serve with the 2-D paths. The values are identical to `Tensor::select`'s.

use burn::tensor::{IndexingUpdateOp, Int, Tensor};

/// The split of a shape around `dim`: (outer, d_dim, inner).
fn split<const D: usize>(dims: [usize; D], dim: usize) -> (usize, usize, usize) {
    let outer = dims[..dim].iter().product();
    let inner = dims[dim + 1..].iter().product();
    (outer, dims[dim], inner)
}

/// `idx: [n]` offset by `o · k` for each outer block `o < outer`: `[outer · n]`.
fn batched(idx: Tensor<1, Int>, outer: usize, k: usize) -> Tensor<1, Int> {
    if outer == 1 {
        return idx;
    }
    let n = idx.dims()[0];
    let device = idx.device();
    let offsets = Tensor::<1, Int>::arange(0..outer as i64, &device)
        .mul_scalar(k as i64)
        .reshape([outer, 1]);
    (idx.reshape([1, n]).repeat_dim(0, outer) + offsets).reshape([outer * n])
}

/// `x.select(dim, idx)`: `x: [.., K, ..]` (K at `dim`), `idx: [n]` → `[.., n, ..]`.
pub fn select<const D: usize>(x: Tensor<D>, dim: usize, idx: Tensor<1, Int>) -> Tensor<D> {
    let dims = x.dims();
    let (outer, k, inner) = split(dims, dim);
    let n = idx.dims()[0];
    let mut out = dims;
    out[dim] = n;
    x.reshape([outer * k, inner])
        .select(0, batched(idx, outer, k))
        .reshape(out)
}

/// `base.select_assign(dim, idx, values, IndexingUpdateOp::Add)`: adds the slices of
/// `values: [.., n, ..]` onto the slices `idx: [n]` of `base: [.., K, ..]` (repeated indices
/// add up).
pub fn select_add<const D: usize>(
    base: Tensor<D>,
    dim: usize,
    idx: Tensor<1, Int>,
    values: Tensor<D>,
) -> Tensor<D> {
    let dims = base.dims();
    let (outer, k, inner) = split(dims, dim);
    let n = idx.dims()[0];
    base.reshape([outer * k, inner])
        .select_assign(
            0,
            batched(idx, outer, k),
            values.reshape([outer * n, inner]),
            IndexingUpdateOp::Add,
        )
        .reshape(dims)
}
