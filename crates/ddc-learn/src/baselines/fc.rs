//! The fully connected ablation baseline (paper Sec. 4, "Deformation Modules"): 19 linear
//! layers with ELU between them on the normalised joint angles of the motion window
//! (`ddc_motion::FcLayout`, `[(F+1)·D']`), reshaped to per-node outputs.

use std::path::Path;

use burn::module::Module;
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::tensor::activation::elu;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::nets::NetError;

/// Every number of an [`FcNet`] (serde).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FcNetConfig {
    /// Input length (F+1)·D'.
    pub input: usize,
    /// Hidden width of every inner layer.
    pub width: usize,
    /// Linear layers in total (the paper: 19, the depth of the SAGCN).
    pub layers: usize,
    /// Output nodes (K graph nodes or N vertices).
    pub nodes: usize,
    /// Output features per node (6 for A and T, 3 for displacements).
    pub features: usize,
    /// ELU α.
    pub elu_alpha: f64,
    /// Glorot gain of the last layer; small so that an untrained network predicts little.
    pub output_gain: f64,
}

impl Default for FcNetConfig {
    fn default() -> Self {
        Self {
            input: 1,
            width: 256,
            layers: 19,
            nodes: 1,
            features: 1,
            elu_alpha: 1.0,
            output_gain: 0.1,
        }
    }
}

impl FcNetConfig {
    /// The EGNet replacement: `[B, input]` → `[B, K, 6]`.
    pub fn egnet(input: usize, nodes: usize) -> Self {
        Self {
            input,
            nodes,
            features: 6,
            ..Self::default()
        }
    }

    /// The DeltaNet replacement: `[B, input]` → `[B, N, 3]`.
    pub fn deltanet(input: usize, vertices: usize) -> Self {
        Self {
            input,
            nodes: vertices,
            features: 3,
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<(), NetError> {
        if self.input == 0 || self.width == 0 || self.nodes == 0 || self.features == 0 {
            return Err(NetError::Config(format!(
                "FC sizes must be positive: input {}, width {}, nodes {}, features {}",
                self.input, self.width, self.nodes, self.features
            )));
        }
        if self.layers == 0 {
            return Err(NetError::Config("an FC network needs ≥ 1 layer".into()));
        }
        if !(self.elu_alpha.is_finite() && self.output_gain.is_finite()) {
            return Err(NetError::Config(
                "α and the output gain must be finite".into(),
            ));
        }
        Ok(())
    }
}

/// `layers` linear layers, ELU between them (not after the last).
#[derive(Module, Debug)]
pub struct FcNet {
    /// The layers in order; weights `[d_in, d_out]`.
    pub layers: Vec<Linear>,
    #[module(skip)]
    config: FcNetConfig,
}

impl FcNet {
    /// A fresh network (burn's default Kaiming-uniform inner layers, a Glorot-uniform last
    /// layer scaled by `output_gain`).
    pub fn new(config: &FcNetConfig, device: &Device) -> Result<Self, NetError> {
        config.validate()?;
        let out = config.nodes * config.features;
        let layers = (0..config.layers)
            .map(|i| {
                let fin = if i == 0 { config.input } else { config.width };
                let last = i + 1 == config.layers;
                let fout = if last { out } else { config.width };
                let mut c = LinearConfig::new(fin, fout);
                if last {
                    c = c.with_initializer(Initializer::XavierUniform {
                        gain: config.output_gain,
                    });
                }
                c.init(device)
            })
            .collect();
        Ok(Self {
            layers,
            config: config.clone(),
        })
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &FcNetConfig {
        &self.config
    }

    /// `x: [B, input]` → `[B, nodes, features]`.
    pub fn forward(&self, x: Tensor<2>) -> Result<Tensor<3>, NetError> {
        let [b, i] = x.dims();
        if i != self.config.input {
            return Err(NetError::Config(format!(
                "FC input: expected [B, {}], got {:?}",
                self.config.input,
                x.dims()
            )));
        }
        let n = self.layers.len();
        let mut t = x;
        for (k, layer) in self.layers.iter().enumerate() {
            t = layer.forward(t);
            if k + 1 < n {
                t = elu(t, self.config.elu_alpha);
            }
        }
        Ok(t.reshape([b, self.config.nodes, self.config.features]))
    }

    /// Writes the parameters to a burnpack file.
    pub fn save(&self, path: &Path) -> Result<(), NetError> {
        super::save(self.clone(), path)
    }

    /// Loads parameters saved by [`Self::save`] into this network (same config).
    pub fn load(self, path: &Path) -> Result<Self, NetError> {
        super::load(self, path)
    }
}
