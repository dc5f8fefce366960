//! Structure Aware Graph Convolution (SAGC, Sec. 3.3.2, Eq. 5–6 of the paper, both unlabelled)
//! on plain slices, without a tensor framework:
//!
//! f'_k = b_k + Σ_{l ∈ N_R(k)} a_kl K_l f_l,   a_kl = r_kl / Σ_{l ∈ N_R(k)} r_kl,
//!
//! with a kernel K_l ∈ ℝ^{H'×H} per *source* node l, a bias b_k per node, and r_kl the inverse
//! ring value. The dense block (Sec. 3.3.3) sets every a_kl = 1 over all nodes; it is computed
//! in O(N) because Σ_l K_l f_l is the same for every k.
//!
//! One layout throughout: kernels `[N, H, H']` (row l holds K_lᵀ), biases `[N, H']`.
//!
//! | module | contents |
//! | --- | --- |
//! | [`graph`] | [`SagcGraph`] (CSR R-ring neighbourhoods with the a_kl of Eq. 6, unlabelled), [`SagcTopology`] (sparse rings with the transposed CSR, or the dense block) |
//! | [`order`] | [`order::locality_order`] (a node order with locality, by recursive bisection) and [`SagcGraph::permuted`]: the inference network renumbers its nodes so that neighbourhoods share cache lines, whatever order the template came in |
//! | [`mesh`] | [`mesh::ring_graph`] (the R-ring graph of an adjacency), [`mesh::grid_adjacency`] (tests, benchmarks) |
//! | [`isa`] | [`Isa`]: the one instruction-set dispatch (portable, AVX2, AVX-512, AMX) |
//! | [`kernel`] | the training kernels: forward and backward, batch-major `x: [B, N, H]` |
//! | [`weights`] | [`SagcnWeights`]: a SAGCN's numbers, saved and loaded as `.safetensors` |
//! | [`standardise`] | [`InputStandardisation`]: inputs standardised per node and feature for training, folded into the input layer for shipping |
//! | [`plain`] | [`PlainSagcn`]: the network evaluated for inference, node-major `[N, B, H]`, f32 / bf16 weights, AVX-512 and AMX kernels |
//!
//! Two kernel families remain, because they compute different things in different layouts:
//! the training kernels take burn's batch-major tensors and have a backward pass (batch norm and
//! ELU stay burn operations, differentiated by burn); the inference kernels fuse the folded
//! batch norm and ELU into each layer's product, keep activations node-major so that a batch
//! reads every weight once, and have bf16, register-blocked AVX-512 and AMX tile versions.

#![warn(missing_docs)]

pub mod graph;
pub mod isa;
pub mod kernel;
pub mod mesh;
pub mod order;
pub mod plain;
pub mod standardise;
pub mod weights;

pub use graph::{SagcGraph, SagcTopology};
pub use isa::{Isa, IsaLevel};
pub use kernel::{SagcDims, SagcGrads, SagcGradsMut};
pub use plain::{PlainSagcn, Precision};
pub use standardise::InputStandardisation;
pub use weights::{
    BatchNormWeights, BlockWeights, DenseWeights, LayerWeights, SagcnWeights, WeightsError,
};

/// Errors of the SAGC graph, kernels and evaluator.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SagcError {
    /// The CSR arrays are inconsistent.
    #[error("invalid SAGC graph: {0}")]
    Csr(String),
    /// A row's inverse ring values do not sum to a positive number.
    #[error("inverse ring values of node {node} sum to {sum}, weights undefined")]
    ZeroRingSum {
        /// Row index k.
        node: usize,
        /// The offending sum.
        sum: f32,
    },
    /// Network weights are inconsistent in themselves ([`SagcnWeights::validate`]).
    #[error("SAGCN weights: {0}")]
    Weights(String),
    /// A tensor or slice has the wrong size.
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// Which argument.
        what: &'static str,
        /// What was expected.
        expected: String,
        /// What was given.
        got: String,
    },
}
