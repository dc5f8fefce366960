//! The AMX tile kernels: the neighbour sum over coefficient tiles and the per-node product,
//! both into the pair layout (see the parent module). They take an [`Isa`] at
//! [`IsaLevel::Amx`] as proof that the CPU and OS run the tiles, and do nothing without one.

use std::arch::asm;
use std::arch::x86_64::*;

use rayon::prelude::*;

use super::{
    pair_at, pair_buffer_len, TileGraph, BLOCK, GROUP, PAIR_ROW, SAMPLES, TILE_STRIDE, WINDOW,
};
use crate::plain::avx512::Pre;
use crate::plain::simd::PreAct;
use crate::{Isa, IsaLevel};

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
    /// Configures this thread's tiles.
    ///
    /// # Safety
    /// The CPU and OS must run AMX (an [`Isa`] at [`IsaLevel::Amx`] exists).
    unsafe fn load() -> Tiles {
        let cfg = TileConfig::new();
        // SAFETY: AMX is the caller's contract; `ldtilecfg` reads the 64 bytes of `cfg`, a valid
        // palette-1 configuration.
        unsafe { asm!("ldtilecfg [{}]", in(reg) cfg.0.as_ptr(), options(nostack, readonly)) };
        Tiles
    }
}

impl Drop for Tiles {
    fn drop(&mut self) {
        // SAFETY: only constructed by `load`, on a CPU with AMX; releasing touches no memory.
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
///
/// # Safety
/// AVX-512 must be available.
#[inline(always)]
unsafe fn round_bf16(v: __m512) -> __m512i {
    // SAFETY: register arithmetic only; AVX-512 is the caller's contract.
    unsafe {
        let u = _mm512_castps_si512(v);
        let lsb = _mm512_and_si512(_mm512_srli_epi32(u, 16), _mm512_set1_epi32(1));
        let r = _mm512_add_epi32(_mm512_add_epi32(u, _mm512_set1_epi32(0x7fff)), lsb);
        _mm512_srli_epi32(r, 16)
    }
}

/// A pair-layout output shared by the tasks of a pass: each block writes only its own pairs.
#[derive(Clone, Copy)]
struct Shared(*mut u16);
// SAFETY: tasks write disjoint entries (the pairs of their own blocks) of a buffer that outlives
// the pass.
unsafe impl Send for Shared {}
// SAFETY: as for `Send`: no two tasks touch the same entry.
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
/// Does nothing unless `isa` is at [`IsaLevel::Amx`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn mix(
    isa: Isa,
    tiles: &TileGraph,
    batch: usize,
    bias: &[f32],
    hv: &[u16],
    y: &mut [f32],
    add: bool,
    store: bool,
    next: Option<NextTiles<'_>>,
) {
    if !isa.has(IsaLevel::Amx) {
        debug_assert!(false, "AMX kernels without AMX");
        return;
    }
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
        // SAFETY: `isa` proves AMX (checked above); the buffers have the sizes `blocks` needs
        // (asserted above), and `yc` holds the rows of blocks q0 .. q1.
        unsafe {
            blocks(
                tiles,
                batch,
                q0..q1,
                bias,
                src,
                yc,
                kernels.map(|k| (k, pre, out)),
            )
        };
    });
}

/// The product h_k = K_kᵀ pre(x_k) of every node into pair layout: `x: [N, B, 16]`,
/// `kernels: [N + 1, 8, 16, 2]`, `hv` ([`pair_buffer_len`] of [`TileGraph::pairs`]).
///
/// Does nothing unless `isa` is at [`IsaLevel::Amx`].
pub(crate) fn product(
    isa: Isa,
    tiles: &TileGraph,
    batch: usize,
    x: &[f32],
    kernels: &[u16],
    pre: Option<&PreAct>,
    hv: &mut [u16],
) {
    if !isa.has(IsaLevel::Amx) {
        debug_assert!(false, "AMX kernels without AMX");
        return;
    }
    let n = tiles.n;
    assert!(x.len() == n * batch * 16 && kernels.len() >= (n + 1) * 256);
    assert!(hv.len() >= pair_buffer_len(tiles.pairs, batch));
    let out = Shared(hv.as_mut_ptr());
    over_blocks(n, batch, &mut [], |q0, q1, _| {
        // SAFETY: as in `mix`.
        unsafe {
            blocks(
                tiles,
                batch,
                q0..q1,
                &[],
                Source::Rows(x),
                &mut [],
                Some((kernels, pre, out)),
            )
        };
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
///
/// # Safety
/// The CPU and OS must run AMX; `bias: [≥ N, 16]` and, for Mix, `hv` must hold
/// [`pair_buffer_len`] of [`TileGraph::pairs`] for `batch`, and `y` the rows of the blocks
/// `qs`; with `next`, its kernels `[N + 1, 8, 16, 2]` and its output buffer (as `hv`) written
/// only at the pairs of the blocks `qs`.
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
    // SAFETY: AMX (and with it AVX-512) is the caller's contract. The tile loads and stores
    // stay in bounds: `s.t` rows `r·SAMPLES·32 .. + 16·32` and `s.p` rows `r·SAMPLES·16 .. +
    // 16·16` for r < BLOCK; kernels `(k0 + r)·256 .. + 512` with k0 + r < N (the zero node N
    // pads the last); the output pairs `pair_at(pairs, k0 / 2 + pr, c0 + j)` of this block's
    // nodes. The vector loads read bias rows k < N, `s.y` rows below `(SAMPLES + 3)·BLOCK·16`,
    // x or y rows of this block's nodes and samples.
    unsafe {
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
                                let yp =
                                    y.as_mut_ptr().add(((qi * BLOCK + r) * batch + c0 + j) * 16);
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
                        let lo =
                            round_bf16(_mm512_loadu_ps(s.p.as_ptr().add((r * SAMPLES + j) * 16)));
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
}

/// The neighbour sums of block `q` for samples `c0 .. c0 + cs` into `y: [sample, row, 16]`
/// (unscaled: times s_k afterwards), four samples per coefficient tile load.
///
/// # Safety
/// The tiles must be configured ([`Tiles::load`]) and `hv` hold [`pair_buffer_len`] of
/// [`TileGraph::pairs`] for a batch of at least `c0 + cs` samples.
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
    // SAFETY: the tiles are configured (the caller's contract). Each window's coefficient tile
    // is `coef[w·BLOCK·WINDOW .. + BLOCK·WINDOW]`; its source tile reads 16 pairs from the
    // window's first pair, within `pairs` (`TileGraph::new` sizes it for every window), of a
    // group of four samples that the buffer holds whole; the four stores write
    // `y[j0·BLOCK·16 .. + 4·BLOCK·16]` with j0 ≤ SAMPLES − 4, inside its `SAMPLES + 3` samples.
    unsafe {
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
}
