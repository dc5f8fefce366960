//! Plain-`f32` SAGCN inference: no autodiff, no tensors, no allocation per call.
//!
//! Weights are exported once from a trained [`Sagcn`]; batch norm is folded into a per-feature
//! scale and shift (its inference form with the running statistics). All activations live in
//! buffers sized at construction, so [`SagcnInference::run`] is a fixed sequence of
//! [`kernel::forward_into`] calls and element-wise passes — the real-time geometry runtime.

use std::sync::Arc;

use burn::nn::BatchNorm;
use burn::tensor::Tensor;

use super::{NetError, ResBlock, Sagcn};
use crate::sagc::kernel::{self, SagcDims};
use crate::sagc::{Sagc, SagcTopology};

fn values<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>, NetError> {
    t.into_data()
        .try_into_vec::<f32>()
        .map_err(|e| NetError::Config(format!("weights are not f32: {e:?}")))
}

/// One SAGC layer's exported weights.
struct Layer {
    topology: Arc<SagcTopology>,
    fin: usize,
    fout: usize,
    kernels: Vec<f32>,
    bias: Vec<f32>,
}

impl Layer {
    fn export(s: &Sagc) -> Result<Self, NetError> {
        let (fin, fout) = s.features();
        Ok(Self {
            topology: s.topology().clone(),
            fin,
            fout,
            kernels: values(s.kernels.val())?,
            bias: values(s.bias.val())?,
        })
    }

    fn run(&self, batch: usize, x: &[f32], h: &mut [f32], y: &mut [f32]) -> Result<(), NetError> {
        let d = SagcDims {
            batch,
            nodes: self.topology.num_nodes(),
            fin: self.fin,
            fout: self.fout,
        };
        let len = batch * d.nodes * self.fout;
        kernel::forward_into(
            &self.topology,
            &d,
            x,
            &self.kernels,
            &self.bias,
            &mut h[..len],
            &mut y[..len],
        )?;
        Ok(())
    }
}

/// Batch norm at inference, folded: y = x·scale + shift per feature.
struct Norm {
    scale: Vec<f32>,
    shift: Vec<f32>,
}

impl Norm {
    fn export(bn: &Option<BatchNorm>) -> Result<Option<Self>, NetError> {
        let Some(bn) = bn else { return Ok(None) };
        let gamma = values(bn.gamma.val())?;
        let beta = values(bn.beta.val())?;
        let mean = values(bn.running_mean.value())?;
        let var = values(bn.running_var.value())?;
        let eps = bn.epsilon as f32;
        let scale: Vec<f32> = gamma
            .iter()
            .zip(&var)
            .map(|(g, v)| g / (v + eps).sqrt())
            .collect();
        let shift = beta
            .iter()
            .zip(&mean)
            .zip(&scale)
            .map(|((b, m), s)| b - m * s)
            .collect();
        Ok(Some(Self { scale, shift }))
    }
}

struct Block {
    bn1: Option<Norm>,
    conv1: Layer,
    bn2: Option<Norm>,
    conv2: Layer,
}

impl Block {
    fn export(b: &ResBlock) -> Result<Self, NetError> {
        Ok(Self {
            bn1: Norm::export(&b.bn1)?,
            conv1: Layer::export(&b.conv1)?,
            bn2: Norm::export(&b.bn2)?,
            conv2: Layer::export(&b.conv2)?,
        })
    }
}

/// dst = ELU(norm(src)), features innermost.
fn act_norm(src: &[f32], dst: &mut [f32], norm: Option<&Norm>, alpha: f32, features: usize) {
    for (row_in, row_out) in src.chunks(features).zip(dst.chunks_mut(features)) {
        for (f, (x, y)) in row_in.iter().zip(row_out.iter_mut()).enumerate() {
            let v = match norm {
                Some(n) => x * n.scale[f] + n.shift[f],
                None => *x,
            };
            *y = if v > 0.0 { v } else { alpha * v.exp_m1() };
        }
    }
}

/// A SAGCN exported to plain `f32` with preallocated activations for a fixed batch size.
pub struct SagcnInference {
    batch: usize,
    nodes: usize,
    input: usize,
    hidden: usize,
    alpha: f32,
    dense_skip: bool,
    first: Layer,
    before: Vec<Block>,
    dense: Option<(Option<Norm>, Layer)>,
    after: Vec<Block>,
    last: Layer,
    stream: Vec<f32>,
    t1: Vec<f32>,
    t2: Vec<f32>,
    scratch: Vec<f32>,
    out: Vec<f32>,
}

impl SagcnInference {
    /// Exports the weights of `net` (its running batch-norm statistics included) and allocates
    /// every buffer for inputs of `batch` samples.
    pub fn from_module(net: &Sagcn, batch: usize) -> Result<Self, NetError> {
        let c = net.config();
        let nodes = net.num_nodes();
        let wide = c.hidden.max(c.output);
        let dense = match &net.dense {
            Some(d) => Some((Norm::export(&d.bn)?, Layer::export(&d.conv)?)),
            None => None,
        };
        Ok(Self {
            batch,
            nodes,
            input: c.input,
            hidden: c.hidden,
            alpha: c.elu_alpha as f32,
            dense_skip: c.dense_skip,
            first: Layer::export(&net.input)?,
            before: net
                .before
                .iter()
                .map(Block::export)
                .collect::<Result<_, _>>()?,
            dense,
            after: net
                .after
                .iter()
                .map(Block::export)
                .collect::<Result<_, _>>()?,
            last: Layer::export(&net.output)?,
            stream: vec![0.0; batch * nodes * c.hidden],
            t1: vec![0.0; batch * nodes * c.hidden],
            t2: vec![0.0; batch * nodes * c.hidden],
            scratch: vec![0.0; batch * nodes * wide],
            out: vec![0.0; batch * nodes * c.output],
        })
    }

    /// Runs the network on `input: [B, N, H_input]`; returns `[B, N, H_output]`, valid until the
    /// next call.
    pub fn run(&mut self, input: &[f32]) -> Result<&[f32], NetError> {
        let expected = self.batch * self.nodes * self.input;
        if input.len() != expected {
            return Err(NetError::Config(format!(
                "input has {} values, expected B·N·H = {expected}",
                input.len()
            )));
        }
        let (b, h, a) = (self.batch, self.hidden, self.alpha);
        self.first
            .run(b, input, &mut self.scratch, &mut self.stream)?;
        for blk in &self.before {
            residual(
                blk,
                b,
                h,
                a,
                &mut self.stream,
                &mut self.t1,
                &mut self.t2,
                &mut self.scratch,
            )?;
        }
        if let Some((bn, conv)) = &self.dense {
            act_norm(&self.stream, &mut self.t1, bn.as_ref(), a, h);
            conv.run(b, &self.t1, &mut self.scratch, &mut self.t2)?;
            if self.dense_skip {
                self.stream
                    .iter_mut()
                    .zip(&self.t2)
                    .for_each(|(s, t)| *s += t);
            } else {
                self.stream.copy_from_slice(&self.t2);
            }
        }
        for blk in &self.after {
            residual(
                blk,
                b,
                h,
                a,
                &mut self.stream,
                &mut self.t1,
                &mut self.t2,
                &mut self.scratch,
            )?;
        }
        act_norm(&self.stream, &mut self.t1, None, a, h);
        self.last
            .run(b, &self.t1, &mut self.scratch, &mut self.out)?;
        Ok(&self.out)
    }
}

/// stream += conv2(ELU(bn2(conv1(ELU(bn1(stream)))))).
#[allow(clippy::too_many_arguments)]
fn residual(
    blk: &Block,
    b: usize,
    h: usize,
    a: f32,
    stream: &mut [f32],
    t1: &mut [f32],
    t2: &mut [f32],
    scratch: &mut [f32],
) -> Result<(), NetError> {
    act_norm(stream, t1, blk.bn1.as_ref(), a, h);
    blk.conv1.run(b, t1, scratch, t2)?;
    act_norm(t2, t1, blk.bn2.as_ref(), a, h);
    blk.conv2.run(b, t1, scratch, t2)?;
    stream.iter_mut().zip(t2.iter()).for_each(|(s, t)| *s += t);
    Ok(())
}
