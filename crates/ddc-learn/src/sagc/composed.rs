//! SAGC (Eq. 5, unlabelled) composed from burn tensor operations: runs on every backend,
//! differentiates through burn's own autodiff, and is the reference the fast kernel is tested
//! against.
//!
//! The layout follows the fastest composed variant measured for burn 0.22: the per-node
//! product K_l f_l as one batched matmul over nodes, neighbour rows gathered with `select`
//! from a padded `[N, M]` index table (padding points at the row itself with weight 0), and
//! the weighted sum as a second batched matmul `[N, 1, M] × [N, M, B·H']`.

use burn::tensor::{Int, Tensor, TensorData};

use ddc_sagc::SagcTopology;

/// Eq. 5 (unlabelled) on tensors. `x: [B, N, H]`, `w: [N, H, H']`, `bias: [N, H']` → `[B, N, H']`.
///
/// Shapes are the caller's responsibility ([`super::Sagc::forward`] checks them).
pub fn sagc_composed(
    topo: &SagcTopology,
    x: Tensor<3>,
    w: Tensor<3>,
    bias: Tensor<2>,
) -> Tensor<3> {
    let [b, n, _] = x.dims();
    let fo = w.dims()[2];
    let device = x.device();
    if n == 0 || b == 0 {
        return Tensor::zeros([b, n, fo], &device);
    }
    // h: [N, B, H'] = per node l, the B rows of f_l times K_lᵀ.
    let h = x.swap_dims(0, 1).matmul(w);
    let bias = bias.unsqueeze_dim::<3>(1); // [N, 1, H']
    let y = match topo.graph() {
        None => h.sum_dim(0) + bias, // the dense block: [1, B, H'] + [N, 1, H']
        Some(graph) => {
            let m = topo.max_degree().max(1);
            let mut index = Vec::with_capacity(n * m);
            let mut weight = Vec::with_capacity(n * m);
            for k in 0..n {
                let (nb, a) = graph.row(k);
                index.extend(nb.iter().map(|&l| l as i64));
                weight.extend_from_slice(a);
                index.extend(std::iter::repeat_n(k as i64, m - nb.len()));
                weight.extend(std::iter::repeat_n(0f32, m - nb.len()));
            }
            let index = Tensor::<1, Int>::from_data(TensorData::new(index, [n * m]), &device);
            let weight = Tensor::<3>::from_data(TensorData::new(weight, [n, 1, m]), &device);
            let gathered = h
                .reshape([n, b * fo])
                .select(0, index)
                .reshape([n, m, b * fo]);
            weight.matmul(gathered).reshape([n, b, fo]) + bias
        }
    };
    y.swap_dims(0, 1)
}
