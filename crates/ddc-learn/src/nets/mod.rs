//! Structure Aware Graph Convolutional Networks (SAGCN, Sec. 3.3.3 of the paper) and the two
//! networks built from them: EGNet on the embedded graph (Sec. 3.3.1) and DeltaNet on the
//! template mesh (Sec. 3.5.1).
//!
//! Architecture, all tensors `[B, N, features]`:
//!
//! ```text
//! x ─ SAGC(H_in→H1) ─ L/2 × ResBlock ─ [DenseBlock] ─ L/2 × ResBlock ─ ELU ─ SAGC(H1→H_out)
//! ResBlock(x)   = x + SAGC(ELU(BN(SAGC(ELU(BN(x))))))          (BN optional)
//! DenseBlock(x) = [x +] SAGC_dense(ELU(BN(x)))                 (every a_kl = 1)
//! ```
//!
//! [`Sagcn::plain_weights`] exports the numbers as `ddc_sagc::SagcnWeights` (batch norm with
//! its running statistics), the form the runtime evaluates and checkpoints store as
//! `.safetensors`; [`Sagcn::load_plain_weights`] imports them.
//!
//! [`texnet`]: TexNet, the dynamic texture UNet (Sec. 3.6), the burn twin of
//! `ddc_texnet::PlainTexNet`.

mod plain;
pub mod texnet;

use std::path::Path;
use std::sync::Arc;

use burn::module::Module;
use burn::nn::{BatchNorm, BatchNormConfig};
use burn::tensor::activation::elu;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::sagc::mesh::ring_graph;
use crate::sagc::{Sagc, SagcConfig, SagcError, SagcGraph, SagcImpl, SagcTopology};

pub use ddc_sagc::{SagcnWeights, WeightsError};

/// Errors of the networks.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// A SAGC layer rejected its input.
    #[error(transparent)]
    Sagc(#[from] SagcError),
    /// The configuration is unusable.
    #[error("invalid SAGCN configuration: {0}")]
    Config(String),
    /// Plain weights are inconsistent, or a `.safetensors` file cannot be used.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// Saving or loading a checkpoint failed.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// Every number of a SAGCN (serde). Defaults follow the paper: H1 = 16, L = 8, R = 3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SagcnConfig {
    /// Input features per node H_input.
    pub input: usize,
    /// Hidden features per node H1.
    pub hidden: usize,
    /// Output features per node H_output.
    pub output: usize,
    /// Residual blocks L (half before, half after the dense block; an odd L puts the extra
    /// block after it).
    pub blocks: usize,
    /// Ring radius R of the neighbourhoods (used by [`Sagcn::from_adjacency`]).
    pub rings: u32,
    /// Batch normalisation in the residual and dense blocks.
    pub batch_norm: bool,
    /// Insert the dense block in the middle.
    pub dense_block: bool,
    /// Add the dense block's input to its output. The paper's text has no skip here; without
    /// one the dense output is the same vector at every node plus that node's bias, so all
    /// local information before it would be lost. On by default.
    pub dense_skip: bool,
    /// ELU α.
    pub elu_alpha: f64,
    /// Glorot gain of the hidden SAGC layers.
    pub gain: f32,
    /// Glorot gain of the output layer; small so that an untrained network predicts a small
    /// deformation.
    pub output_gain: f32,
    /// Batch norm ε.
    pub bn_epsilon: f64,
    /// Batch norm momentum.
    pub bn_momentum: f64,
}

impl Default for SagcnConfig {
    fn default() -> Self {
        Self {
            input: 16,
            hidden: 16,
            output: 16,
            blocks: 8,
            rings: 3,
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

impl SagcnConfig {
    /// EGNet (Sec. 3.3.3): input 6(F+1) (posed graph rotations and translations of F+1
    /// frames), output 6 (A and T), batch norm, no dense block.
    pub fn egnet(frames_back: usize) -> Self {
        Self {
            input: 6 * (frames_back + 1),
            output: 6,
            ..Self::default()
        }
    }

    /// DeltaNet (Sec. 3.5.1): input 3(F+1) (posed vertex positions), output 3 (displacements),
    /// with the dense block and without batch norm (Sec. 3.7).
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
        if self.input == 0 || self.hidden == 0 || self.output == 0 {
            return Err(NetError::Config(format!(
                "feature sizes must be positive: {} → {} → {}",
                self.input, self.hidden, self.output
            )));
        }
        let finite = [self.elu_alpha, self.bn_epsilon, self.bn_momentum]
            .iter()
            .all(|v| v.is_finite())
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

/// Optional batch norm over the feature channel of `[B, N, F]`.
fn norm(bn: &Option<BatchNorm>, x: Tensor<3>) -> Tensor<3> {
    match bn {
        // BatchNorm normalises dim 1: move features there and back.
        Some(bn) => bn.forward(x.swap_dims(1, 2)).swap_dims(1, 2),
        None => x,
    }
}

/// x + SAGC(ELU(BN(SAGC(ELU(BN(x)))))).
#[derive(Module, Debug)]
pub struct ResBlock {
    /// First batch norm.
    pub bn1: Option<BatchNorm>,
    /// First convolution.
    pub conv1: Sagc,
    /// Second batch norm.
    pub bn2: Option<BatchNorm>,
    /// Second convolution.
    pub conv2: Sagc,
}

/// [x +] SAGC_dense(ELU(BN(x))).
#[derive(Module, Debug)]
pub struct DenseBlock {
    /// Batch norm.
    pub bn: Option<BatchNorm>,
    /// The dense SAGC (every a_kl = 1).
    pub conv: Sagc,
}

/// A SAGCN over a fixed graph.
#[derive(Module, Debug)]
pub struct Sagcn {
    /// H_input → H1.
    pub input: Sagc,
    /// Residual blocks before the dense block.
    pub before: Vec<ResBlock>,
    /// The dense block.
    pub dense: Option<DenseBlock>,
    /// Residual blocks after the dense block.
    pub after: Vec<ResBlock>,
    /// H1 → H_output.
    pub output: Sagc,
    #[module(skip)]
    config: SagcnConfig,
}

impl Sagcn {
    /// A freshly initialised network over the R-ring graph `graph` (its weights a_kl of
    /// Eq. 6, unlabelled, given).
    pub fn new(config: &SagcnConfig, graph: SagcGraph, device: &Device) -> Result<Self, NetError> {
        config.validate()?;
        let n = graph.num_nodes();
        let rings = Arc::new(SagcTopology::sparse(graph)?);
        let h = config.hidden;
        let sagc = |fi, fo, gain, topo: &Arc<SagcTopology>| {
            Sagc::new(
                &SagcConfig {
                    fin: fi,
                    fout: fo,
                    gain,
                },
                topo.clone(),
                device,
            )
        };
        let bn = || {
            config.batch_norm.then(|| {
                BatchNormConfig::new(h)
                    .with_epsilon(config.bn_epsilon)
                    .with_momentum(config.bn_momentum)
                    .init(device)
            })
        };
        let block = || ResBlock {
            bn1: bn(),
            conv1: sagc(h, h, config.gain, &rings),
            bn2: bn(),
            conv2: sagc(h, h, config.gain, &rings),
        };
        let first = config.blocks / 2;
        let dense = config.dense_block.then(|| DenseBlock {
            bn: bn(),
            conv: sagc(h, h, config.gain, &Arc::new(SagcTopology::dense(n))),
        });
        Ok(Self {
            input: sagc(config.input, h, config.gain, &rings),
            before: (0..first).map(|_| block()).collect(),
            dense,
            after: (first..config.blocks).map(|_| block()).collect(),
            output: sagc(h, config.output, config.output_gain, &rings),
            config: config.clone(),
        })
    }

    /// Builds the `config.rings`-ring graph of an adjacency (one neighbour list per node) and
    /// the network on it.
    pub fn from_adjacency(
        config: &SagcnConfig,
        adjacency: &[Vec<u32>],
        device: &Device,
    ) -> Result<Self, NetError> {
        Self::new(config, ring_graph(adjacency, config.rings)?, device)
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &SagcnConfig {
        &self.config
    }

    /// Number of graph nodes N.
    pub fn num_nodes(&self) -> usize {
        self.input.topology().num_nodes()
    }

    /// Switches every SAGC layer between the fused op and the composed formulation.
    pub fn with_impl(mut self, implementation: SagcImpl) -> Self {
        let set = |s: Sagc| s.with_impl(implementation);
        self.input = set(self.input);
        self.output = set(self.output);
        let blocks = |v: Vec<ResBlock>| -> Vec<ResBlock> {
            v.into_iter()
                .map(|b| ResBlock {
                    conv1: set(b.conv1),
                    conv2: set(b.conv2),
                    ..b
                })
                .collect()
        };
        self.before = blocks(self.before);
        self.after = blocks(self.after);
        if let Some(d) = self.dense.take() {
            self.dense = Some(DenseBlock {
                conv: set(d.conv),
                ..d
            });
        }
        self
    }

    fn res(&self, b: &ResBlock, x: Tensor<3>) -> Result<Tensor<3>, NetError> {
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
            let u = d.conv.forward(elu(norm(&d.bn, t.clone()), a))?;
            t = if self.config.dense_skip { t + u } else { u };
        }
        for b in &self.after {
            t = self.res(b, t)?;
        }
        Ok(self.output.forward(elu(t, a))?)
    }

    /// Writes the parameters (and batch-norm statistics) to a burnpack file.
    pub fn save(&self, path: &Path) -> Result<(), NetError> {
        self.clone()
            .save_file(path)
            .map_err(|e| NetError::Checkpoint {
                path: path.display().to_string(),
                message: e.to_string(),
            })
    }

    /// Loads parameters saved by [`Self::save`] into this network (same config and graph).
    pub fn load(self, path: &Path) -> Result<Self, NetError> {
        self.try_load_file(path).map_err(|e| NetError::Checkpoint {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }
}

/// Splits EGNet's output `[B, K, 6]` into the graph rotations A (axis-angle) and translations
/// T, each `[B, K, 3]`.
pub fn split_egnet_output(y: Tensor<3>) -> (Tensor<3>, Tensor<3>) {
    let [b, k, _] = y.dims();
    (
        y.clone().slice([0..b, 0..k, 0..3]),
        y.slice([0..b, 0..k, 3..6]),
    )
}
