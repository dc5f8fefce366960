//! Intel AMX tile kernels for the 16 → 16 SAGC layers at [`super::Precision::Bf16Amx`]: bf16
//! activations, kernels and neighbour weights, f32 accumulation.
//!
//! Why tiles: at 16 features a SAGC layer is ~50 multiply-adds per stored byte it touches, so
//! with AVX-512 it is bound by the FMA ports (measured ~2.4 G 16-wide FMAs/s per core here),
//! not by memory. One `tdpbf16ps` does a 16×32 by 32×16 product (8,192 multiply-adds) in
//! ~16 cycles, ~30× the vector rate, so even sparse tiles win.
//!
//! * neighbour sum (Eq. 5, unlabelled): the output nodes are cut into blocks of 16 consecutive
//!   nodes (one tile row each). Each block's neighbourhood union is covered by *windows* of 32
//!   consecutive source nodes; a window's weights form a 16×32 coefficient tile (a_kl / s_k,
//!   with s_k the row's largest |a_kl| applied in f32 afterwards, so that ratios of small
//!   integers such as the inverse ring values stay exact in bf16). The source activations are
//!   stored in AMX's pair layout, grouped by four samples: `hv: [⌈B/4⌉, pairs, 4, 16, 2]`
//!   (nodes 2p and 2p + 1 interleaved per feature), so a window for one sample is one tile
//!   load with a 256-byte stride, and the four samples that share a coefficient tile read one
//!   contiguous 4 KiB run.
//! * product h_k = K_kᵀ pre(y_k): per node, the B ≤ 16 pre-activated rows (a 16×16 bf16 tile)
//!   times K_k in pair layout (8 pairs of inputs × 16 outputs), fused after the neighbour sum
//!   while the block's rows are in L1, written straight into the next layer's `hv`.
//!
//! Rows of one sample never mix with another's, so a batch gives bit-identical rows to single
//! frames. Mesh orderings with local neighbourhoods (rings of a tube, scan lines) need few
//! windows per block; [`TileGraph::mean_windows`] reports it.
//!
//! [`kernels`] holds the tile kernels ([`kernels::mix`], [`kernels::product`]); this module the
//! pair layout and the block and window structure they run on.

pub(crate) mod kernels;
#[cfg(test)]
mod tests;

use crate::SagcGraph;

/// Output nodes per block (rows of a tile).
pub(crate) const BLOCK: usize = 16;
/// Source nodes per window (32 bf16 = one 64-byte tile row).
pub(crate) const WINDOW: usize = 32;
/// Samples per pass (rows of the product's tiles).
pub(crate) const SAMPLES: usize = 16;
/// bf16 values in one node pair's row of one sample: 16 features × 2 nodes.
pub(crate) const PAIR_ROW: usize = 32;
/// Samples per group of the pair layout.
pub(crate) const GROUP: usize = 4;
/// Bytes between the pair rows of one sample.
pub(crate) const TILE_STRIDE: usize = GROUP * PAIR_ROW * 2;

/// Length (u16) of a pair-layout buffer `[⌈B/4⌉, pairs, 4, 16, 2]`.
pub(crate) fn pair_buffer_len(pairs: usize, batch: usize) -> usize {
    batch.div_ceil(GROUP) * pairs * GROUP * PAIR_ROW
}

/// Offset of pair `p`, sample `b` in a pair-layout buffer of `pairs` pairs.
#[inline(always)]
pub(crate) fn pair_at(pairs: usize, p: usize, b: usize) -> usize {
    ((b / GROUP * pairs + p) * GROUP + b % GROUP) * PAIR_ROW
}
/// Above this many windows per block the tiles lose to the vector units (measured at paper
/// scale: DeltaNet on a ring-ordered tube has 7.5 and wins; EGNet's sampled graph nodes have
/// 16, every window of its 500 nodes, and loses), so a network stays on [`super::Precision::Bf16`].
pub(crate) const MAX_WINDOWS: f64 = 12.0;

/// bf16 bits of `v`, rounded to nearest even.
pub(crate) fn bf16_bits(v: f32) -> u16 {
    half::bf16::from_f32(v).to_bits()
}

/// The block and window structure of a sparse SAGC graph with its coefficient tiles.
pub(crate) struct TileGraph {
    pub(crate) n: usize,
    /// Windows of block q: `offsets[q] .. offsets[q + 1]`, `[blocks + 1]`.
    pub(crate) offsets: Vec<u32>,
    /// First source node of each window (even), `[windows]`.
    pub(crate) starts: Vec<u32>,
    /// Coefficient tiles a_kl / s_k as bf16 bits, `[windows, 16, 32]`.
    pub(crate) coef: Vec<u16>,
    /// Row scales s_k, `[N]`.
    pub(crate) scale: Vec<f32>,
    /// Node pairs the windows may read (≥ ⌈N/2⌉): the rows `hv` must hold.
    pub(crate) pairs: usize,
}

impl TileGraph {
    pub(crate) fn new(graph: &SagcGraph) -> Self {
        let n = graph.num_nodes();
        let blocks = n.div_ceil(BLOCK);
        let mut offsets = vec![0u32];
        let (mut starts, mut coef) = (Vec::new(), Vec::new());
        let mut scale = vec![1f32; n];
        let mut union = Vec::new();
        let mut pairs = n.div_ceil(2);
        for q in 0..blocks {
            let rows = q * BLOCK..((q + 1) * BLOCK).min(n);
            union.clear();
            for k in rows.clone() {
                union.extend_from_slice(graph.row(k).0);
            }
            union.sort_unstable();
            union.dedup();
            // Greedy covering of sorted points by fixed-length intervals is optimal.
            let first = starts.len();
            for &l in &union {
                if starts.len() == first || l >= *starts.last().unwrap() + WINDOW as u32 {
                    starts.push(l & !1);
                }
            }
            coef.resize(starts.len() * BLOCK * WINDOW, 0);
            for k in rows {
                let (nb, a) = graph.row(k);
                let s = a.iter().fold(0f32, |m, v| m.max(v.abs()));
                scale[k] = if s > 0.0 { s } else { 1.0 };
                let r = k % BLOCK;
                for (&l, &v) in nb.iter().zip(a) {
                    let w = first + starts[first..].partition_point(|&s| s <= l) - 1;
                    let at = (w * BLOCK + r) * WINDOW + (l - starts[w]) as usize;
                    coef[at] = bf16_bits(v / scale[k]);
                }
            }
            if let Some(&s) = starts.last() {
                pairs = pairs.max((s as usize + WINDOW) / 2);
            }
            offsets.push(starts.len() as u32);
        }
        Self {
            n,
            offsets,
            starts,
            coef,
            scale,
            pairs,
        }
    }

    /// Node pairs a pair-layout buffer must hold for every window to be in bounds.
    pub(crate) fn pairs(&self) -> usize {
        self.pairs
    }

    /// Mean windows (tile products per sample) per block of 16 output nodes.
    pub(crate) fn mean_windows(&self) -> f64 {
        self.starts.len() as f64 / (self.offsets.len() - 1).max(1) as f64
    }
}

/// Packs node kernels `w: [N, 16, 16]` (row i = input i's 16 outputs, bf16 bits) into the pair
/// layout `[N, 8, 16, 2]` the product's tile reads, plus one zero node: a 16-row tile load
/// reads node k's 8 rows and 8 of the next node's, which meet zero inputs.
pub(crate) fn pack_kernels(w: &[u16]) -> Vec<u16> {
    let mut out = vec![0u16; w.len() + 256];
    for (src, dst) in w.chunks_exact(256).zip(out.chunks_exact_mut(256)) {
        for p in 0..8 {
            for o in 0..16 {
                dst[(p * 16 + o) * 2] = src[(2 * p) * 16 + o];
                dst[(p * 16 + o) * 2 + 1] = src[(2 * p + 1) * 16 + o];
            }
        }
    }
    out
}
