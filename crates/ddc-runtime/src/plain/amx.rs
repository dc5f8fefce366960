//! Intel AMX tile kernels for the 16 → 16 SAGC layers at [`super::Precision::Bf16Amx`]: bf16
//! activations, kernels and neighbour weights, f32 accumulation.
//!
//! Why tiles: at 16 features a SAGC layer is ~50 multiply-adds per stored byte it touches, so
//! with AVX-512 it is bound by the FMA ports (measured ~2.4 G 16-wide FMAs/s per core here),
//! not by memory. One `tdpbf16ps` does a 16×32 by 32×16 product (8,192 multiply-adds) in
//! ~16 cycles, ~30× the vector rate, so even sparse tiles win.
//!
//! * neighbour sum (Eq. 4): the output nodes are cut into blocks of 16 consecutive nodes (one
//!   tile row each). Each block's neighbourhood union is covered by *windows* of 32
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

#![allow(unsafe_op_in_unsafe_fn)]

use std::arch::asm;
use std::arch::x86_64::*;
use std::sync::OnceLock;

use ddc_learn::sagc::SagcGraph;
use rayon::prelude::*;

use super::avx512::Pre;
use super::simd::PreAct;

/// Output nodes per block (rows of a tile).
pub(crate) const BLOCK: usize = 16;
/// Source nodes per window (32 bf16 = one 64-byte tile row).
const WINDOW: usize = 32;
/// Samples per pass (rows of the product's tiles).
const SAMPLES: usize = 16;
/// bf16 values in one node pair's row of one sample: 16 features × 2 nodes.
pub(crate) const PAIR_ROW: usize = 32;
/// Samples per group of the pair layout.
const GROUP: usize = 4;
/// Bytes between the pair rows of one sample.
const TILE_STRIDE: usize = GROUP * PAIR_ROW * 2;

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

/// Whether this CPU and OS run AMX bf16 tiles (checked once; asks Linux for the tile state).
pub(crate) fn available() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        let simd = is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512vl")
            && is_x86_feature_detected!("avx512bw")
            && is_x86_feature_detected!("fma");
        let leaf = __cpuid_count(7, 0);
        let (bf16, tile) = ((leaf.edx >> 22) & 1 == 1, (leaf.edx >> 24) & 1 == 1);
        simd && bf16 && tile && request_tile_state()
    })
}

/// Linux hands out the 8 KiB tile register state only on request (arch_prctl
/// ARCH_REQ_XCOMP_PERM for XFEATURE_XTILEDATA), once per process.
#[cfg(target_os = "linux")]
fn request_tile_state() -> bool {
    const SYS_ARCH_PRCTL: isize = 158;
    const ARCH_REQ_XCOMP_PERM: usize = 0x1023;
    const XFEATURE_XTILEDATA: usize = 18;
    let ret: isize;
    // SAFETY: a plain system call; it only changes this process's permitted xsave features.
    unsafe {
        asm!(
            "syscall",
            inlateout("rax") SYS_ARCH_PRCTL => ret,
            in("rdi") ARCH_REQ_XCOMP_PERM,
            in("rsi") XFEATURE_XTILEDATA,
            lateout("rcx") _,
            lateout("r11") _,
            options(nostack)
        );
    }
    ret == 0
}

#[cfg(not(target_os = "linux"))]
fn request_tile_state() -> bool {
    false
}

/// bf16 bits of `v`, rounded to nearest even.
pub(crate) fn bf16_bits(v: f32) -> u16 {
    half::bf16::from_f32(v).to_bits()
}

/// The block and window structure of a sparse SAGC graph with its coefficient tiles.
pub(crate) struct TileGraph {
    n: usize,
    /// Windows of block q: `offsets[q] .. offsets[q + 1]`, `[blocks + 1]`.
    offsets: Vec<u32>,
    /// First source node of each window (even), `[windows]`.
    starts: Vec<u32>,
    /// Coefficient tiles a_kl / s_k as bf16 bits, `[windows, 16, 32]`.
    coef: Vec<u16>,
    /// Row scales s_k, `[N]`.
    scale: Vec<f32>,
    /// Node pairs the windows may read (≥ ⌈N/2⌉): the rows `hv` must hold.
    pairs: usize,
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

/// Every tile is 16 rows × 64 bytes, so that any register can hold any operand: neighbour sums
/// keep 4 samples' accumulators (tmm0–3) and a coefficient tile (tmm4) while source tiles
/// rotate through tmm5–7; products run two nodes at a time (tmm0/tmm4/tmm5, tmm1/tmm6/tmm7).
#[repr(C, align(64))]
struct TileConfig([u8; 64]);

impl TileConfig {
    fn new() -> Self {
        let mut c = [0u8; 64];
        c[0] = 1; // palette 1
        for t in 0..8 {
            c[16 + 2 * t..18 + 2 * t].copy_from_slice(&64u16.to_le_bytes());
            c[48 + t] = 16;
        }
        TileConfig(c)
    }
}

/// Loads the tile configuration for the calling thread and releases it on drop.
struct Tiles;

impl Tiles {
    /// # Safety
    /// [`available`] must hold.
    unsafe fn load() -> Tiles {
        let cfg = TileConfig::new();
        asm!("ldtilecfg [{}]", in(reg) cfg.0.as_ptr(), options(nostack, readonly));
        Tiles
    }
}

impl Drop for Tiles {
    fn drop(&mut self) {
        // SAFETY: only constructed by `load`, on a CPU with AMX.
        unsafe { asm!("tilerelease", options(nostack, nomem)) };
    }
}

/// The next layer's product, fused after a neighbour sum: its kernels in pair layout
/// `[N + 1, 8, 16, 2]`, the pre-activation of its input, and its output in pair layout
/// ([`pair_buffer_len`] of [`TileGraph::pairs`]).
pub(crate) struct NextTiles<'a> {
    pub kernels: &'a [u16],
    pub pre: Option<&'a PreAct>,
    pub hv: &'a mut [u16],
}

/// Per-thread scratch of one block and ≤ 16 samples.
#[repr(C, align(64))]
struct Scratch {
    /// Neighbour sums `[sample, row, 16]` (three spare samples: sums are stored four at a
    /// time).
    y: [f32; (SAMPLES + 3) * BLOCK * 16],
    /// Pre-activated rows as bf16 `[row, sample, 32]`, the upper 16 of each zero (a tile row
    /// is 32 bf16).
    t: [u16; BLOCK * SAMPLES * 32],
    /// Products `[row, sample, 16]`.
    p: [f32; BLOCK * SAMPLES * 16],
}

/// Rounds 16 f32 lanes to bf16 (nearest even), each in the low half of its 32-bit lane.
#[inline(always)]
unsafe fn round_bf16(v: __m512) -> __m512i {
    let u = _mm512_castps_si512(v);
    let lsb = _mm512_and_si512(_mm512_srli_epi32(u, 16), _mm512_set1_epi32(1));
    let r = _mm512_add_epi32(_mm512_add_epi32(u, _mm512_set1_epi32(0x7fff)), lsb);
    _mm512_srli_epi32(r, 16)
}

/// A pair-layout output shared by the tasks of a pass: each block writes only its own pairs.
#[derive(Clone, Copy)]
struct Shared(*mut u16);
// SAFETY: tasks write disjoint entries (the pairs of their own blocks).
unsafe impl Send for Shared {}
unsafe impl Sync for Shared {}

/// Runs `f(first_block, end_block, y_chunk)` over the blocks split across rayon's threads,
/// `y: [N, B, 16]` (or empty) split with them.
fn over_blocks(n: usize, batch: usize, y: &mut [f32], f: impl Fn(usize, usize, &mut [f32]) + Sync) {
    let blocks = n.div_ceil(BLOCK);
    let threads = rayon::current_num_threads();
    let per = blocks.div_ceil(threads * 4).max(1);
    let end = |q0: usize| (q0 + per).min(blocks);
    if threads <= 1 || blocks < 4 {
        f(0, blocks, y);
    } else if y.is_empty() {
        (0..blocks.div_ceil(per))
            .into_par_iter()
            .for_each(|c| f(c * per, end(c * per), &mut []));
    } else {
        y.par_chunks_mut(per * BLOCK * batch * 16)
            .enumerate()
            .for_each(|(c, yc)| f(c * per, end(c * per), yc));
    }
}

/// y (=, or += when `add`) b_k + Σ_l a_kl h_l for all nodes, `hv` the source products in pair
/// layout, `y: [N, B, 16]` (written only when `store`); with `next`, the next layer's product
/// of y into `next.hv`.
///
/// # Safety
/// [`available`] must hold.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn mix(
    tiles: &TileGraph,
    batch: usize,
    bias: &[f32],
    hv: &[u16],
    y: &mut [f32],
    add: bool,
    store: bool,
    next: Option<NextTiles<'_>>,
) {
    let n = tiles.n;
    let len = pair_buffer_len(tiles.pairs, batch);
    assert!(hv.len() >= len && bias.len() >= n * 16);
    assert!(y.len() == n * batch * 16);
    let (kernels, pre, out) = match next {
        Some(nx) => {
            assert!(nx.kernels.len() >= (n + 1) * 256 && nx.hv.len() >= len);
            (Some(nx.kernels), nx.pre, Shared(nx.hv.as_mut_ptr()))
        }
        None => (None, None, Shared(std::ptr::null_mut())),
    };
    let src = Source::Mix { hv, add, store };
    over_blocks(n, batch, y, |q0, q1, yc| {
        blocks(
            tiles,
            batch,
            q0..q1,
            bias,
            src,
            yc,
            kernels.map(|k| (k, pre, out)),
        );
    });
}

/// The product h_k = K_kᵀ pre(x_k) of every node into pair layout: `x: [N, B, 16]`,
/// `kernels: [N + 1, 8, 16, 2]`, `hv` ([`pair_buffer_len`] of [`TileGraph::pairs`]).
///
/// # Safety
/// [`available`] must hold.
pub(crate) unsafe fn product(
    tiles: &TileGraph,
    batch: usize,
    x: &[f32],
    kernels: &[u16],
    pre: Option<&PreAct>,
    hv: &mut [u16],
) {
    let n = tiles.n;
    assert!(x.len() == n * batch * 16 && kernels.len() >= (n + 1) * 256);
    assert!(hv.len() >= pair_buffer_len(tiles.pairs, batch));
    let out = Shared(hv.as_mut_ptr());
    over_blocks(n, batch, &mut [], |q0, q1, _| {
        blocks(
            tiles,
            batch,
            q0..q1,
            &[],
            Source::Rows(x),
            &mut [],
            Some((kernels, pre, out)),
        );
    });
}

/// Where a block's rows come from.
#[derive(Clone, Copy)]
enum Source<'a> {
    /// The neighbour sum over `hv`, added to (`add`) and stored in (`store`) the output rows.
    Mix {
        hv: &'a [u16],
        add: bool,
        store: bool,
    },
    /// The rows of `[N, B, 16]` as they are.
    Rows(&'a [f32]),
}

/// The blocks `qs` (output rows `y: [rows of qs, B, 16]` for Mix).
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx2,fma")]
unsafe fn blocks(
    tiles: &TileGraph,
    batch: usize,
    qs: std::ops::Range<usize>,
    bias: &[f32],
    src: Source<'_>,
    y: &mut [f32],
    next: Option<(&[u16], Option<&PreAct>, Shared)>,
) {
    let n = tiles.n;
    let q0 = qs.start;
    let _tiles = Tiles::load();
    // ~42 KiB on the stack: no allocation per call.
    let mut s = Scratch {
        y: [0.0; (SAMPLES + 3) * BLOCK * 16],
        t: [0; BLOCK * SAMPLES * 32],
        p: [0.0; BLOCK * SAMPLES * 16],
    };
    let pre = Pre::new(next.as_ref().and_then(|x| x.1));
    let (kernels, hv_out) = match next {
        Some((k, _, h)) => (Some(k), h.0),
        None => (None, std::ptr::null_mut()),
    };
    for q in qs {
        let qi = q - q0;
        let k0 = q * BLOCK;
        let rows = BLOCK.min(n - k0);
        for c0 in (0..batch).step_by(SAMPLES) {
            let cs = SAMPLES.min(batch - c0);
            match src {
                Source::Mix { hv, add, store } => {
                    block_sums(tiles, q, c0, cs, hv, &mut s.y);
                    for r in 0..rows {
                        let k = k0 + r;
                        let sc = _mm512_set1_ps(tiles.scale[k]);
                        let b = _mm512_loadu_ps(bias.as_ptr().add(k * 16));
                        for j in 0..cs {
                            let yp = y.as_mut_ptr().add(((qi * BLOCK + r) * batch + c0 + j) * 16);
                            let mut v = _mm512_fmadd_ps(
                                _mm512_loadu_ps(s.y.as_ptr().add((j * BLOCK + r) * 16)),
                                sc,
                                b,
                            );
                            if add {
                                v = _mm512_add_ps(v, _mm512_loadu_ps(yp));
                            }
                            if store {
                                _mm512_storeu_ps(yp, v);
                            }
                            if kernels.is_some() {
                                let t = _mm512_cvtepi32_epi16(round_bf16(pre.apply(v)));
                                let tp = s.t.as_mut_ptr().add((r * SAMPLES + j) * 32);
                                _mm256_storeu_si256(tp as *mut __m256i, t);
                            }
                        }
                    }
                }
                Source::Rows(x) => {
                    for r in 0..rows {
                        for j in 0..cs {
                            let xp = x.as_ptr().add(((k0 + r) * batch + c0 + j) * 16);
                            let t = pre.apply(_mm512_loadu_ps(xp));
                            let t = _mm512_cvtepi32_epi16(round_bf16(t));
                            let tp = s.t.as_mut_ptr().add((r * SAMPLES + j) * 32);
                            _mm256_storeu_si256(tp as *mut __m256i, t);
                        }
                    }
                }
            }
            let Some(kernels) = kernels else { continue };
            // Two nodes at a time on independent registers.
            for r in (0..rows).step_by(2) {
                let r1 = (r + 1).min(rows - 1);
                let tp = |r: usize| s.t.as_ptr().add(r * SAMPLES * 32);
                let kp = |r: usize| kernels.as_ptr().add((k0 + r) * 256);
                let pp = s.p.as_mut_ptr();
                asm!(
                    "tileloadd tmm4, [{t0} + {s}*1]",
                    "tileloadd tmm5, [{k0} + {s}*1]",
                    "tilezero tmm0",
                    "tileloadd tmm6, [{t1} + {s}*1]",
                    "tileloadd tmm7, [{k1} + {s}*1]",
                    "tilezero tmm1",
                    "tdpbf16ps tmm0, tmm4, tmm5",
                    "tdpbf16ps tmm1, tmm6, tmm7",
                    "tilestored [{p0} + {s}*1], tmm0",
                    "tilestored [{p1} + {s}*1], tmm1",
                    t0 = in(reg) tp(r),
                    t1 = in(reg) tp(r1),
                    k0 = in(reg) kp(r),
                    k1 = in(reg) kp(r1),
                    p0 = in(reg) pp.add(r * SAMPLES * 16),
                    p1 = in(reg) pp.add(r1 * SAMPLES * 16),
                    s = in(reg) 64usize,
                    options(nostack)
                );
            }
            // Pairs of rows into the pair layout: bf16(even node) | bf16(odd node) << 16.
            for pr in 0..rows.div_ceil(2) {
                let r = 2 * pr;
                for j in 0..cs {
                    let lo = round_bf16(_mm512_loadu_ps(s.p.as_ptr().add((r * SAMPLES + j) * 16)));
                    let hi = if r + 1 < rows {
                        let p1 = s.p.as_ptr().add(((r + 1) * SAMPLES + j) * 16);
                        round_bf16(_mm512_loadu_ps(p1))
                    } else {
                        _mm512_setzero_si512()
                    };
                    let v = _mm512_or_si512(lo, _mm512_slli_epi32(hi, 16));
                    let at = pair_at(tiles.pairs, k0 / 2 + pr, c0 + j);
                    _mm512_storeu_si512(hv_out.add(at) as *mut __m512i, v);
                }
            }
        }
    }
}

/// The neighbour sums of block `q` for samples `c0 .. c0 + cs` into `y: [sample, row, 16]`
/// (unscaled: times s_k afterwards), four samples per coefficient tile load.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn block_sums(
    tiles: &TileGraph,
    q: usize,
    c0: usize,
    cs: usize,
    hv: &[u16],
    y: &mut [f32; (SAMPLES + 3) * BLOCK * 16],
) {
    let windows = tiles.offsets[q] as usize..tiles.offsets[q + 1] as usize;
    for j0 in (0..cs).step_by(GROUP) {
        // One group: its samples past the batch hold stale values, and their sums are not used.
        let h = |w: usize, j: usize| {
            let p = tiles.starts[w] as usize / 2;
            hv.as_ptr()
                .add(pair_at(tiles.pairs, p, c0 + j0) + j * PAIR_ROW)
        };
        asm!(
            "tilezero tmm0",
            "tilezero tmm1",
            "tilezero tmm2",
            "tilezero tmm3",
            options(nostack, nomem)
        );
        for w in windows.clone() {
            asm!(
                "tileloadd tmm4, [{c} + {cs}*1]",
                "tileloadd tmm5, [{h0} + {s}*1]",
                "tdpbf16ps tmm0, tmm4, tmm5",
                "tileloadd tmm6, [{h1} + {s}*1]",
                "tdpbf16ps tmm1, tmm4, tmm6",
                "tileloadd tmm7, [{h2} + {s}*1]",
                "tdpbf16ps tmm2, tmm4, tmm7",
                "tileloadd tmm5, [{h3} + {s}*1]",
                "tdpbf16ps tmm3, tmm4, tmm5",
                c = in(reg) tiles.coef.as_ptr().add(w * BLOCK * WINDOW),
                cs = in(reg) 64usize,
                s = in(reg) TILE_STRIDE,
                h0 = in(reg) h(w, 0),
                h1 = in(reg) h(w, 1),
                h2 = in(reg) h(w, 2),
                h3 = in(reg) h(w, 3),
                options(nostack, readonly)
            );
        }
        let yp = y.as_mut_ptr().add(j0 * BLOCK * 16);
        asm!(
            "tilestored [{y0} + {s}*1], tmm0",
            "tilestored [{y1} + {s}*1], tmm1",
            "tilestored [{y2} + {s}*1], tmm2",
            "tilestored [{y3} + {s}*1], tmm3",
            y0 = in(reg) yp,
            y1 = in(reg) yp.add(BLOCK * 16),
            y2 = in(reg) yp.add(2 * BLOCK * 16),
            y3 = in(reg) yp.add(3 * BLOCK * 16),
            s = in(reg) 64usize,
            options(nostack)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ddc_learn::sagc::mesh::{grid_adjacency, ring_graph};

    fn f(bits: u16) -> f64 {
        f32::from_bits((bits as u32) << 16) as f64
    }

    /// Pseudo-random bf16 values in [-1, 1).
    fn values(len: usize, seed: u64) -> Vec<u16> {
        let mut x = seed;
        (0..len)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                bf16_bits(((x >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0)
            })
            .collect()
    }

    /// The tile neighbour sum and the fused product against a naive f64 sum over the same
    /// bf16 operands (so only f32 accumulation differs), on a graph with an odd node count,
    /// a partial last block and a batch across two 16-sample passes.
    #[test]
    fn tile_kernels_equal_a_naive_sum_over_the_bf16_operands() {
        if !available() {
            eprintln!("no AMX here: skipped");
            return;
        }
        let g = ring_graph(&grid_adjacency(9, 5), 2).expect("graph");
        let (n, batch) = (g.num_nodes(), 19);
        assert!(n % 2 == 1 && n % BLOCK != 0);
        let tiles = TileGraph::new(&g);
        // Source products in pair layout, and the same values node-major.
        let mut hv = vec![0u16; pair_buffer_len(tiles.pairs(), batch)];
        let h = values(n * batch * 16, 1);
        for l in 0..n {
            for b in 0..batch {
                for c in 0..16 {
                    hv[pair_at(tiles.pairs(), l / 2, b) + c * 2 + l % 2] =
                        h[(l * batch + b) * 16 + c];
                }
            }
        }
        let bias: Vec<f32> = (0..n * 16).map(|i| (i % 7) as f32 * 0.1 - 0.3).collect();
        let old: Vec<f32> = (0..n * batch * 16).map(|i| (i % 5) as f32 * 0.2).collect();
        let w = values(n * 256, 2);
        let kernels = pack_kernels(&w);
        let mut y = old.clone();
        let mut out = vec![0u16; pair_buffer_len(tiles.pairs(), batch)];
        let next = NextTiles {
            kernels: &kernels,
            pre: None,
            hv: &mut out,
        };
        // SAFETY: checked above.
        unsafe { mix(&tiles, batch, &bias, &hv, &mut y, true, true, Some(next)) };
        let mut worst = (0f64, 0usize);
        for k in 0..n {
            let (nb, a) = g.row(k);
            let s = a.iter().fold(0f32, |m, v| m.max(v.abs()));
            for b in 0..batch {
                let mut row = [0f64; 16];
                for c in 0..16 {
                    let sum: f64 = nb
                        .iter()
                        .zip(a)
                        .map(|(&l, &v)| {
                            f(bf16_bits(v / s)) * f(h[(l as usize * batch + b) * 16 + c])
                        })
                        .sum();
                    let at = (k * batch + b) * 16 + c;
                    row[c] = sum * s as f64 + bias[k * 16 + c] as f64 + old[at] as f64;
                    let d = (y[at] as f64 - row[c]).abs();
                    assert!(
                        d < 1e-5 * (1.0 + row[c].abs()),
                        "sum at node {k} sample {b} feature {c}: {} vs {}, difference {d}",
                        y[at],
                        row[c]
                    );
                    if d > worst.0 {
                        worst = (d, at);
                    }
                }
                // The product of the stored row (rounded to bf16, no pre-activation).
                for o in 0..16 {
                    let want: f64 = (0..16)
                        .map(|i| {
                            f(bf16_bits(y[(k * batch + b) * 16 + i])) * f(w[k * 256 + i * 16 + o])
                        })
                        .sum();
                    let got = f(out[pair_at(tiles.pairs(), k / 2, b) + o * 2 + k % 2]);
                    let d = (got - want).abs();
                    // One bf16 rounding of the f32 product.
                    assert!(d <= 2f64.powi(-8) * want.abs() + 1e-6, "product at node {k} sample {b} output {o}: {got} vs {want}, difference {d}");
                }
            }
        }
        // The odd node's partner slot stays zero.
        for b in 0..batch {
            for c in 0..16 {
                assert_eq!(
                    out[pair_at(tiles.pairs(), (n - 1) / 2, b) + c * 2 + 1],
                    0,
                    "pad slot {b} {c}"
                );
            }
        }
        println!("largest difference {:.2e} at {}", worst.0, worst.1);
    }

    /// The standalone product equals the fused one on the same rows.
    #[test]
    fn tile_product_equals_the_fused_product() {
        if !available() {
            eprintln!("no AMX here: skipped");
            return;
        }
        let g = ring_graph(&grid_adjacency(6, 6), 1).expect("graph");
        let (n, batch) = (g.num_nodes(), 5);
        let tiles = TileGraph::new(&g);
        let hv: Vec<u16> = values(pair_buffer_len(tiles.pairs(), batch), 3);
        let bias = vec![0.05f32; n * 16];
        let kernels = pack_kernels(&values(n * 256, 4));
        let pre = PreAct {
            norm: None,
            alpha: 1.0,
        };
        let mut y = vec![0f32; n * batch * 16];
        let mut fused = vec![0u16; pair_buffer_len(tiles.pairs(), batch)];
        let mut alone = fused.clone();
        // SAFETY: checked above.
        unsafe {
            let next = NextTiles {
                kernels: &kernels,
                pre: Some(&pre),
                hv: &mut fused,
            };
            mix(&tiles, batch, &bias, &hv, &mut y, false, true, Some(next));
            product(&tiles, batch, &y, &kernels, Some(&pre), &mut alone);
        }
        assert_eq!(fused, alone);
    }
}
