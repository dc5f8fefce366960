//! One SAGC layer of a [`super::PlainSagcn`] (kernels at the network's precision, the
//! pre-activation of its input, its topology) and the row splitting of its passes across
//! rayon's threads.

use std::sync::Arc;

use rayon::prelude::*;

use super::aligned::Aligned;
#[cfg(target_arch = "x86_64")]
use super::amx;
#[cfg(target_arch = "x86_64")]
use super::avx2;
use super::dispatch;
#[cfg(target_arch = "x86_64")]
use super::narrow;
use super::simd::{Bf16, PreAct};
use super::Precision;
use crate::{Isa, LayerWeights, SagcTopology};

/// Below this many multiply-adds a pass runs on the calling thread: splitting costs more.
const PAR_WORK: usize = 1 << 16;

/// Stored kernels `[N, H, H']`.
pub(super) enum Kernels {
    F32(Aligned<f32>),
    Bf16(Aligned<Bf16>),
    /// bf16 16 → 16 kernels in the AVX2 kernels' pair order ([`Layer::lay_out_for`]).
    #[cfg(target_arch = "x86_64")]
    Bf16Pairs(Aligned<avx2::Bf16Pair>),
}

/// A narrow output layer's kernels `[N, 16, P]`, padded to P = 4 or 8 outputs
/// (`narrow::padded_kernels`), at the layer's precision.
#[cfg(target_arch = "x86_64")]
enum Narrow {
    F32(Aligned<f32>),
    Bf16(Aligned<Bf16>),
}

/// One SAGC layer with the pre-activation of its input.
pub(super) struct Layer {
    pub(super) fin: usize,
    pub(super) fout: usize,
    pub(super) kernels: Kernels,
    pub(super) bias: Vec<f32>,
    pub(super) topology: Arc<SagcTopology>,
    pub(super) pre: Option<PreAct>,
    /// The kernels in AMX pair layout `[N, 8, 16, 2]` (bf16 bits), for 16 → 16 sparse layers
    /// at [`Precision::Bf16Amx`].
    pub(super) tiles: Option<Vec<u16>>,
    /// The kernels padded to 4 or 8 outputs (`narrow`), for one frame through a 16 → H'
    /// (H' ≤ 8) sparse output layer on AVX2 and above.
    #[cfg(target_arch = "x86_64")]
    narrow: Option<Narrow>,
}

impl Layer {
    /// The layer of `w` over `topology` with the pre-activation `pre`, its kernels stored at
    /// `precision` (and packed for the AMX tiles where `precision` asks for them and the layer
    /// is 16 → 16 and sparse).
    pub(super) fn new(
        w: &LayerWeights,
        topology: Arc<SagcTopology>,
        pre: Option<PreAct>,
        precision: Precision,
    ) -> Self {
        let (fin, fout) = (w.fin, w.fout);
        let bits = || -> Vec<u16> {
            w.kernels
                .iter()
                .map(|&v| half::bf16::from_f32(v).to_bits())
                .collect()
        };
        let tiles = match precision {
            #[cfg(target_arch = "x86_64")]
            Precision::Bf16Amx if fin == 16 && fout == 16 && topology.graph().is_some() => {
                Some(amx::pack_kernels(&bits()))
            }
            _ => None,
        };
        let kernels = match precision {
            Precision::F32 => Kernels::F32(Aligned::from_slice(&w.kernels)),
            Precision::Bf16 | Precision::Bf16Amx => {
                let b: Vec<Bf16> = bits().into_iter().map(Bf16).collect();
                Kernels::Bf16(Aligned::from_slice(&b))
            }
        };
        #[cfg(target_arch = "x86_64")]
        let narrow = (fin == 16 && narrow::lanes(fout).is_some() && topology.graph().is_some())
            .then(|| {
                let n = topology.num_nodes();
                match precision {
                    Precision::F32 => Narrow::F32(Aligned::from_slice(&narrow::padded_kernels(
                        &w.kernels, n, fout,
                    ))),
                    Precision::Bf16 | Precision::Bf16Amx => {
                        let b: Vec<Bf16> = bits().into_iter().map(Bf16).collect();
                        Narrow::Bf16(Aligned::from_slice(&narrow::padded_kernels(&b, n, fout)))
                    }
                }
            });
        Self {
            fin,
            fout,
            kernels,
            bias: w.bias.clone(),
            topology,
            pre,
            tiles,
            #[cfg(target_arch = "x86_64")]
            narrow,
        }
    }

    pub(super) fn nodes(&self) -> usize {
        self.topology.num_nodes()
    }

    pub(super) fn weight_bytes(&self) -> usize {
        let k = match &self.kernels {
            Kernels::F32(w) => w.len() * 4,
            Kernels::Bf16(w) => w.len() * 2,
            #[cfg(target_arch = "x86_64")]
            Kernels::Bf16Pairs(w) => w.len() * 2,
        };
        k + self.bias.len() * 4
    }

    /// Multiply-adds per sample: the product (N·H·H') and the neighbour sum (one per
    /// neighbour and output feature; the dense block sums each node once).
    pub(super) fn multiply_adds(&self) -> usize {
        let n = self.nodes();
        let mix = match self.topology.graph() {
            Some(g) => g.nnz() * self.fout,
            None => n * self.fout,
        };
        n * self.fin * self.fout + mix
    }

    /// Whether [`Self::run`] can fuse `next`'s product into this layer's neighbour sum.
    fn fuses(&self, isa: Isa, next: &Layer) -> bool {
        dispatch::fused(isa)
            && self.fout == 16
            && self.topology.graph().is_some()
            && next.fin == 16
            && next.fout == 16
            // Both f32, or both bf16 (in either order of the kernels' rows).
            && matches!(self.kernels, Kernels::F32(_)) == matches!(next.kernels, Kernels::F32(_))
    }

    /// Stores the 16 → 16 bf16 kernels in the order the kernels of `isa` read: pair order
    /// for AVX2 (not AVX-512, whose kernels widen the standard order, nor the portable loops).
    pub(super) fn lay_out_for(&mut self, isa: Isa) {
        #[cfg(target_arch = "x86_64")]
        {
            let pairs = isa.level() == crate::IsaLevel::Avx2 && self.fin == 16 && self.fout == 16;
            match (&self.kernels, pairs) {
                (Kernels::Bf16(k), true) => {
                    self.kernels = Kernels::Bf16Pairs(Aligned::from_slice(&avx2::pair_rows(k)));
                }
                (Kernels::Bf16Pairs(k), false) => {
                    self.kernels = Kernels::Bf16(Aligned::from_slice(&avx2::unpair_rows(k)));
                }
                _ => {}
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = isa;
    }

    /// y (=, or += when `add`) SAGC(pre(x)) for `batch` samples, node-major: `x: [N, B, H]`,
    /// `h` scratch ≥ `[N, B, H']`, `y: [N, B, H']`. With `ready`, `h` already holds this
    /// layer's product (a fused pass computed it) and `x` is not read. With `next` and where
    /// [`Self::fuses`] holds, the next layer's product of y goes into `next.1` in the same
    /// pass (y is then only written when `store`) and `true` is returned.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run(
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
        #[cfg(target_arch = "x86_64")]
        if let Some(k) = self.narrow.as_ref().filter(|_| batch == 1 && !ready) {
            if isa.has(crate::IsaLevel::Avx2) {
                let (t, p) = (&self.topology, self.pre.as_ref());
                // SAFETY: an `Isa` at AVX2 or above exists only where AVX2 and FMA were
                // detected; the padded kernels are `[N, 16, P]`, x `[N, 16]`, h and y hold a
                // frame, and the topology is a validated sparse one (`narrow` is only built
                // for those).
                unsafe {
                    match k {
                        Narrow::F32(w) => {
                            narrow::output_layer(fo, t, x, w, p, &self.bias, h, y, add)
                        }
                        Narrow::Bf16(w) => {
                            narrow::output_layer(fo, t, x, w, p, &self.bias, h, y, add)
                        }
                    }
                }
                return false;
            }
        }
        let width = fo * batch;
        let h = &mut h[..n * width];
        let pre = self.pre.as_ref();
        if !ready {
            rows(n, width, fi * width, h, |first, chunk| {
                match &self.kernels {
                    Kernels::F32(w) => {
                        dispatch::product(isa, first, fi, fo, batch, x, &w[..], pre, chunk)
                    }
                    Kernels::Bf16(w) => {
                        dispatch::product(isa, first, fi, fo, batch, x, &w[..], pre, chunk)
                    }
                    // SAFETY: pair order exists only while the network runs at AVX2
                    // (`lay_out_for`), which exists only where AVX2 and FMA were detected; the
                    // layer is 16 → 16.
                    #[cfg(target_arch = "x86_64")]
                    Kernels::Bf16Pairs(w) => unsafe {
                        avx2::product16(first, batch, x, &w[..], pre, chunk)
                    },
                }
            });
        }
        if let Some((nl, hn)) = next.filter(|(nl, _)| self.fuses(isa, nl)) {
            let Some(graph) = self.topology.graph() else {
                return false;
            };
            let h = &*h;
            let hn = &mut hn[..n * width];
            let work = (graph.nnz() / n.max(1) + 16) * width;
            let npre = nl.pre.as_ref();
            rows2(n, width, work, &mut y[..n * width], hn, |first, yc, hc| {
                // The fused pass for the next layer's kernels `w` (f32 or bf16).
                macro_rules! fused {
                    ($w:expr) => {
                        dispatch::mix_product16(
                            isa,
                            first,
                            batch,
                            &self.topology,
                            &self.bias,
                            h,
                            yc,
                            add,
                            store,
                            $w,
                            npre,
                            hc,
                        )
                    };
                }
                match &nl.kernels {
                    Kernels::F32(w) => fused!(&w[..]),
                    Kernels::Bf16(w) => fused!(&w[..]),
                    // SAFETY: as for the product above; the graph is a validated topology's.
                    #[cfg(target_arch = "x86_64")]
                    Kernels::Bf16Pairs(w) => unsafe {
                        let next = avx2::Next {
                            w: &w[..],
                            pre: npre,
                            h: hc,
                        };
                        avx2::mix16(
                            first,
                            batch,
                            &self.topology,
                            &self.bias,
                            h,
                            yc,
                            add,
                            store,
                            Some(next),
                        )
                    },
                }
            });
            return true;
        }
        match self.topology.graph() {
            Some(graph) => {
                let h = &*h;
                let work = graph.nnz() / n.max(1) * width;
                rows(n, width, work, y, |first, chunk| {
                    dispatch::mix(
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
pub(super) fn dense_block(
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
pub(super) fn split(n: usize, width: usize, work: usize) -> Option<usize> {
    let threads = rayon::current_num_threads();
    (threads > 1 && n * work >= PAR_WORK && width > 0).then(|| n.div_ceil(threads * 4).max(16))
}

/// Runs `f(first_row, rows)` over `out: [n, width]`, split across rayon's threads when the
/// pass is large enough (`work` multiply-adds per row).
pub(super) fn rows(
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
pub(super) fn rows2(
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
