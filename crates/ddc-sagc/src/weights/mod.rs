//! [`SagcnWeights`]: every number of a trained SAGCN (EGNet, DeltaNet) as plain `f32`, the
//! exchange format between training (burn's `Sagcn::plain_weights`) and inference
//! ([`crate::PlainSagcn`]), saved and loaded as `.safetensors` ([`SagcnWeights::save`],
//! [`SagcnWeights::load`]).
//!
//! Architecture (see ddc-learn's `nets`), all activations `[B, N, features]`:
//!
//! ```text
//! x ─ SAGC(H_in→H1) ─ before × ResBlock ─ [DenseBlock] ─ after × ResBlock ─ ELU ─ SAGC(H1→H_out)
//! ResBlock(x)   = x + SAGC(ELU(BN(SAGC(ELU(BN(x))))))          (BN optional)
//! DenseBlock(x) = [x +] SAGC_dense(ELU(BN(x)))                 (every a_kl = 1)
//! ```
//!
//! Batch norm is stored as trained (γ, β, running mean, running variance, ε) and folded into a
//! scale and shift only where it is evaluated ([`BatchNormWeights::fold`]). The graph itself is
//! not stored: it is rebuilt from the character ([`crate::mesh::ring_graph`] with
//! [`SagcnWeights::rings`]); N and every layer shape are, so that a mismatch is an error.

mod file;

pub use file::WeightsError;

/// One SAGC layer (Eq. 5, unlabelled): `fin` = H → `fout` = H' features over N nodes.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerWeights {
    /// Input features per node H.
    pub fin: usize,
    /// Output features per node H'.
    pub fout: usize,
    /// Per-node kernels, row l holding K_lᵀ: `[N, H, H']`.
    pub kernels: Vec<f32>,
    /// Per-node biases b_k: `[N, H']`.
    pub bias: Vec<f32>,
}

/// A batch norm over the feature channel with its running statistics, `[H]` each.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchNormWeights {
    /// Scale γ, `[H]`.
    pub gamma: Vec<f32>,
    /// Shift β, `[H]`.
    pub beta: Vec<f32>,
    /// Running mean, `[H]`.
    pub running_mean: Vec<f32>,
    /// Running (biased) variance, `[H]`.
    pub running_var: Vec<f32>,
    /// ε added to the variance.
    pub epsilon: f32,
}

impl BatchNormWeights {
    /// The inference form folded into one multiply-add per feature: BN(x) = x·scale + shift with
    /// scale = γ / √(var + ε) and shift = β − mean·scale, `[H]` each.
    pub fn fold(&self) -> (Vec<f32>, Vec<f32>) {
        let eps = self.epsilon;
        let scale: Vec<f32> = self
            .gamma
            .iter()
            .zip(&self.running_var)
            .map(|(g, v)| g / (v + eps).sqrt())
            .collect();
        let shift = self
            .beta
            .iter()
            .zip(&self.running_mean)
            .zip(&scale)
            .map(|((b, m), s)| b - m * s)
            .collect();
        (scale, shift)
    }
}

/// x + conv2(ELU(bn2(conv1(ELU(bn1(x)))))).
#[derive(Clone, Debug, PartialEq)]
pub struct BlockWeights {
    /// First batch norm.
    pub bn1: Option<BatchNormWeights>,
    /// First convolution, H1 → H1.
    pub conv1: LayerWeights,
    /// Second batch norm.
    pub bn2: Option<BatchNormWeights>,
    /// Second convolution, H1 → H1.
    pub conv2: LayerWeights,
}

/// [x +] conv(ELU(bn(x))) with the dense SAGC (every a_kl = 1).
#[derive(Clone, Debug, PartialEq)]
pub struct DenseWeights {
    /// Batch norm.
    pub bn: Option<BatchNormWeights>,
    /// The dense convolution, H1 → H1.
    pub conv: LayerWeights,
}

/// Every number of a SAGCN over N nodes (see the module docs), `f32`.
#[derive(Clone, Debug, PartialEq)]
pub struct SagcnWeights {
    /// Graph nodes N.
    pub nodes: usize,
    /// Ring radius R of the neighbourhoods the network was trained on.
    pub rings: u32,
    /// Input features per node H_input.
    pub input: usize,
    /// Hidden features per node H1.
    pub hidden: usize,
    /// Output features per node H_output.
    pub output: usize,
    /// Add the dense block's input to its output.
    pub dense_skip: bool,
    /// ELU α.
    pub elu_alpha: f32,
    /// H_input → H1.
    pub input_layer: LayerWeights,
    /// Residual blocks before the dense block.
    pub before: Vec<BlockWeights>,
    /// The dense block.
    pub dense: Option<DenseWeights>,
    /// Residual blocks after the dense block.
    pub after: Vec<BlockWeights>,
    /// H1 → H_output.
    pub output_layer: LayerWeights,
}

impl LayerWeights {
    /// The layer for nodes renumbered by `order` (new node k is old node `order[k]`): kernel
    /// and bias rows moved with their node. `order` must be a permutation of 0..N.
    pub fn permuted(&self, order: &[u32]) -> LayerWeights {
        let (kw, bw) = (self.fin * self.fout, self.fout);
        let rows = |v: &[f32], w: usize| -> Vec<f32> {
            order
                .iter()
                .flat_map(|&old| &v[old as usize * w..(old as usize + 1) * w])
                .copied()
                .collect()
        };
        LayerWeights {
            fin: self.fin,
            fout: self.fout,
            kernels: rows(&self.kernels, kw),
            bias: rows(&self.bias, bw),
        }
    }
}

impl SagcnWeights {
    /// The network for nodes renumbered by `order` (new node k is old node `order[k]`, a
    /// permutation of 0..N): every layer's per-node rows move with their node (the dense
    /// block's too: it sums over all nodes, so only the order of that sum changes); batch norm
    /// is per feature and stays.
    pub fn permuted(&self, order: &[u32]) -> SagcnWeights {
        let block = |b: &BlockWeights| BlockWeights {
            bn1: b.bn1.clone(),
            conv1: b.conv1.permuted(order),
            bn2: b.bn2.clone(),
            conv2: b.conv2.permuted(order),
        };
        SagcnWeights {
            nodes: self.nodes,
            rings: self.rings,
            input: self.input,
            hidden: self.hidden,
            output: self.output,
            dense_skip: self.dense_skip,
            elu_alpha: self.elu_alpha,
            input_layer: self.input_layer.permuted(order),
            before: self.before.iter().map(block).collect(),
            dense: self.dense.as_ref().map(|d| DenseWeights {
                bn: d.bn.clone(),
                conv: d.conv.permuted(order),
            }),
            after: self.after.iter().map(block).collect(),
            output_layer: self.output_layer.permuted(order),
        }
    }

    /// Residual blocks L (before and after the dense block).
    pub fn blocks(&self) -> usize {
        self.before.len() + self.after.len()
    }

    /// Whether the residual and dense blocks have batch norm (all of them, or none: see
    /// [`Self::validate`]).
    pub fn batch_norm(&self) -> bool {
        self.norm_slots()
            .first()
            .is_some_and(|(_, bn)| bn.is_some())
    }

    /// Every batch-norm slot (residual blocks' bn1 and bn2, the dense block's bn) with its
    /// tensor-name prefix (`before.0.bn1`, …, `dense.bn`), in network order.
    fn norm_slots(&self) -> Vec<(String, &Option<BatchNormWeights>)> {
        let mut out = Vec::new();
        for (stage, blocks) in [("before", &self.before), ("after", &self.after)] {
            if stage == "after" {
                if let Some(d) = &self.dense {
                    out.push(("dense.bn".to_string(), &d.bn));
                }
            }
            for (i, b) in blocks.iter().enumerate() {
                out.push((format!("{stage}.{i}.bn1"), &b.bn1));
                out.push((format!("{stage}.{i}.bn2"), &b.bn2));
            }
        }
        out
    }

    /// Every layer with its tensor-name prefix (`input`, `before.0.conv1`, …, `output`), in
    /// network order.
    pub(crate) fn layers(&self) -> Vec<(String, &LayerWeights)> {
        let mut out = vec![("input".to_string(), &self.input_layer)];
        for (stage, blocks) in [("before", &self.before), ("after", &self.after)] {
            if stage == "after" {
                if let Some(d) = &self.dense {
                    out.push(("dense.conv".to_string(), &d.conv));
                }
            }
            for (i, b) in blocks.iter().enumerate() {
                out.push((format!("{stage}.{i}.conv1"), &b.conv1));
                out.push((format!("{stage}.{i}.conv2"), &b.conv2));
            }
        }
        out.push(("output".to_string(), &self.output_layer));
        out
    }

    /// Every present batch norm with its tensor-name prefix.
    pub(crate) fn batch_norms(&self) -> Vec<(String, &BatchNormWeights)> {
        self.norm_slots()
            .into_iter()
            .filter_map(|(name, bn)| bn.as_ref().map(|bn| (name, bn)))
            .collect()
    }

    /// Checks that every array has the size N and the feature counts imply, that the layers
    /// chain (H_input → H1 … H1 → H_output), and that batch norm is on all blocks or none.
    pub fn validate(&self) -> Result<(), WeightsError> {
        let n = self.nodes;
        let (hi, h, ho) = (self.input, self.hidden, self.output);
        let bad = |tensor: String, expected: Vec<usize>, got: Vec<usize>| {
            Err(WeightsError::Inconsistent {
                tensor,
                expected,
                got,
            })
        };
        if hi == 0 || h == 0 || ho == 0 {
            return bad("feature sizes".into(), vec![1, 1, 1], vec![hi, h, ho]);
        }
        for (name, layer) in self.layers() {
            let (fi, fo) = match name.as_str() {
                "input" => (hi, h),
                "output" => (h, ho),
                _ => (h, h),
            };
            if (layer.fin, layer.fout) != (fi, fo) {
                return bad(
                    format!("{name} features"),
                    vec![fi, fo],
                    vec![layer.fin, layer.fout],
                );
            }
            if layer.kernels.len() != n * fi * fo {
                return bad(
                    format!("{name}.kernels"),
                    vec![n, fi, fo],
                    vec![layer.kernels.len()],
                );
            }
            if layer.bias.len() != n * fo {
                return bad(format!("{name}.bias"), vec![n, fo], vec![layer.bias.len()]);
            }
        }
        let slots = self.norm_slots().len();
        let with = self.batch_norms().len();
        if with != 0 && with != slots {
            return bad("batch norms present".into(), vec![slots], vec![with]);
        }
        for (name, bn) in self.batch_norms() {
            let stats = [
                ("gamma", &bn.gamma),
                ("beta", &bn.beta),
                ("running_mean", &bn.running_mean),
                ("running_var", &bn.running_var),
            ];
            for (what, v) in stats {
                if v.len() != h {
                    return bad(format!("{name}.{what}"), vec![h], vec![v.len()]);
                }
            }
        }
        Ok(())
    }
}
