//! The SAGCN block structure (see [`crate::nets`]) with every SAGC replaced by a shared-weight
//! Chebyshev convolution ([`ChebConv`]): the paper's "unstructured graph convolution" ablation.
//!
//! ```text
//! x ─ Cheb(H_in→H1) ─ L/2 × ResBlock ─ [GlobalBlock] ─ L/2 × ResBlock ─ ELU ─ Cheb(H1→H_out)
//! ResBlock(x)    = x + Cheb(ELU(BN(Cheb(ELU(BN(x))))))            (BN optional)
//! GlobalBlock(x) = [x +] (b + W Σ_l ELU(BN(x))_l)                 (shared-weight dense block)
//! ```
//!
//! The dense block of DeltaNet sets every a_kl = 1; with one kernel shared by all nodes that
//! becomes b + W Σ_l f_l, which [`GlobalBlock`] computes.

use std::path::Path;
use std::sync::Arc;

use burn::module::{Module, Param};
use burn::nn::{BatchNorm, BatchNormConfig};
use burn::tensor::activation::elu;
use burn::tensor::{Device, Distribution, Tensor};
use serde::{Deserialize, Serialize};

use super::cheb::{ChebConv, ChebGraph};
use crate::nets::NetError;

/// Every number of a [`ChebNet`] (serde). Same meaning as [`crate::nets::SagcnConfig`] plus
/// the Chebyshev order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ChebNetConfig {
    /// Input features per node H_input.
    pub input: usize,
    /// Hidden features per node H1.
    pub hidden: usize,
    /// Output features per node H_output.
    pub output: usize,
    /// Residual blocks L (half before, half after the global block).
    pub blocks: usize,
    /// Chebyshev terms K (Defferrard's K: polynomial degree K − 1).
    pub order: usize,
    /// Power-iteration steps for λ_max.
    pub power_iterations: usize,
    /// Batch normalisation in the residual and global blocks.
    pub batch_norm: bool,
    /// Insert the shared-weight dense block in the middle (DeltaNet's structure).
    pub dense_block: bool,
    /// Add the dense block's input to its output.
    pub dense_skip: bool,
    /// ELU α.
    pub elu_alpha: f64,
    /// Glorot gain of the hidden layers.
    pub gain: f32,
    /// Glorot gain of the output layer.
    pub output_gain: f32,
    /// Batch norm ε.
    pub bn_epsilon: f64,
    /// Batch norm momentum.
    pub bn_momentum: f64,
}

impl Default for ChebNetConfig {
    fn default() -> Self {
        Self {
            input: 16,
            hidden: 16,
            output: 16,
            blocks: 8,
            order: 3,
            power_iterations: 100,
            batch_norm: true,
            dense_block: false,
            dense_skip: true,
            elu_alpha: 1.0,
            gain: 1.0,
            output_gain: 0.1,
            bn_epsilon: 1e-5,
            bn_momentum: 0.1,
        }
    }
}

impl ChebNetConfig {
    /// The EGNet replacement: input 6(F+1), output 6, batch norm, no dense block.
    pub fn egnet(frames_back: usize) -> Self {
        Self {
            input: 6 * (frames_back + 1),
            output: 6,
            ..Self::default()
        }
    }

    /// The DeltaNet replacement: input 3(F+1), output 3, dense block, no batch norm.
    pub fn deltanet(frames_back: usize) -> Self {
        Self {
            input: 3 * (frames_back + 1),
            output: 3,
            batch_norm: false,
            dense_block: true,
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<(), NetError> {
        if self.input == 0 || self.hidden == 0 || self.output == 0 || self.order == 0 {
            return Err(NetError::Config(format!(
                "feature sizes and order must be positive: {} → {} → {}, K = {}",
                self.input, self.hidden, self.output, self.order
            )));
        }
        let finite = self.elu_alpha.is_finite()
            && self.bn_momentum.is_finite()
            && self.bn_epsilon.is_finite()
            && self.gain.is_finite()
            && self.output_gain.is_finite();
        if !finite || self.bn_epsilon <= 0.0 {
            return Err(NetError::Config(
                "gains, α, ε and momentum must be finite, ε > 0".into(),
            ));
        }
        Ok(())
    }
}

/// x + Cheb(ELU(BN(Cheb(ELU(BN(x)))))).
#[derive(Module, Debug)]
pub struct ChebBlock {
    /// First batch norm.
    pub bn1: Option<BatchNorm>,
    /// First convolution.
    pub conv1: ChebConv,
    /// Second batch norm.
    pub bn2: Option<BatchNorm>,
    /// Second convolution.
    pub conv2: ChebConv,
}

/// [x +] b + W Σ_l ELU(BN(x))_l, W `[H, H]` and b `[H]` shared by all nodes.
#[derive(Module, Debug)]
pub struct GlobalBlock {
    /// Batch norm.
    pub bn: Option<BatchNorm>,
    /// W, `[H, H]` (input × output).
    pub weight: Param<Tensor<2>>,
    /// b, `[H]`.
    pub bias: Param<Tensor<1>>,
}

/// The Chebyshev-convolution network over a fixed graph.
#[derive(Module, Debug)]
pub struct ChebNet {
    /// H_input → H1.
    pub input: ChebConv,
    /// Residual blocks before the global block.
    pub before: Vec<ChebBlock>,
    /// The global (dense) block.
    pub dense: Option<GlobalBlock>,
    /// Residual blocks after it.
    pub after: Vec<ChebBlock>,
    /// H1 → H_output.
    pub output: ChebConv,
    #[module(skip)]
    config: ChebNetConfig,
}

fn norm(bn: &Option<BatchNorm>, x: Tensor<3>) -> Tensor<3> {
    match bn {
        Some(bn) => bn.forward(x.swap_dims(1, 2)).swap_dims(1, 2),
        None => x,
    }
}

impl ChebNet {
    /// A fresh network on the graph of `adjacency` (one neighbour list per node).
    pub fn from_adjacency(
        config: &ChebNetConfig,
        adjacency: &[Vec<u32>],
        device: &Device,
    ) -> Result<Self, NetError> {
        config.validate()?;
        let graph = Arc::new(ChebGraph::from_adjacency(
            adjacency,
            config.power_iterations,
        )?);
        Self::new(config, graph, device)
    }

    /// A fresh network on a prepared graph.
    pub fn new(
        config: &ChebNetConfig,
        graph: Arc<ChebGraph>,
        device: &Device,
    ) -> Result<Self, NetError> {
        config.validate()?;
        let (h, k) = (config.hidden, config.order);
        let conv = |fi, fo, gain| ChebConv::new(graph.clone(), k, fi, fo, gain, device);
        let bn = || {
            config.batch_norm.then(|| {
                BatchNormConfig::new(h)
                    .with_epsilon(config.bn_epsilon)
                    .with_momentum(config.bn_momentum)
                    .init(device)
            })
        };
        let block = || -> Result<ChebBlock, NetError> {
            Ok(ChebBlock {
                bn1: bn(),
                conv1: conv(h, h, config.gain)?,
                bn2: bn(),
                conv2: conv(h, h, config.gain)?,
            })
        };
        let first = config.blocks / 2;
        // Σ_l over N nodes grows the variance N-fold: divide the bound by √N (as SAGC does).
        let n = graph.num_nodes().max(1) as f64;
        let bound = config.gain as f64 * (3.0 / h as f64).sqrt() / n.sqrt();
        let dense = config.dense_block.then(|| GlobalBlock {
            bn: bn(),
            weight: Param::from_tensor(Tensor::random(
                [h, h],
                Distribution::Uniform(-bound, bound),
                device,
            )),
            bias: Param::from_tensor(Tensor::zeros([h], device)),
        });
        Ok(Self {
            input: conv(config.input, h, config.gain)?,
            before: (0..first).map(|_| block()).collect::<Result<_, _>>()?,
            dense,
            after: (first..config.blocks)
                .map(|_| block())
                .collect::<Result<_, _>>()?,
            output: conv(h, config.output, config.output_gain)?,
            config: config.clone(),
        })
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &ChebNetConfig {
        &self.config
    }

    /// Number of graph nodes N.
    pub fn num_nodes(&self) -> usize {
        self.input.graph().num_nodes()
    }

    fn res(&self, b: &ChebBlock, x: Tensor<3>) -> Result<Tensor<3>, NetError> {
        let a = self.config.elu_alpha;
        let t = b.conv1.forward(elu(norm(&b.bn1, x.clone()), a))?;
        let t = b.conv2.forward(elu(norm(&b.bn2, t), a))?;
        Ok(x + t)
    }

    /// `x: [B, N, H_input]` → `[B, N, H_output]`.
    pub fn forward(&self, x: Tensor<3>) -> Result<Tensor<3>, NetError> {
        let a = self.config.elu_alpha;
        let mut t = self.input.forward(x)?;
        for b in &self.before {
            t = self.res(b, t)?;
        }
        if let Some(d) = &self.dense {
            let [b, n, h] = t.dims();
            let s = elu(norm(&d.bn, t.clone()), a).sum_dim(1).reshape([b, h]); // [B, H]
            let g = s.matmul(d.weight.val()) + d.bias.val().unsqueeze::<2>();
            let u = g.unsqueeze_dim::<3>(1).expand([b, n, h]);
            t = if self.config.dense_skip { t + u } else { u };
        }
        for b in &self.after {
            t = self.res(b, t)?;
        }
        self.output.forward(elu(t, a))
    }

    /// Writes the parameters (and batch-norm statistics) to a burnpack file.
    pub fn save(&self, path: &Path) -> Result<(), NetError> {
        super::save(self.clone(), path)
    }

    /// Loads parameters saved by [`Self::save`] into this network (same config and graph).
    pub fn load(self, path: &Path) -> Result<Self, NetError> {
        super::load(self, path)
    }
}
