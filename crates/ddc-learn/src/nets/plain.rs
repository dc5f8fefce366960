//! A [`Sagcn`]'s numbers as plain [`SagcnWeights`] (what the runtime and the `.safetensors`
//! files of the checkpoints hold), and back.
//!
//! Batch norm is exported as trained: γ, β, ε and the running statistics, synchronised first.
//! burn keeps the latest training-mode update of a `RunningState` per thread and folds it into
//! the stored value only when the state is synchronised (`Module::valid` does; a burnpack save
//! does not, and would store the statistics of one update earlier). Exporting synchronises the
//! same way as `valid`, on the module's shared state, so the plain weights equal the `valid()`
//! module's, and a burnpack saved after the export holds the same statistics.

use burn::module::{Module, Param, RunningState};
use burn::nn::BatchNorm;
use burn::tensor::{Device, Tensor, TensorData};
use ddc_sagc::{BatchNormWeights, BlockWeights, DenseWeights, LayerWeights, SagcnWeights};

use super::{DenseBlock, NetError, ResBlock, Sagcn};
use crate::sagc::Sagc;

fn values<const D: usize>(what: &str, t: Tensor<D>) -> Result<Vec<f32>, NetError> {
    t.into_data()
        .try_into_vec_as::<f32>()
        .map_err(|e| NetError::Config(format!("{what}: values are not convertible to f32: {e:?}")))
}

fn layer(what: &str, s: &Sagc) -> Result<LayerWeights, NetError> {
    let (fin, fout) = s.features();
    Ok(LayerWeights {
        fin,
        fout,
        kernels: values(what, s.kernels.val())?,
        bias: values(what, s.bias.val())?,
    })
}

fn norm(what: &str, bn: &Option<BatchNorm>) -> Result<Option<BatchNormWeights>, NetError> {
    let Some(bn) = bn else { return Ok(None) };
    // `valid` folds the per-thread updates into the running value.
    let (mean, var) = (bn.running_mean.valid(), bn.running_var.valid());
    Ok(Some(BatchNormWeights {
        gamma: values(what, bn.gamma.val())?,
        beta: values(what, bn.beta.val())?,
        running_mean: values(what, mean.value())?,
        running_var: values(what, var.value())?,
        epsilon: bn.epsilon as f32,
    }))
}

fn block(what: &str, b: &ResBlock) -> Result<BlockWeights, NetError> {
    Ok(BlockWeights {
        bn1: norm(what, &b.bn1)?,
        conv1: layer(what, &b.conv1)?,
        bn2: norm(what, &b.bn2)?,
        conv2: layer(what, &b.conv2)?,
    })
}

/// `values` as a tensor of `shape` on `device`, or an error naming `what` when the sizes differ.
fn tensor<const D: usize>(
    what: &str,
    values: &[f32],
    shape: [usize; D],
    device: &Device,
) -> Result<Tensor<D>, NetError> {
    if values.len() != shape.iter().product::<usize>() {
        return Err(NetError::Config(format!(
            "plain weights {what}: {} values for shape {shape:?}",
            values.len()
        )));
    }
    Ok(Tensor::from_data(
        TensorData::new(values.to_vec(), shape),
        device,
    ))
}

fn set<const D: usize>(p: Param<Tensor<D>>, value: Tensor<D>) -> Param<Tensor<D>> {
    p.map(|_| value)
}

fn import_layer(what: &str, s: Sagc, w: &LayerWeights) -> Result<Sagc, NetError> {
    let [n, fi, fo] = s.kernels.dims();
    if (fi, fo) != (w.fin, w.fout) {
        return Err(NetError::Config(format!(
            "plain weights {what}: {} → {} features, the network has {fi} → {fo}",
            w.fin, w.fout
        )));
    }
    let device = s.kernels.device();
    let kernels = tensor(what, &w.kernels, [n, fi, fo], &device)?;
    let bias = tensor(what, &w.bias, [n, fo], &device)?;
    let mut s = s;
    s.kernels = set(s.kernels, kernels);
    s.bias = set(s.bias, bias);
    Ok(s)
}

fn import_norm(
    what: &str,
    bn: Option<BatchNorm>,
    w: &Option<BatchNormWeights>,
) -> Result<Option<BatchNorm>, NetError> {
    let (bn, w) = match (bn, w) {
        (None, None) => return Ok(None),
        (Some(bn), Some(w)) => (bn, w),
        _ => {
            return Err(NetError::Config(format!(
                "plain weights {what}: batch norm present in one of network and weights only"
            )))
        }
    };
    let [h] = bn.gamma.dims();
    let device = bn.gamma.device();
    let running = |v: &[f32]| tensor(what, v, [h], &device).map(RunningState::new);
    let mut bn = bn;
    bn.gamma = set(bn.gamma, tensor(what, &w.gamma, [h], &device)?);
    bn.beta = set(bn.beta, tensor(what, &w.beta, [h], &device)?);
    bn.running_mean = running(&w.running_mean)?;
    bn.running_var = running(&w.running_var)?;
    bn.epsilon = w.epsilon as f64;
    Ok(Some(bn))
}

fn import_block(what: &str, b: ResBlock, w: &BlockWeights) -> Result<ResBlock, NetError> {
    Ok(ResBlock {
        bn1: import_norm(what, b.bn1, &w.bn1)?,
        conv1: import_layer(what, b.conv1, &w.conv1)?,
        bn2: import_norm(what, b.bn2, &w.bn2)?,
        conv2: import_layer(what, b.conv2, &w.conv2)?,
    })
}

impl Sagcn {
    /// Every number of the network as plain `f32` ([`SagcnWeights`], with N, R and the
    /// configuration): what `ddc_runtime` evaluates and a checkpoint's `.safetensors` holds
    /// ([`SagcnWeights::save`]). Batch norm exports its running statistics (inference mode).
    pub fn plain_weights(&self) -> Result<SagcnWeights, NetError> {
        let c = self.config();
        let blocks = |stage: &str, v: &[ResBlock]| -> Result<Vec<BlockWeights>, NetError> {
            v.iter()
                .enumerate()
                .map(|(i, b)| block(&format!("{stage}.{i}"), b))
                .collect()
        };
        let dense = match &self.dense {
            Some(d) => Some(DenseWeights {
                bn: norm("dense.bn", &d.bn)?,
                conv: layer("dense.conv", &d.conv)?,
            }),
            None => None,
        };
        let w = SagcnWeights {
            nodes: self.num_nodes(),
            rings: c.rings,
            input: c.input,
            hidden: c.hidden,
            output: c.output,
            dense_skip: c.dense_skip,
            elu_alpha: c.elu_alpha as f32,
            input_layer: layer("input", &self.input)?,
            before: blocks("before", &self.before)?,
            dense,
            after: blocks("after", &self.after)?,
            output_layer: layer("output", &self.output)?,
        };
        w.validate()?;
        Ok(w)
    }

    /// Replaces the network's numbers by `weights` (the inverse of [`Self::plain_weights`]).
    /// The network must have the same structure: node count, feature sizes, blocks, dense
    /// block and batch norm; the graph stays the network's own.
    pub fn load_plain_weights(self, weights: &SagcnWeights) -> Result<Self, NetError> {
        weights.validate()?;
        let c = self.config().clone();
        let (n, blocks) = (self.num_nodes(), (self.before.len(), self.after.len()));
        let same = weights.nodes == n
            && (weights.input, weights.hidden, weights.output) == (c.input, c.hidden, c.output)
            && (weights.before.len(), weights.after.len()) == blocks
            && weights.dense.is_some() == self.dense.is_some()
            && weights.dense_skip == c.dense_skip
            && weights.elu_alpha == c.elu_alpha as f32;
        if !same {
            return Err(NetError::Config(format!(
                "plain weights of another network: N = {}, {} → {} → {}, blocks {} + {}, dense {}, \
                 the network has N = {n}, {} → {} → {}, blocks {} + {}, dense {}",
                weights.nodes,
                weights.input,
                weights.hidden,
                weights.output,
                weights.before.len(),
                weights.after.len(),
                weights.dense.is_some(),
                c.input,
                c.hidden,
                c.output,
                blocks.0,
                blocks.1,
                self.dense.is_some()
            )));
        }
        let blocks = |stage: &str, v: Vec<ResBlock>, w: &[BlockWeights]| {
            v.into_iter()
                .zip(w)
                .enumerate()
                .map(|(i, (b, w))| import_block(&format!("{stage}.{i}"), b, w))
                .collect::<Result<Vec<_>, NetError>>()
        };
        let dense = match (self.dense, &weights.dense) {
            (Some(d), Some(w)) => Some(DenseBlock {
                bn: import_norm("dense.bn", d.bn, &w.bn)?,
                conv: import_layer("dense.conv", d.conv, &w.conv)?,
            }),
            _ => None,
        };
        Ok(Sagcn {
            input: import_layer("input", self.input, &weights.input_layer)?,
            before: blocks("before", self.before, &weights.before)?,
            dense,
            after: blocks("after", self.after, &weights.after)?,
            output: import_layer("output", self.output, &weights.output_layer)?,
            config: c,
        })
    }
}
