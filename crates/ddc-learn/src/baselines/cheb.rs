//! Chebyshev spectral graph convolution (Defferrard et al. 2016), the "unstructured graph
//! convolution" of the paper's ablation (Sec. 4, "Deformation Modules"): one filter shared by
//! every node, in contrast to SAGC's per-node kernels.
//!
//! With the symmetric normalised Laplacian L = I − D^{-1/2} A D^{-1/2} and its scaled form
//! L̃ = 2L/λ_max − I (spectrum in [−1, 1]), a layer computes
//!
//! y = b + Σ_{k<K} T_k(L̃) x W_k,   T_0 = x, T_1 = L̃x, T_k = 2 L̃ T_{k−1} − T_{k−2},
//!
//! with `weights: [K, H, H']` and `bias: [H']`. K is Defferrard's K: the number of terms, so
//! the filter is a polynomial of degree K − 1 and reaches the (K − 1)-ring.

use std::sync::Arc;

use burn::module::{Module, Param};
use burn::tensor::{Device, Distribution, Int, Tensor, TensorData};

use crate::nets::NetError;

/// The scaled Laplacian L̃ of a fixed graph as padded rows, for gathering on tensors.
///
/// Row k holds `max_row` (column, value) slots: the diagonal first, then the neighbours;
/// unused slots point at k with value 0.
#[derive(Clone, Debug, PartialEq)]
pub struct ChebGraph {
    n: usize,
    max_row: usize,
    columns: Vec<u32>,
    values: Vec<f32>,
    lambda_max: f32,
}

/// Deterministic start vector of the power iteration (any vector with a component along the
/// top eigenvector works; a fixed hash avoids a dependency on a random generator).
fn start_vector(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let h = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
            h as f64 / (1u64 << 24) as f64 - 0.5
        })
        .collect()
}

impl ChebGraph {
    /// L̃ of an undirected graph given as one neighbour list per node (`[N]` lists, entries
    /// `< N`; self loops are ignored, duplicates merged, missing reverse edges added).
    /// λ_max of L is estimated with `power_iterations` steps of the power iteration (the
    /// Rayleigh quotient of the last iterate); a graph without edges uses λ_max = 2.
    pub fn from_adjacency(
        adjacency: &[Vec<u32>],
        power_iterations: usize,
    ) -> Result<Self, NetError> {
        let n = adjacency.len();
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (k, row) in adjacency.iter().enumerate() {
            for &l in row {
                if l as usize >= n {
                    return Err(NetError::Config(format!(
                        "adjacency of node {k} names node {l}, but there are {n} nodes"
                    )));
                }
                if l as usize != k {
                    lists[k].push(l);
                    lists[l as usize].push(k as u32);
                }
            }
        }
        for l in &mut lists {
            l.sort_unstable();
            l.dedup();
        }
        let inv_sqrt: Vec<f64> = lists
            .iter()
            .map(|l| {
                if l.is_empty() {
                    0.0
                } else {
                    1.0 / (l.len() as f64).sqrt()
                }
            })
            .collect();
        // L as rows of (column, value), diagonal first; isolated nodes have L_kk = 0.
        let rows: Vec<Vec<(u32, f64)>> = lists
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let diag = if l.is_empty() { 0.0 } else { 1.0 };
                std::iter::once((k as u32, diag))
                    .chain(l.iter().map(|&j| (j, -inv_sqrt[k] * inv_sqrt[j as usize])))
                    .collect()
            })
            .collect();
        let apply = |v: &[f64], out: &mut [f64]| {
            for (o, row) in out.iter_mut().zip(&rows) {
                *o = row.iter().map(|&(j, a)| a * v[j as usize]).sum();
            }
        };
        let mut v = start_vector(n);
        let mut w = vec![0.0; n];
        let mut lambda = 0.0;
        for _ in 0..power_iterations.max(1) {
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm < 1e-300 {
                break;
            }
            v.iter_mut().for_each(|x| *x /= norm);
            apply(&v, &mut w);
            lambda = v.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>();
            std::mem::swap(&mut v, &mut w);
        }
        let lambda_max = if lambda > 1e-6 { lambda } else { 2.0 };
        let max_row = rows.iter().map(Vec::len).max().unwrap_or(1);
        let mut columns = Vec::with_capacity(n * max_row);
        let mut values = Vec::with_capacity(n * max_row);
        for (k, row) in rows.iter().enumerate() {
            for (slot, &(j, a)) in row.iter().enumerate() {
                let scaled = 2.0 * a / lambda_max - if slot == 0 { 1.0 } else { 0.0 };
                columns.push(j);
                values.push(scaled as f32);
            }
            columns.extend(std::iter::repeat_n(k as u32, max_row - row.len()));
            values.extend(std::iter::repeat_n(0f32, max_row - row.len()));
        }
        Ok(Self {
            n,
            max_row,
            columns,
            values,
            lambda_max: lambda_max as f32,
        })
    }

    /// Number of nodes N.
    pub fn num_nodes(&self) -> usize {
        self.n
    }

    /// The estimated largest eigenvalue of L (in (0, 2]).
    pub fn lambda_max(&self) -> f32 {
        self.lambda_max
    }

    /// Slots per padded row M (largest degree + 1).
    pub fn max_row(&self) -> usize {
        self.max_row
    }

    /// L̃ as a dense row-major `[N, N]` matrix (tests and small graphs).
    pub fn dense(&self) -> Vec<f32> {
        let mut m = vec![0f32; self.n * self.n];
        for k in 0..self.n {
            for s in 0..self.max_row {
                let j = self.columns[k * self.max_row + s] as usize;
                m[k * self.n + j] += self.values[k * self.max_row + s];
            }
        }
        m
    }

    /// y = L̃ x on plain slices: `x, y: [N, F]` (no allocation).
    pub fn apply(&self, x: &[f32], features: usize, y: &mut [f32]) -> Result<(), NetError> {
        let len = self.n * features;
        if x.len() != len || y.len() != len {
            return Err(NetError::Config(format!(
                "L̃x needs [N, F] = {len} values, got x {} and y {}",
                x.len(),
                y.len()
            )));
        }
        for (k, yrow) in y.chunks_mut(features.max(1)).enumerate() {
            yrow.fill(0.0);
            for s in 0..self.max_row {
                let j = self.columns[k * self.max_row + s] as usize;
                let a = self.values[k * self.max_row + s];
                let xrow = &x[j * features..(j + 1) * features];
                yrow.iter_mut().zip(xrow).for_each(|(o, v)| *o += a * v);
            }
        }
        Ok(())
    }

    /// `x: [N, C]` → L̃x `[N, C]` on tensors (gather + batched matmul, differentiable).
    fn apply_tensor(&self, x: Tensor<2>) -> Tensor<2> {
        let [n, c] = x.dims();
        let device = x.device();
        let m = self.max_row;
        let index: Vec<i64> = self.columns.iter().map(|&j| j as i64).collect();
        let index = Tensor::<1, Int>::from_data(TensorData::new(index, [n * m]), &device);
        let weight =
            Tensor::<3>::from_data(TensorData::new(self.values.clone(), [n, 1, m]), &device);
        let gathered = x.select(0, index).reshape([n, m, c]);
        weight.matmul(gathered).reshape([n, c])
    }
}

/// One Chebyshev graph convolution layer. Parameters: `weights: [K, H, H']` (W_k, shared by
/// every node) and `bias: [H']`.
///
/// Initialisation: Glorot-uniform over the stacked `[K·H, H']` matrix, times `gain`; zero bias.
#[derive(Module, Debug)]
pub struct ChebConv {
    /// Filter coefficients W_k, `[K, H, H']`.
    pub weights: Param<Tensor<3>>,
    /// Bias b, `[H']`.
    pub bias: Param<Tensor<1>>,
    #[module(skip)]
    graph: Arc<ChebGraph>,
}

impl ChebConv {
    /// A fresh layer of `order` (K ≥ 1) terms, `fin → fout` features, on `graph`.
    pub fn new(
        graph: Arc<ChebGraph>,
        order: usize,
        fin: usize,
        fout: usize,
        gain: f32,
        device: &Device,
    ) -> Result<Self, NetError> {
        if order == 0 || fin == 0 || fout == 0 {
            return Err(NetError::Config(format!(
                "Chebyshev layer needs K, H, H' > 0, got {order}, {fin}, {fout}"
            )));
        }
        let bound = gain as f64 * (6.0 / (order * fin + fout) as f64).sqrt();
        let w = Tensor::random(
            [order, fin, fout],
            Distribution::Uniform(-bound, bound),
            device,
        );
        Ok(Self {
            weights: Param::from_tensor(w),
            bias: Param::from_tensor(Tensor::zeros([fout], device)),
            graph,
        })
    }

    /// The graph it convolves over.
    pub fn graph(&self) -> &Arc<ChebGraph> {
        &self.graph
    }

    /// (K, H, H').
    pub fn dims(&self) -> (usize, usize, usize) {
        let [k, fi, fo] = self.weights.dims();
        (k, fi, fo)
    }

    /// `x: [B, N, H]` → `[B, N, H']`.
    pub fn forward(&self, x: Tensor<3>) -> Result<Tensor<3>, NetError> {
        let [b, n, fi] = x.dims();
        let (order, kfi, fo) = self.dims();
        if n != self.graph.num_nodes() || fi != kfi {
            return Err(NetError::Config(format!(
                "Chebyshev layer input: expected [B, {}, {kfi}], got {:?}",
                self.graph.num_nodes(),
                x.dims()
            )));
        }
        if b == 0 || n == 0 {
            return Ok(Tensor::zeros([b, n, fo], &x.device()));
        }
        // Node-major [N, B·H] so that L̃ acts on rows.
        let t0 = x.swap_dims(0, 1).reshape([n, b * fi]);
        let mut terms = vec![t0.clone()];
        if order > 1 {
            let mut prev = t0;
            let mut cur = self.graph.apply_tensor(prev.clone());
            terms.push(cur.clone());
            for _ in 2..order {
                let next = self.graph.apply_tensor(cur.clone()).mul_scalar(2.0) - prev;
                terms.push(next.clone());
                prev = cur;
                cur = next;
            }
        }
        // [N, B, K·H] (term-major inside a row, matching W's [K, H] flattening).
        let stacked = Tensor::cat(
            terms.into_iter().map(|t| t.reshape([n, b, fi])).collect(),
            2,
        );
        let w = self.weights.val().reshape([order * fi, fo]);
        let y = stacked.reshape([n * b, order * fi]).matmul(w) + self.bias.val().unsqueeze::<2>();
        Ok(y.reshape([n, b, fo]).swap_dims(0, 1))
    }
}
