//! [`PlainSagcn`]: a SAGCN ([`SagcnWeights`]) evaluated for inference on plain slices, for one
//! sample or a batch of samples, with f32 or bf16 weights and f32 accumulation, and no allocation per
//! call.
//!
//! Each SAGC layer is two passes over the nodes: h_l = K_lᵀ ELU(BN(x_l)) (the pre-activation is
//! fused into the product, batch norm folded into a scale and shift), then
//! y_k = b_k + Σ_l a_kl h_l written (or, for the second convolution of a residual block, added)
//! straight into the residual stream. At paper scale DeltaNet reads ~22 M kernel weights per
//! frame, so the per-node product is memory bound; bf16 halves the bytes, and a batch of B
//! frames ([`PlainSagcn::run_batch`], activations node-major `[N, B, H]`) reads them once for
//! all B. With AVX2 or AVX-512 the 16-wide layers run register-blocked kernels (`avx2`,
//! `avx512`), and each neighbour sum also computes the next layer's product of its rows while
//! they are in registers, so the activations cross memory once per layer instead of twice.
//!
//! Batch norm runs in its inference form (running statistics, [`BatchNormWeights::fold`]), and
//! ELU with a branch-free polynomial e^x (relative error ~2e-7). The instruction set is an
//! [`Isa`]: the best this CPU has by default, a lower one with [`PlainSagcn::with_isa`].
//!
//! [`BatchNormWeights::fold`]: crate::BatchNormWeights::fold

mod aligned;
#[cfg(target_arch = "x86_64")]
mod amx;
#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod dispatch;
mod layer;
#[cfg(target_arch = "x86_64")]
mod narrow;
pub(crate) mod simd;
#[cfg(target_arch = "x86_64")]
mod tiles;

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::mesh::ring_graph;
use crate::{
    BatchNormWeights, BlockWeights, Isa, IsaLevel, LayerWeights, SagcError, SagcTopology,
    SagcnWeights,
};
use aligned::Aligned;
use layer::{dense_block, Layer};
use simd::PreAct;
#[cfg(target_arch = "x86_64")]
use tiles::AmxState;

/// Storage precision of the kernel weights (biases, batch norm and all arithmetic stay f32).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Precision {
    /// 4 bytes per weight, bit-identical weights.
    #[default]
    F32,
    /// 2 bytes per weight (bfloat16, round to nearest even), widened to f32 on load.
    Bf16,
    /// bf16 weights *and* activations of the 16 → 16 sparse layers, multiplied on Intel AMX
    /// tiles with f32 accumulation (see `amx`); the other layers as [`Precision::Bf16`]. Where
    /// the CPU or OS has no AMX this is [`Precision::Bf16`]. Made for batches (tiles hold four
    /// samples per load): one frame at a time, [`Precision::Bf16`] is faster (measured at
    /// paper scale, one thread: DeltaNet 13.1 ms against 15.0 ms).
    Bf16Amx,
}

/// A SAGCN exported for inference on slices, one sample ([`Self::run`]) or a batch of up to
/// [`Self::batch_capacity`] samples ([`Self::run_batch`]).
pub struct PlainSagcn {
    isa: Isa,
    precision: Precision,
    nodes: usize,
    capacity: usize,
    input: usize,
    hidden: usize,
    output: usize,
    dense_skip: bool,
    first: Layer,
    before: Vec<[Layer; 2]>,
    dense: Option<Layer>,
    after: Vec<[Layer; 2]>,
    last: Layer,
    stream: Aligned<f32>,
    t: Aligned<f32>,
    h: Aligned<f32>,
    /// The next layer's product when a pass computes it with the neighbour sum.
    h2: Aligned<f32>,
    /// The output layer's rows in the network's node order.
    out: Aligned<f32>,
    /// New node id → the caller's ([`crate::order::locality_order`]); `None` when the two
    /// orders are the same.
    order: Option<Vec<u32>>,
    /// The input rows in the network's node order.
    input_rows: Aligned<f32>,
    /// The output rows in the caller's node order.
    output_rows: Aligned<f32>,
    /// The AMX path, where the precision asks for it and the machine has it.
    #[cfg(target_arch = "x86_64")]
    amx: Option<AmxState>,
}

impl PlainSagcn {
    /// The network `weights` over the sparse R-ring neighbourhoods `rings` (shared by every
    /// sparse layer; the dense block's operator is made here), kernels stored at `precision`,
    /// every buffer allocated for one sample, the best instruction set of this machine.
    ///
    /// Errors: weights inconsistent in themselves ([`SagcnWeights::validate`]), a dense `rings`,
    /// or a node count other than the graph's.
    pub fn new(
        weights: &SagcnWeights,
        rings: Arc<SagcTopology>,
        precision: Precision,
    ) -> Result<Self, SagcError> {
        weights
            .validate()
            .map_err(|e| SagcError::Weights(e.to_string()))?;
        if rings.is_dense() {
            return Err(SagcError::Shape {
                what: "SAGCN neighbourhoods",
                expected: "sparse R-ring topology".into(),
                got: "the dense block".into(),
            });
        }
        let nodes = weights.nodes;
        if rings.num_nodes() != nodes {
            return Err(SagcError::Shape {
                what: "graph nodes N of the SAGCN weights",
                expected: format!("{} (the graph's)", rings.num_nodes()),
                got: format!("{nodes}"),
            });
        }
        // The kernels run in an order with locality; `run_batch` permutes the rows in and out.
        let graph = rings.graph().expect("sparse, checked above");
        let order = crate::order::locality_order(graph);
        let identity = order.iter().enumerate().all(|(k, &o)| o as usize == k);
        let (rings, weights, order) = if identity {
            (rings, std::borrow::Cow::Borrowed(weights), None)
        } else {
            let permuted = graph
                .permuted(&order)
                .ok_or_else(|| SagcError::Csr("the locality order is not a permutation".into()))?;
            let topology = Arc::new(SagcTopology::sparse(permuted)?);
            let w = std::borrow::Cow::Owned(weights.permuted(&order));
            (topology, w, Some(order))
        };
        let weights = &*weights;
        let alpha = weights.elu_alpha;
        let pre = |bn: &Option<BatchNormWeights>| {
            Some(PreAct {
                norm: bn.as_ref().map(BatchNormWeights::fold),
                alpha,
            })
        };
        let layer = |w: &LayerWeights, topo: &Arc<SagcTopology>, pre: Option<PreAct>| {
            Layer::new(w, topo.clone(), pre, precision)
        };
        let block = |b: &BlockWeights| -> [Layer; 2] {
            [
                layer(&b.conv1, &rings, pre(&b.bn1)),
                layer(&b.conv2, &rings, pre(&b.bn2)),
            ]
        };
        let dense_topology = Arc::new(SagcTopology::dense(nodes));
        let dense = weights
            .dense
            .as_ref()
            .map(|d| layer(&d.conv, &dense_topology, pre(&d.bn)));
        let (hidden, output) = (weights.hidden, weights.output);
        let wide = hidden.max(output);
        let mut isa = Isa::detect();
        if precision == Precision::Bf16Amx {
            isa = Isa::new(IsaLevel::Amx).unwrap_or(isa);
        }
        let mut net = Self {
            isa,
            precision,
            nodes,
            capacity: 1,
            input: weights.input,
            hidden,
            output,
            dense_skip: weights.dense_skip,
            first: layer(&weights.input_layer, &rings, None),
            before: weights.before.iter().map(block).collect(),
            dense,
            after: weights.after.iter().map(block).collect(),
            last: layer(&weights.output_layer, &rings, pre(&None)),
            stream: Aligned::filled(nodes * hidden, 0.0),
            t: Aligned::filled(nodes * hidden, 0.0),
            h: Aligned::filled(nodes * wide, 0.0),
            h2: Aligned::filled(nodes * wide, 0.0),
            out: Aligned::filled(nodes * output, 0.0),
            input_rows: Aligned::filled(
                if order.is_some() {
                    nodes * weights.input
                } else {
                    0
                },
                0.0,
            ),
            output_rows: Aligned::filled(if order.is_some() { nodes * output } else { 0 }, 0.0),
            order,
            #[cfg(target_arch = "x86_64")]
            amx: None,
        };
        net.lay_out_kernels();
        net.build_tiles();
        Ok(net)
    }

    /// [`Self::new`] over the `weights.rings`-ring graph of `adjacency` (one neighbour list
    /// per node, [`ring_graph`]): how the networks are rebuilt for a character.
    pub fn from_adjacency(
        weights: &SagcnWeights,
        adjacency: &[Vec<u32>],
        precision: Precision,
    ) -> Result<Self, SagcError> {
        let rings = SagcTopology::sparse(ring_graph(adjacency, weights.rings)?)?;
        Self::new(weights, Arc::new(rings), precision)
    }

    /// Runs with the instruction set `isa` from now on (tests force a lower level than the
    /// default; AMX tiles run only at [`IsaLevel::Amx`] and [`Precision::Bf16Amx`]).
    pub fn with_isa(mut self, isa: Isa) -> Self {
        self.isa = isa;
        self.lay_out_kernels();
        self.build_tiles();
        self
    }

    /// Every layer's kernels in the order the instruction set's kernels read.
    fn lay_out_kernels(&mut self) {
        let isa = self.isa;
        let blocks = self
            .before
            .iter_mut()
            .chain(self.after.iter_mut())
            .flatten();
        for l in blocks
            .chain(self.dense.as_mut())
            .chain([&mut self.first, &mut self.last])
        {
            l.lay_out_for(isa);
        }
    }

    /// The AMX state where the instruction set and precision ask for it.
    fn build_tiles(&mut self) {
        #[cfg(target_arch = "x86_64")]
        {
            let layers = self.before.iter().chain(&self.after).flatten();
            self.amx = (self.precision == Precision::Bf16Amx)
                .then(|| AmxState::new(self.isa, layers, self.hidden, self.capacity))
                .flatten();
        }
    }

    /// Number of graph nodes N.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// Allocates the buffers for batches of up to `capacity` samples (at least 1).
    pub fn with_batch_capacity(mut self, capacity: usize) -> Self {
        let capacity = capacity.max(1);
        let (n, c) = (self.nodes, capacity);
        let wide = self.hidden.max(self.output);
        self.stream.resize(n * c * self.hidden, 0.0);
        self.t.resize(n * c * self.hidden, 0.0);
        self.h.resize(n * c * wide, 0.0);
        self.h2.resize(n * c * wide, 0.0);
        self.out.resize(n * c * self.output, 0.0);
        if self.order.is_some() {
            self.input_rows.resize(n * c * self.input, 0.0);
            self.output_rows.resize(n * c * self.output, 0.0);
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(a) = &mut self.amx {
            a.reserve(c);
        }
        self.capacity = capacity;
        self
    }

    /// The largest batch [`Self::run_batch`] accepts.
    pub fn batch_capacity(&self) -> usize {
        self.capacity
    }

    /// (H_input, H_output).
    pub fn features(&self) -> (usize, usize) {
        (self.input, self.output)
    }

    /// Bytes of kernels and biases read per call.
    pub fn weight_bytes(&self) -> usize {
        let blocks = self.before.iter().chain(&self.after);
        let b: usize = blocks.flatten().map(Layer::weight_bytes).sum();
        b + self.first.weight_bytes()
            + self.last.weight_bytes()
            + self.dense.as_ref().map_or(0, Layer::weight_bytes)
    }

    /// Multiply-adds per sample (each layer's product and neighbour sum; the pre-activations'
    /// arithmetic not counted).
    pub fn multiply_adds(&self) -> usize {
        let blocks = self.before.iter().chain(&self.after);
        let b: usize = blocks.flatten().map(Layer::multiply_adds).sum();
        b + self.first.multiply_adds()
            + self.last.multiply_adds()
            + self.dense.as_ref().map_or(0, Layer::multiply_adds)
    }

    /// The instruction set the loops run with: `"avx512+amx"` where the residual blocks run on
    /// AMX tiles, else `"avx512"`, `"avx2"` or `"portable"` ([`IsaLevel::name`]).
    pub fn isa(&self) -> &'static str {
        #[cfg(target_arch = "x86_64")]
        if self.amx.is_some() {
            return IsaLevel::Amx.name();
        }
        self.isa.at_most(IsaLevel::Avx512).name()
    }

    /// Mean AMX tile products per sample and block of 16 nodes (how local the graph's node
    /// order is), where the tile path runs.
    pub fn tile_windows(&self) -> Option<f64> {
        #[cfg(target_arch = "x86_64")]
        if let Some(a) = &self.amx {
            return Some(a.tiles.mean_windows());
        }
        None
    }

    /// The output of the last [`Self::run`], `[N, H_output]` (the first sample's after a
    /// batch: [`Self::run_batch`] returns all of them).
    pub fn output(&self) -> &[f32] {
        match self.order {
            Some(_) => &self.output_rows[..self.nodes * self.output],
            None => &self.out[..self.nodes * self.output],
        }
    }

    /// Runs the network on `input: [N, H_input]`; returns `[N, H_output]`, valid until the
    /// next call. Allocates nothing.
    pub fn run(&mut self, input: &[f32]) -> Result<&[f32], SagcError> {
        self.run_batch(input, 1)
    }

    /// Runs the network on `batch` samples at once, node-major: `input: [N, B, H_input]`
    /// (node l's rows of all samples are adjacent); returns `[N, B, H_output]`, valid until
    /// the next call. Each weight is read once for the batch. Allocates nothing.
    pub fn run_batch(&mut self, input: &[f32], batch: usize) -> Result<&[f32], SagcError> {
        if batch == 0 || batch > self.capacity {
            return Err(SagcError::Shape {
                what: "SAGCN batch",
                expected: format!("1 ..= {} (the batch capacity)", self.capacity),
                got: format!("{batch}"),
            });
        }
        let nb = self.nodes * batch;
        if input.len() != nb * self.input {
            return Err(SagcError::Shape {
                what: "SAGCN input [N, B, H_input]",
                expected: format!("{} values", nb * self.input),
                got: format!("{}", input.len()),
            });
        }
        // Rows into the network's node order, the network, and rows back.
        let mut rows = std::mem::take(&mut self.input_rows);
        let input = match &self.order {
            Some(order) => {
                gather_rows(input, order, batch * self.input, &mut rows);
                &rows[..nb * self.input]
            }
            None => input,
        };
        self.run_ordered(input, batch);
        self.input_rows = rows;
        Ok(match &self.order {
            Some(order) => {
                let width = batch * self.output;
                let out = &mut self.output_rows[..nb * self.output];
                for (k, &old) in order.iter().enumerate() {
                    let old = old as usize;
                    out[old * width..(old + 1) * width]
                        .copy_from_slice(&self.out[k * width..(k + 1) * width]);
                }
                out
            }
            None => &self.out[..nb * self.output],
        })
    }

    /// [`Self::run_batch`] on input rows in the network's node order, into `self.out`.
    fn run_ordered(&mut self, input: &[f32], batch: usize) {
        let nb = self.nodes * batch;
        #[cfg(target_arch = "x86_64")]
        if self.amx.is_some() {
            self.run_tiles(input, batch);
            return;
        }
        let isa = self.isa;
        let s = &mut self.stream[..nb * self.hidden];
        let t = &mut self.t[..nb * self.hidden];
        let out = &mut self.out[..nb * self.output];
        let b = batch;
        // The layers in order; each pass may compute the next one's product as well (`ready`:
        // it is in `h`, the two product buffers swap).
        let (mut h, mut hn) = (&mut self.h[..], &mut self.h2[..]);
        fn blocks(v: &[[Layer; 2]]) -> Option<&Layer> {
            v.first().map(|[c1, _]| c1)
        }
        // The layer that reads the stream after the blocks `rest` (dense block, else the
        // output layer).
        let after_dense = blocks(&self.after).unwrap_or(&self.last);
        let after_before = self.dense.as_ref().unwrap_or(after_dense);
        let mut ready = self.first.run(
            isa,
            b,
            input,
            h,
            false,
            s,
            false,
            true,
            Some((blocks(&self.before).unwrap_or(after_before), &mut *hn)),
        );
        if ready {
            std::mem::swap(&mut h, &mut hn);
        }
        for (stage, list, then) in [
            (0, &self.before, after_before),
            (1, &self.after, &self.last),
        ] {
            for (i, [c1, c2]) in list.iter().enumerate() {
                // conv1's output only feeds conv2's product: not stored when fused.
                ready = c1.run(isa, b, s, h, ready, t, false, false, Some((c2, &mut *hn)));
                if ready {
                    std::mem::swap(&mut h, &mut hn);
                }
                let next = list.get(i + 1).map_or(then, |[n1, _]| n1);
                ready = c2.run(isa, b, t, h, ready, s, true, true, Some((next, &mut *hn)));
                if ready {
                    std::mem::swap(&mut h, &mut hn);
                }
            }
            if stage == 0
                && dense_block(self.dense.as_ref(), self.dense_skip, isa, b, s, h, ready, t)
            {
                ready = false;
            }
        }
        self.last.run(isa, b, s, h, ready, out, false, true, None);
    }
}

/// `rows[k] = x[order[k]]` for rows of `width` values (`x: [N, width]`).
fn gather_rows(x: &[f32], order: &[u32], width: usize, rows: &mut [f32]) {
    for (dst, &old) in rows.chunks_exact_mut(width).zip(order) {
        let old = old as usize;
        dst.copy_from_slice(&x[old * width..(old + 1) * width]);
    }
}
