//! Input standardisation of a SAGCN, and its folding into the input layer.
//!
//! A network is trained on standardised inputs x̂ = (x − μ) / σ, per node and feature, with μ
//! and σ taken over the training frames ([`InputStandardisation::of`]); the weights it ships
//! take raw inputs, because the affine map is folded into the first SAGC layer
//! ([`InputStandardisation::fold`]). With f'_k = b_k + Σ_l a_kl K_l f_l (Eq. 5, kernels per
//! source node l, a_kl the fixed ring weights):
//!
//! ```text
//! f'_k(x̂) = b_k + Σ_l a_kl K_l diag(1/σ_l) x_l − Σ_l a_kl K_l (μ_l / σ_l)
//!   ⇒ K_l ← K_l diag(1/σ_l),   b_k ← b_k − Σ_l a_kl K_l (μ_l / σ_l)
//! ```
//!
//! so the runtime and every reader of the plain weights stay unchanged.

use crate::graph::SagcTopology;
use crate::kernel::{self, SagcDims};
use crate::weights::SagcnWeights;
use crate::SagcError;

/// Per node and feature of an input `[N·H]`: the training frames' mean μ and spread σ
/// (serde: a checkpoint keeps the one its network was trained with).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InputStandardisation {
    /// Input features per node H.
    pub features: usize,
    /// μ, `[N·H]` (node-major, as the input).
    pub mean: Vec<f32>,
    /// σ > 0, `[N·H]`.
    pub scale: Vec<f32>,
}

impl InputStandardisation {
    /// μ and σ of `samples[f]: [N·H]` over the frames f, with H = `features`. σ = √(var + ε²)
    /// with ε the largest of: one hundredth of the largest spread of that feature over the
    /// nodes, so a node whose feature barely moves is not blown up into noise; a thousandth of
    /// |μ|, so the folded layer (which subtracts μ/σ-sized terms) keeps f32 precision; 1e-6.
    /// Errors: no sample, H = 0, or samples of different or non-multiple lengths.
    pub fn of(samples: &[Vec<f32>], features: usize) -> Result<Self, SagcError> {
        let len = samples.first().map_or(0, Vec::len);
        if samples.is_empty() || features == 0 || len == 0 || !len.is_multiple_of(features) {
            return Err(SagcError::Shape {
                what: "standardisation samples",
                expected: format!("at least one sample of N · {features} values"),
                got: format!("{} samples of {len}", samples.len()),
            });
        }
        if let Some((i, s)) = samples.iter().enumerate().find(|(_, s)| s.len() != len) {
            return Err(SagcError::Shape {
                what: "standardisation sample",
                expected: format!("{len} values"),
                got: format!("{} in sample {i}", s.len()),
            });
        }
        let count = samples.len() as f64;
        let (mut sum, mut sq) = (vec![0.0f64; len], vec![0.0f64; len]);
        for s in samples {
            for (j, &x) in s.iter().enumerate() {
                sum[j] += f64::from(x);
                sq[j] += f64::from(x) * f64::from(x);
            }
        }
        let mean: Vec<f64> = sum.iter().map(|s| s / count).collect();
        let var: Vec<f64> = (0..len)
            .map(|j| (sq[j] / count - mean[j] * mean[j]).max(0.0))
            .collect();
        let mut widest = vec![0.0f64; features];
        for (j, v) in var.iter().enumerate() {
            widest[j % features] = widest[j % features].max(v.sqrt());
        }
        let scale = var
            .iter()
            .enumerate()
            .map(|(j, v)| {
                let eps = (1e-2 * widest[j % features])
                    .max(1e-3 * mean[j].abs())
                    .max(1e-6);
                (v + eps * eps).sqrt() as f32
            })
            .collect();
        Ok(InputStandardisation {
            features,
            mean: mean.iter().map(|&m| m as f32).collect(),
            scale,
        })
    }

    /// Nodes N.
    pub fn nodes(&self) -> usize {
        self.mean.len() / self.features.max(1)
    }

    /// x ← (x − μ) / σ for every frame of `x: [B, N·H]` (B = `x.len() / (N·H)`).
    pub fn apply(&self, x: &mut [f32]) {
        for frame in x.chunks_exact_mut(self.mean.len()) {
            for ((v, m), s) in frame.iter_mut().zip(&self.mean).zip(&self.scale) {
                *v = (*v - m) / s;
            }
        }
    }

    /// `weights`, trained on standardised inputs, rewritten for raw ones (module docs);
    /// `topology` is the graph of its input layer. Errors: sizes that disagree.
    pub fn fold(
        &self,
        weights: &SagcnWeights,
        topology: &SagcTopology,
    ) -> Result<SagcnWeights, SagcError> {
        let layer = &weights.input_layer;
        let (n, h, fout) = (weights.nodes, layer.fin, layer.fout);
        if h != self.features || self.mean.len() != n * h || topology.num_nodes() != n {
            return Err(SagcError::Shape {
                what: "standardisation",
                expected: format!("N · H = {n} · {h} over a graph of {n} nodes"),
                got: format!(
                    "{} · {} over {} nodes",
                    self.nodes(),
                    self.features,
                    topology.num_nodes()
                ),
            });
        }
        let shift: Vec<f32> = self
            .mean
            .iter()
            .zip(&self.scale)
            .map(|(m, s)| m / s)
            .collect();
        let dims = SagcDims {
            batch: 1,
            nodes: n,
            fin: h,
            fout,
        };
        let zero = vec![0.0f32; n * fout];
        let correction = kernel::forward(topology, &dims, &shift, &layer.kernels, &zero)?;
        let mut folded = weights.clone();
        let out = &mut folded.input_layer;
        for (row, s) in out.kernels.chunks_exact_mut(fout).zip(&self.scale) {
            // Row (l, i) holds input feature i of node l's kernel.
            row.iter_mut().for_each(|k| *k /= s);
        }
        for (b, c) in out.bias.iter_mut().zip(&correction) {
            *b -= c;
        }
        Ok(folded)
    }
}
