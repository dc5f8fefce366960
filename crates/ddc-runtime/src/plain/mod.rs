//! [`PlainSagcn`]: a SAGCN (see `ddc_learn::nets`) evaluated on plain slices for one sample
//! or a batch of samples, with f32 or bf16 weights and f32 accumulation, and no allocation per
//! call.
//!
//! Each SAGC layer is two passes over the nodes: h_l = K_lᵀ ELU(BN(x_l)) (the pre-activation is
//! fused into the product, batch norm folded into a scale and shift), then
//! y_k = b_k + Σ_l a_kl h_l written (or, for the second convolution of a residual block, added)
//! straight into the residual stream. At paper scale DeltaNet reads ~22 M kernel weights per
//! frame, so the per-node product is memory bound; bf16 halves the bytes, and a batch of B
//! frames ([`PlainSagcn::run_batch`], activations node-major `[N, B, H]`) reads them once for
//! all B. With AVX-512 the 16-wide layers run register-blocked kernels (`avx512`), and each
//! neighbour sum also computes the next layer's product of its rows while they are in
//! registers, so the activations cross memory once per layer instead of twice.

#[cfg(target_arch = "x86_64")]
mod amx;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod isa;
pub(crate) mod simd;

use std::sync::Arc;

use burn::nn::BatchNorm;
use burn::tensor::Tensor;
use ddc_learn::nets::{ResBlock, Sagcn};
use ddc_learn::sagc::{Sagc, SagcTopology};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{check, Result, RuntimeError};
use isa::Isa;
use simd::{Bf16, PreAct};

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

/// Below this many multiply-adds a pass runs on the calling thread: splitting costs more.
const PAR_WORK: usize = 1 << 16;

fn values<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>> {
    t.into_data()
        .try_into_vec::<f32>()
        .map_err(|e| RuntimeError::Config(format!("weights are not f32: {e:?}")))
}

enum Kernels {
    F32(Vec<f32>),
    Bf16(Vec<Bf16>),
}

/// One exported SAGC layer with the pre-activation of its input.
struct Layer {
    fin: usize,
    fout: usize,
    kernels: Kernels,
    bias: Vec<f32>,
    topology: Arc<SagcTopology>,
    pre: Option<PreAct>,
    /// The kernels in AMX pair layout `[N, 8, 16, 2]` (bf16 bits), for 16 → 16 sparse layers
    /// at [`Precision::Bf16Amx`].
    tiles: Option<Vec<u16>>,
}

fn fold_norm(bn: &Option<BatchNorm>) -> Result<Option<(Vec<f32>, Vec<f32>)>> {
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
    Ok(Some((scale, shift)))
}

impl Layer {
    fn export(s: &Sagc, pre: Option<PreAct>, precision: Precision) -> Result<Self> {
        let (fin, fout) = s.features();
        let w = values(s.kernels.val())?;
        let bits = || -> Vec<u16> {
            w.iter()
                .map(|&v| half::bf16::from_f32(v).to_bits())
                .collect()
        };
        let tiles = match precision {
            #[cfg(target_arch = "x86_64")]
            Precision::Bf16Amx if fin == 16 && fout == 16 && s.topology().graph().is_some() => {
                Some(amx::pack_kernels(&bits()))
            }
            _ => None,
        };
        let kernels = match precision {
            Precision::F32 => Kernels::F32(w),
            Precision::Bf16 | Precision::Bf16Amx => {
                Kernels::Bf16(bits().into_iter().map(Bf16).collect())
            }
        };
        Ok(Self {
            fin,
            fout,
            kernels,
            bias: values(s.bias.val())?,
            topology: s.topology().clone(),
            pre,
            tiles,
        })
    }

    fn nodes(&self) -> usize {
        self.topology.num_nodes()
    }

    fn weight_bytes(&self) -> usize {
        let k = match &self.kernels {
            Kernels::F32(w) => w.len() * 4,
            Kernels::Bf16(w) => w.len() * 2,
        };
        k + self.bias.len() * 4
    }

    /// Whether [`Self::run`] can fuse `next`'s product into this layer's neighbour sum.
    fn fuses(&self, isa: Isa, next: &Layer) -> bool {
        isa::fused(isa)
            && self.fout == 16
            && self.topology.graph().is_some()
            && next.fin == 16
            && next.fout == 16
            && matches!(
                (&self.kernels, &next.kernels),
                (Kernels::F32(_), Kernels::F32(_)) | (Kernels::Bf16(_), Kernels::Bf16(_))
            )
    }

    /// y (=, or += when `add`) SAGC(pre(x)) for `batch` samples, node-major: `x: [N, B, H]`,
    /// `h` scratch ≥ `[N, B, H']`, `y: [N, B, H']`. With `ready`, `h` already holds this
    /// layer's product (a fused pass computed it) and `x` is not read. With `next` and where
    /// [`Self::fuses`] holds, the next layer's product of y goes into `next.1` in the same
    /// pass (y is then only written when `store`) and `true` is returned.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &self,
        isa: Isa,
        batch: usize,
        x: &[f32],
        h: &mut [f32],
        ready: bool,
        y: &mut [f32],
        add: bool,
        store: bool,
        next: Option<(&Layer, &mut [f32])>,
    ) -> bool {
        let (n, fi, fo) = (self.nodes(), self.fin, self.fout);
        let width = fo * batch;
        let h = &mut h[..n * width];
        let pre = self.pre.as_ref();
        if !ready {
            rows(n, width, fi * width, h, |first, chunk| {
                match &self.kernels {
                    Kernels::F32(w) => {
                        isa::product(isa, first, fi, fo, batch, x, &w[..], pre, chunk)
                    }
                    Kernels::Bf16(w) => {
                        isa::product(isa, first, fi, fo, batch, x, &w[..], pre, chunk)
                    }
                }
            });
        }
        if let Some((nl, hn)) = next.filter(|(nl, _)| self.fuses(isa, nl)) {
            let graph = self.topology.graph().expect("fused layers are sparse");
            let h = &*h;
            let hn = &mut hn[..n * width];
            let work = (graph.nnz() / n.max(1) + 16) * width;
            let npre = nl.pre.as_ref();
            rows2(
                n,
                width,
                work,
                &mut y[..n * width],
                hn,
                |first, yc, hc| match &nl.kernels {
                    Kernels::F32(w) => isa::mix_product16(
                        isa,
                        first,
                        batch,
                        &self.topology,
                        &self.bias,
                        h,
                        yc,
                        add,
                        store,
                        &w[..],
                        npre,
                        hc,
                    ),
                    Kernels::Bf16(w) => isa::mix_product16(
                        isa,
                        first,
                        batch,
                        &self.topology,
                        &self.bias,
                        h,
                        yc,
                        add,
                        store,
                        &w[..],
                        npre,
                        hc,
                    ),
                },
            );
            return true;
        }
        match self.topology.graph() {
            Some(graph) => {
                let h = &*h;
                let work = graph.nnz() / n.max(1) * width;
                rows(n, width, work, y, |first, chunk| {
                    isa::mix(
                        isa,
                        first,
                        fo,
                        batch,
                        &self.topology,
                        &self.bias,
                        h,
                        chunk,
                        add,
                    )
                });
            }
            None => {
                // Dense block: Σ_l h_l is the same for every k; sum it into row 0 once.
                let (s, rest) = h.split_at_mut(width);
                for row in rest.chunks_exact(width) {
                    s.iter_mut().zip(row).for_each(|(a, b)| *a += b);
                }
                for (yk, b) in y.chunks_exact_mut(width).zip(self.bias.chunks_exact(fo)) {
                    for (yrow, sb) in yk.chunks_exact_mut(fo).zip(s.chunks_exact(fo)) {
                        for ((o, bv), sv) in yrow.iter_mut().zip(b).zip(sb) {
                            *o = if add { *o + bv + sv } else { bv + sv };
                        }
                    }
                }
            }
        }
        false
    }
}

/// The dense block on the stream `s: [N, B, H]` where the network has one: s ← s + D(s)
/// with the skip, else D(s) (`t` scratch, `ready` as in [`Layer::run`]). Returns whether it
/// ran (the next layer's product is then not ready).
#[allow(clippy::too_many_arguments)]
fn dense_block(
    dense: Option<&Layer>,
    skip: bool,
    isa: Isa,
    batch: usize,
    s: &mut [f32],
    h: &mut [f32],
    ready: bool,
    t: &mut [f32],
) -> bool {
    let Some(d) = dense else { return false };
    d.run(isa, batch, s, h, ready, t, false, true, None);
    if skip {
        s.iter_mut().zip(t.iter()).for_each(|(a, b)| *a += b);
    } else {
        s.copy_from_slice(t);
    }
    true
}

/// Rows per task when a pass of `n` rows of `work` multiply-adds each is worth splitting
/// across rayon's threads (a few chunks per thread balance uneven rows without much
/// scheduling), else `None`.
fn split(n: usize, width: usize, work: usize) -> Option<usize> {
    let threads = rayon::current_num_threads();
    (threads > 1 && n * work >= PAR_WORK && width > 0).then(|| n.div_ceil(threads * 4).max(16))
}

/// Runs `f(first_row, rows)` over `out: [n, width]`, split across rayon's threads when the
/// pass is large enough (`work` multiply-adds per row).
fn rows(
    n: usize,
    width: usize,
    work: usize,
    out: &mut [f32],
    f: impl Fn(usize, &mut [f32]) + Sync,
) {
    match split(n, width, work) {
        None => f(0, out),
        Some(per) => out
            .par_chunks_mut(per * width)
            .enumerate()
            .for_each(|(c, chunk)| f(c * per, chunk)),
    }
}

/// [`rows`] over two outputs of the same row width split at the same rows.
fn rows2(
    n: usize,
    width: usize,
    work: usize,
    a: &mut [f32],
    b: &mut [f32],
    f: impl Fn(usize, &mut [f32], &mut [f32]) + Sync,
) {
    match split(n, width, work) {
        None => f(0, a, b),
        Some(per) => a
            .par_chunks_mut(per * width)
            .zip(b.par_chunks_mut(per * width))
            .enumerate()
            .for_each(|(c, (ca, cb))| f(c * per, ca, cb)),
    }
}

/// A SAGCN exported for inference on slices, one sample ([`Self::run`]) or a batch of up to
/// [`Self::batch_capacity`] samples ([`Self::run_batch`]).
pub struct PlainSagcn {
    isa: Isa,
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
    stream: Vec<f32>,
    t: Vec<f32>,
    h: Vec<f32>,
    /// The next layer's product when a pass computes it with the neighbour sum.
    h2: Vec<f32>,
    out: Vec<f32>,
    /// The AMX path, where the precision asks for it and the machine has it.
    #[cfg(target_arch = "x86_64")]
    amx: Option<AmxState>,
}

/// The blocks' shared tile graph and the two pair-layout product buffers
/// (`amx::pair_buffer_len`) of [`PlainSagcn::run_batch`] on AMX.
#[cfg(target_arch = "x86_64")]
struct AmxState {
    tiles: amx::TileGraph,
    hv: Vec<u16>,
    hv2: Vec<u16>,
}

#[cfg(target_arch = "x86_64")]
impl AmxState {
    /// The tile path for the residual blocks' `layers` when every one has pair-layout kernels
    /// over one shared graph, the machine has AMX, the hidden width is 16 and the node order is
    /// local enough ([`amx::MAX_WINDOWS`]).
    fn new<'a>(mut layers: impl Iterator<Item = &'a Layer>, hidden: usize) -> Option<Self> {
        let first = layers.next()?;
        let topology = &first.topology;
        let shared = first.tiles.is_some()
            && layers.all(|l| l.tiles.is_some() && Arc::ptr_eq(&l.topology, topology));
        if hidden != 16 || !shared || !amx::available() {
            return None;
        }
        let tiles = amx::TileGraph::new(topology.graph()?);
        if tiles.mean_windows() > amx::MAX_WINDOWS {
            return None;
        }
        let len = amx::pair_buffer_len(tiles.pairs(), 1);
        Some(Self {
            tiles,
            hv: vec![0; len],
            hv2: vec![0; len],
        })
    }
}

impl PlainSagcn {
    /// Exports the weights of `net` (batch norm folded with its running statistics) at the
    /// given precision and allocates every buffer.
    pub fn from_module(net: &Sagcn, precision: Precision) -> Result<Self> {
        let c = net.config();
        let alpha = c.elu_alpha as f32;
        let pre = |bn: &Option<BatchNorm>| -> Result<Option<PreAct>> {
            Ok(Some(PreAct {
                norm: fold_norm(bn)?,
                alpha,
            }))
        };
        let block = |b: &ResBlock| -> Result<[Layer; 2]> {
            Ok([
                Layer::export(&b.conv1, pre(&b.bn1)?, precision)?,
                Layer::export(&b.conv2, pre(&b.bn2)?, precision)?,
            ])
        };
        let dense = match &net.dense {
            Some(d) => Some(Layer::export(&d.conv, pre(&d.bn)?, precision)?),
            None => None,
        };
        let nodes = net.num_nodes();
        let wide = c.hidden.max(c.output);
        let before: Vec<[Layer; 2]> = net.before.iter().map(block).collect::<Result<_>>()?;
        let after: Vec<[Layer; 2]> = net.after.iter().map(block).collect::<Result<_>>()?;
        #[cfg(target_arch = "x86_64")]
        let amx = (precision == Precision::Bf16Amx)
            .then(|| AmxState::new(before.iter().chain(&after).flatten(), c.hidden))
            .flatten();
        Ok(Self {
            isa: Isa::detect(),
            nodes,
            capacity: 1,
            input: c.input,
            hidden: c.hidden,
            output: c.output,
            dense_skip: c.dense_skip,
            first: Layer::export(&net.input, None, precision)?,
            before,
            dense,
            after,
            last: Layer::export(&net.output, pre(&None)?, precision)?,
            stream: vec![0.0; nodes * c.hidden],
            t: vec![0.0; nodes * c.hidden],
            h: vec![0.0; nodes * wide],
            h2: vec![0.0; nodes * wide],
            out: vec![0.0; nodes * c.output],
            #[cfg(target_arch = "x86_64")]
            amx,
        })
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
        #[cfg(target_arch = "x86_64")]
        if let Some(a) = &mut self.amx {
            let len = amx::pair_buffer_len(a.tiles.pairs(), c);
            a.hv.resize(len, 0);
            a.hv2.resize(len, 0);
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

    /// The instruction set the loops run with (`"avx512"`, `"avx2"` or `"baseline"`).
    pub fn isa(&self) -> &'static str {
        #[cfg(target_arch = "x86_64")]
        if self.amx.is_some() {
            return "avx512+amx";
        }
        self.isa.name()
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
        &self.out[..self.nodes * self.output]
    }

    /// Runs the network on `input: [N, H_input]`; returns `[N, H_output]`, valid until the
    /// next call. Allocates nothing.
    pub fn run(&mut self, input: &[f32]) -> Result<&[f32]> {
        self.run_batch(input, 1)
    }

    /// Runs the network on `batch` samples at once, node-major: `input: [N, B, H_input]`
    /// (node l's rows of all samples are adjacent); returns `[N, B, H_output]`, valid until
    /// the next call. Each weight is read once for the batch. Allocates nothing.
    pub fn run_batch(&mut self, input: &[f32], batch: usize) -> Result<&[f32]> {
        if batch == 0 || batch > self.capacity {
            return Err(RuntimeError::Shape {
                what: "SAGCN batch (1 ..= capacity)",
                expected: self.capacity,
                got: batch,
            });
        }
        let nb = self.nodes * batch;
        check("SAGCN input N·B·H_input", nb * self.input, input.len())?;
        #[cfg(target_arch = "x86_64")]
        if self.amx.is_some() {
            self.run_tiles(input, batch);
            return Ok(&self.out[..nb * self.output]);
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
        Ok(&self.out[..nb * self.output])
    }

    /// [`Self::run_batch`] with the 16 → 16 sparse layers on AMX tiles: the input, dense and
    /// output layers on the vector units, each block's neighbour sums fused with the next
    /// layer's product in pair layout.
    #[cfg(target_arch = "x86_64")]
    fn run_tiles(&mut self, input: &[f32], batch: usize) {
        let (n, b, isa) = (self.nodes, batch, self.isa);
        let nb = n * b;
        let a = self.amx.as_mut().expect("tile path");
        let s = &mut self.stream[..nb * self.hidden];
        let t = &mut self.t[..nb * self.hidden];
        let out = &mut self.out[..nb * self.output];
        let h = &mut self.h[..];
        let tiles = &a.tiles;
        let (pairs, half) = (tiles.pairs(), n.div_ceil(2));
        let full = amx::pair_buffer_len(pairs, b);
        // Windows may read pairs past the last node: keep them zero (a stale NaN times a zero
        // weight would still be NaN).
        for g in (0..b).step_by(4) {
            let pad = amx::pair_at(pairs, half, g)..amx::pair_at(pairs, pairs, g);
            a.hv[pad.clone()].fill(0);
            a.hv2[pad].fill(0);
        }
        let (hv, hv2) = (&mut a.hv[..full], &mut a.hv2[..full]);
        self.first
            .run(isa, b, input, h, false, s, false, true, None);
        let after_dense = self.after.first().map_or(&self.last, |[c1, _]| c1);
        let after_before = self.dense.as_ref().unwrap_or(after_dense);
        let mut ready = false;
        for (stage, list, then) in [
            (0, &self.before, after_before),
            (1, &self.after, &self.last),
        ] {
            for (i, [c1, c2]) in list.iter().enumerate() {
                let (k1, k2) = (c1.tiles.as_deref(), c2.tiles.as_deref());
                let (k1, k2) = (k1.expect("tile kernels"), k2.expect("tile kernels"));
                // SAFETY (all calls): `AmxState::new` checked `amx::available`.
                unsafe {
                    if !ready {
                        amx::product(tiles, b, s, k1, c1.pre.as_ref(), hv);
                    }
                    let next = amx::NextTiles {
                        kernels: k2,
                        pre: c2.pre.as_ref(),
                        hv: &mut *hv2,
                    };
                    amx::mix(tiles, b, &c1.bias, hv, t, false, false, Some(next));
                    let then = list.get(i + 1).map_or(then, |[n1, _]| n1);
                    let next = then.tiles.as_deref().map(|k| amx::NextTiles {
                        kernels: k,
                        pre: then.pre.as_ref(),
                        hv: &mut *hv,
                    });
                    ready = next.is_some();
                    amx::mix(tiles, b, &c2.bias, hv2, s, true, true, next);
                }
            }
            if stage == 0
                && dense_block(self.dense.as_ref(), self.dense_skip, isa, b, s, h, false, t)
            {
                ready = false;
            }
        }
        self.last.run(isa, b, s, h, false, out, false, true, None);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;
    use ddc_learn::nets::SagcnConfig;
    use ddc_learn::sagc::mesh::grid_adjacency;

    /// The fused AVX-512 passes (where the machine has them) equal the portable loops, for a
    /// batch and for single samples, at both precisions.
    #[test]
    fn fused_kernels_equal_the_portable_loops() {
        let device = Device::flex();
        let net =
            Sagcn::from_adjacency(&SagcnConfig::deltanet(2), &grid_adjacency(14, 11), &device)
                .expect("net");
        let (n, hi) = (net.num_nodes(), net.config().input);
        let batch = 11;
        let x: Vec<f32> = (0..n * batch * hi)
            .map(|i| ((i * 37) % 101) as f32 / 25.0 - 2.0)
            .collect();
        for precision in [Precision::F32, Precision::Bf16] {
            let mut outs = Vec::new();
            for isa in [Isa::Base, Isa::detect()] {
                let mut p = PlainSagcn::from_module(&net, precision)
                    .expect("plain")
                    .with_batch_capacity(batch);
                p.isa = isa;
                let batched = p.run_batch(&x, batch).expect("batch").to_vec();
                let single = p.run(&x[..n * hi]).expect("run").to_vec();
                outs.push((batched, single));
            }
            let scale = outs[0].0.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
            for (a, b) in outs[0]
                .0
                .iter()
                .zip(&outs[1].0)
                .chain(outs[0].1.iter().zip(&outs[1].1))
            {
                assert!(
                    (a - b).abs() <= 1e-5 * scale,
                    "{precision:?}: {a} vs {b} (scale {scale})"
                );
            }
        }
    }
}
