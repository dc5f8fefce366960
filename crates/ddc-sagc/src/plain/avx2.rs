//! Register-blocked AVX2 + FMA kernels for the 16 → 16 SAGC layers, the twins of `super::avx512`
//! for CPUs without AVX-512 (any batch size, B = 1 included; a batch gives bit-identical rows to
//! single frames, since every row is computed by the same instructions in the same order):
//!
//! * product: a 16-feature row is two 8-lane registers. Node l's pre-activated rows
//!   ELU(x·scale + shift) go to a stack scratch; the kernel's 16 rows are streamed (AVX2 has 16
//!   registers, a 16×16 kernel would take 32), each pair of rows loaded once for up to
//!   [`PRODUCT_ROWS`] sample rows, with two partial sums per half (even and odd inputs).
//! * mix: for output node k, [`MIX_ROWS`] sample rows at a time, each half with two partial
//!   sums over alternate neighbours (8 accumulators), streaming each neighbour's contiguous
//!   `[B, 16]` block. With a next layer, its pre-activation and product run on the rows while
//!   they are in registers and in L1 ([`mix16`] with `next`), so the activations cross memory
//!   once per layer instead of twice.
//!
//! Without these, the compiler's vectorisation of the generic loops kept the neighbour sum's
//! partial sums in stack arrays: on an AVX2 machine the 16-wide neighbour sum took ~60 % of a
//! paper-scale frame.
//!
//! Every function here needs AVX2 and FMA (the `# Safety` sections say "AVX2"): callers hold an
//! [`crate::Isa`] at [`crate::IsaLevel::Avx2`] or above.

use std::arch::x86_64::*;

use super::simd::{Bf16, PreAct, EXP};
use crate::SagcTopology;

/// Sample rows per block of the product (8 accumulators).
const PRODUCT_ROWS: usize = 2;
/// Sample rows per block of the neighbour sum (8 accumulators).
const MIX_ROWS: usize = 2;
/// Pre-activated rows of up to `CHUNK` samples live in a stack scratch.
const CHUNK: usize = 16;

/// A stored weight type the kernels can widen 8 at a time.
pub(crate) trait Load8: Copy {
    /// Whether a load is more than one instruction (bf16 is widened): a kernel used for
    /// several sample rows is then widened once into an f32 scratch ([`kernel_chunk`]).
    const WIDENS: bool;

    /// Loads 8 consecutive weights at `p` as f32.
    ///
    /// # Safety
    /// `p .. p + 8` must be readable and AVX2 available.
    unsafe fn load8(p: *const Self) -> __m256;
}

impl Load8 for f32 {
    const WIDENS: bool = false;

    #[inline(always)]
    unsafe fn load8(p: *const f32) -> __m256 {
        // SAFETY: 8 readable values at `p` and AVX2 are the caller's contract.
        unsafe { _mm256_loadu_ps(p) }
    }
}

impl Load8 for Bf16 {
    const WIDENS: bool = true;

    #[inline(always)]
    unsafe fn load8(p: *const Bf16) -> __m256 {
        // SAFETY: as for f32; 8 `Bf16` are the 16 bytes of one unaligned 128-bit load.
        unsafe {
            let raw = _mm_loadu_si128(p as *const __m128i);
            _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_cvtepu16_epi32(raw), 16))
        }
    }
}

/// A stored weight type whose 16-weight kernel rows the kernels widen to two 8-lane halves.
pub(crate) trait Rows16: Copy {
    /// Whether a row load is more than one instruction per half (bf16 is widened): a kernel
    /// used for several sample rows is then widened once into an f32 scratch
    /// ([`kernel_chunk`]).
    const WIDENS: bool;

    /// Row `p .. p + 16` of a kernel as f32: outputs 0–7 and 8–15.
    ///
    /// # Safety
    /// `p .. p + 16` must be readable and AVX2 available.
    unsafe fn row16(p: *const Self) -> [__m256; 2];
}

impl<W: Load8> Rows16 for W {
    const WIDENS: bool = W::WIDENS;

    #[inline(always)]
    unsafe fn row16(p: *const W) -> [__m256; 2] {
        // SAFETY: the caller's contract.
        unsafe { [W::load8(p), W::load8(p.add(8))] }
    }
}

/// A bf16 weight of a kernel stored in pair order: each 16-weight row as
/// `[w0, w8, w1, w9, …, w7, w15]` ([`pair_rows`]), so one 32-byte load holds the row and
/// outputs 0–7 are the low halves of its 32-bit lanes (a shift makes them f32), outputs 8–15
/// the high halves (a mask does): two operations per row where the standard order widens each
/// half with two. The AVX2 kernels' layout of 16 → 16 bf16 layers.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(transparent)]
pub(crate) struct Bf16Pair(pub u16);

impl Rows16 for Bf16Pair {
    const WIDENS: bool = true;

    #[inline(always)]
    unsafe fn row16(p: *const Bf16Pair) -> [__m256; 2] {
        // SAFETY: 16 `Bf16Pair` are the 32 bytes of one unaligned 256-bit load; AVX2 is the
        // caller's contract.
        unsafe {
            let raw = _mm256_loadu_si256(p as *const __m256i);
            let high = _mm256_set1_epi32(0xffff_0000u32 as i32);
            [
                _mm256_castsi256_ps(_mm256_slli_epi32(raw, 16)),
                _mm256_castsi256_ps(_mm256_and_si256(raw, high)),
            ]
        }
    }
}

/// [`pair_rows`] undone.
pub(crate) fn unpair_rows(pairs: &[Bf16Pair]) -> Vec<Bf16> {
    pairs
        .chunks_exact(16)
        .flat_map(|r| {
            let lo = (0..8).map(move |o| Bf16(r[2 * o].0));
            let hi = (0..8).map(move |o| Bf16(r[2 * o + 1].0));
            lo.chain(hi)
        })
        .collect()
}

/// bf16 kernel rows `[rows, 16]` (bits) in pair order: row `[w0 … w15]` becomes
/// `[w0, w8, w1, w9, …, w7, w15]`.
pub(crate) fn pair_rows(bits: &[Bf16]) -> Vec<Bf16Pair> {
    bits.chunks_exact(16)
        .flat_map(|r| (0..8).flat_map(move |o| [Bf16Pair(r[o].0), Bf16Pair(r[o + 8].0)]))
        .collect()
}

/// Kernels this many nodes ahead are prefetched.
const PREFETCH_NODES: usize = 6;

/// Asks for node `l`'s kernel `w[l·256 .. + 256]` to be brought into L1 (nothing when it lies
/// past the end): one node's kernel streams from memory while another's is multiplied.
#[inline(always)]
fn prefetch_kernel<W>(w: &[W], l: usize) {
    if (l + 1) * 256 <= w.len() {
        let p = w[l * 256..].as_ptr() as *const i8;
        let bytes = 256 * std::mem::size_of::<W>();
        for off in (0..bytes).step_by(64) {
            // SAFETY: prefetching has no architectural effect; the address lies within `w`.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(off)) };
        }
    }
}

/// e^x for x ≤ 0, 8 lanes: the polynomial of [`super::simd::exp_nonpositive`].
///
/// # Safety
/// AVX2 must be available.
#[inline(always)]
unsafe fn exp_nonpositive(x: __m256) -> __m256 {
    // SAFETY: register arithmetic only; AVX2 and FMA are the caller's contract.
    unsafe {
        let x = _mm256_min_ps(_mm256_max_ps(x, _mm256_set1_ps(-87.0)), _mm256_setzero_ps());
        let n = _mm256_round_ps(
            _mm256_fmadd_ps(
                x,
                _mm256_set1_ps(std::f32::consts::LOG2_E),
                _mm256_set1_ps(0.5),
            ),
            _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC,
        );
        let r = _mm256_fnmadd_ps(n, _mm256_set1_ps(EXP.ln2_hi), x);
        let r = _mm256_fnmadd_ps(n, _mm256_set1_ps(EXP.ln2_lo), r);
        let mut p = _mm256_set1_ps(EXP.poly[0]);
        for &c in &EXP.poly[1..] {
            p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(c));
        }
        let y = _mm256_fmadd_ps(
            _mm256_mul_ps(p, r),
            r,
            _mm256_add_ps(r, _mm256_set1_ps(1.0)),
        );
        let e = _mm256_slli_epi32(
            _mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)),
            23,
        );
        _mm256_mul_ps(y, _mm256_castsi256_ps(e))
    }
}

/// The pre-activation of a layer's 16 input features in registers (two halves).
#[derive(Clone, Copy)]
pub(super) struct Pre {
    scale: [__m256; 2],
    shift: [__m256; 2],
    alpha: __m256,
    elu: bool,
}

impl Pre {
    /// The registers of `pre` (identity for `None`).
    ///
    /// # Safety
    /// AVX2 must be available.
    #[inline(always)]
    pub(super) unsafe fn new(pre: Option<&PreAct>) -> Pre {
        // SAFETY: the loads read 16 values of slices asserted to hold at least 16; AVX2 is the
        // caller's contract.
        unsafe {
            let ones = [_mm256_set1_ps(1.0); 2];
            let zeros = [_mm256_setzero_ps(); 2];
            match pre {
                Some(p) => {
                    let (scale, shift) = match &p.norm {
                        Some((s, t)) => {
                            assert!(s.len() >= 16 && t.len() >= 16);
                            let (s, t) = (s.as_ptr(), t.as_ptr());
                            (
                                [_mm256_loadu_ps(s), _mm256_loadu_ps(s.add(8))],
                                [_mm256_loadu_ps(t), _mm256_loadu_ps(t.add(8))],
                            )
                        }
                        None => (ones, zeros),
                    };
                    Pre {
                        scale,
                        shift,
                        alpha: _mm256_set1_ps(p.alpha),
                        elu: true,
                    }
                }
                None => Pre {
                    scale: ones,
                    shift: zeros,
                    alpha: _mm256_setzero_ps(),
                    elu: false,
                },
            }
        }
    }

    /// ELU(v·scale + shift) of half `half` (0: features 0–7, 1: 8–15), or v without a
    /// pre-activation.
    ///
    /// # Safety
    /// AVX2 must be available.
    #[inline(always)]
    unsafe fn apply(&self, v: __m256, half: usize) -> __m256 {
        if !self.elu {
            return v;
        }
        // SAFETY: register arithmetic only; AVX2 and FMA are the caller's contract.
        unsafe {
            let v = _mm256_fmadd_ps(v, self.scale[half], self.shift[half]);
            let e = _mm256_mul_ps(
                self.alpha,
                _mm256_sub_ps(exp_nonpositive(v), _mm256_set1_ps(1.0)),
            );
            let pos = _mm256_cmp_ps::<_CMP_GT_OQ>(v, _mm256_setzero_ps());
            _mm256_blendv_ps(e, v, pos)
        }
    }

    /// The pre-activated 16-feature row at `src`, stored to `dst`.
    ///
    /// # Safety
    /// AVX2 must be available; `src .. src + 16` readable, `dst .. dst + 16` writable.
    #[inline(always)]
    pub(super) unsafe fn row(&self, src: *const f32, dst: *mut f32) {
        // SAFETY: the caller's contract.
        unsafe {
            _mm256_storeu_ps(dst, self.apply(_mm256_loadu_ps(src), 0));
            _mm256_storeu_ps(dst.add(8), self.apply(_mm256_loadu_ps(src.add(8)), 1));
        }
    }
}

/// Rows i and i + 1 of the 16 × 16 kernel at `w`, two halves each.
///
/// # Safety
/// AVX2 must be available; `w + 16i .. w + 16i + 32` readable.
#[inline(always)]
unsafe fn kernel_pair<W: Rows16>(w: *const W, i: usize) -> ([__m256; 2], [__m256; 2]) {
    // SAFETY: the caller's contract.
    unsafe { (W::row16(w.add(i * 16)), W::row16(w.add(i * 16 + 16))) }
}

/// `out[b] = K_bᵀ t[b]` for `R` pre-activated rows `t: [R, 16]`, row b's kernel
/// `K_b: [16, 16]` at `wp + b·STRIDE`: with `STRIDE` 0 one kernel for every row (a batch),
/// each kernel row loaded once for the `R` rows; with 256 one kernel per row (consecutive
/// nodes of one frame, whose chains then interleave). Per output half two partial sums (even
/// and odd inputs), added at the end (the order is the same for every `R` and `STRIDE`, so a
/// frame's rows equal a batch's).
///
/// # Safety
/// AVX2 must be available; `wp .. wp + 256 + (R − 1)·STRIDE` and `tp .. tp + 16R` readable,
/// `out .. out + 16R` writable.
#[inline(always)]
unsafe fn kernel_rows<const R: usize, const STRIDE: usize, W: Rows16>(
    wp: *const W,
    tp: *const f32,
    out: *mut f32,
) {
    // SAFETY: every pointer stays within the ranges the caller guarantees; the empty asm only
    // names `tp` (it reads and writes nothing).
    unsafe {
        // Keeps the compiler from forwarding the scratch stores into register shuffles.
        std::arch::asm!("/* {0} */", in(reg) tp, options(nostack, preserves_flags));
        // acc[r][half][parity]
        let mut acc = [[[_mm256_setzero_ps(); 2]; 2]; R];
        for i in (0..16).step_by(2) {
            let shared = kernel_pair(wp, i);
            for (r, a) in acc.iter_mut().enumerate() {
                let (k0, k1) = if STRIDE == 0 {
                    shared
                } else {
                    kernel_pair(wp.add(r * STRIDE), i)
                };
                let t0 = _mm256_broadcast_ss(&*tp.add(r * 16 + i));
                let t1 = _mm256_broadcast_ss(&*tp.add(r * 16 + i + 1));
                for half in 0..2 {
                    a[half][0] = _mm256_fmadd_ps(t0, k0[half], a[half][0]);
                    a[half][1] = _mm256_fmadd_ps(t1, k1[half], a[half][1]);
                }
            }
        }
        for (r, a) in acc.iter().enumerate() {
            for (half, [p0, p1]) in a.iter().enumerate() {
                _mm256_storeu_ps(out.add(r * 16 + half * 8), _mm256_add_ps(*p0, *p1));
            }
        }
    }
}

/// [`kernel_rows`] over `c ≤ CHUNK` rows, in blocks of [`PRODUCT_ROWS`]. A kernel whose loads
/// widen (bf16) and that serves more than one block is widened once into an f32 scratch
/// first: the widening is exact, so the rows are the same either way, and a batch no longer
/// pays it per block (it made bf16 batches slower than f32 ones).
///
/// # Safety
/// As [`kernel_rows`] with `16c` values of `t` and `out`.
#[inline(always)]
unsafe fn kernel_chunk<W: Rows16>(wp: *const W, tp: *const f32, c: usize, out: *mut f32) {
    if W::WIDENS && c > PRODUCT_ROWS {
        let mut k = [0f32; 256];
        // SAFETY: `wp .. wp + 256` is readable (the caller's contract) and `k` holds 256
        // values; the rows are then as in the arm below, with an f32 kernel.
        unsafe {
            for i in (0..256).step_by(16) {
                let [a, b] = W::row16(wp.add(i));
                _mm256_storeu_ps(k.as_mut_ptr().add(i), a);
                _mm256_storeu_ps(k.as_mut_ptr().add(i + 8), b);
            }
            return kernel_blocks(k.as_ptr(), tp, c, out);
        }
    }
    // SAFETY: the caller's contract.
    unsafe { kernel_blocks(wp, tp, c, out) }
}

/// [`kernel_rows`] over `c` rows in blocks of [`PRODUCT_ROWS`] (then one row).
///
/// # Safety
/// As [`kernel_chunk`].
#[inline(always)]
unsafe fn kernel_blocks<W: Rows16>(wp: *const W, tp: *const f32, c: usize, out: *mut f32) {
    // SAFETY: each block reads rows `b .. b + R ≤ c` of `t` and writes the same rows of `out`.
    unsafe {
        let mut b = 0;
        while b + PRODUCT_ROWS <= c {
            kernel_rows::<PRODUCT_ROWS, 0, W>(wp, tp.add(b * 16), out.add(b * 16));
            b += PRODUCT_ROWS;
        }
        if b < c {
            kernel_rows::<1, 0, W>(wp, tp.add(b * 16), out.add(b * 16));
        }
    }
}

/// h[r, b] = K_lᵀ pre(x[l, b]) for the nodes l = `first + r` of `h: [rows, B, 16]`, with
/// 16 input and 16 output features.
///
/// # Safety
/// AVX2 and FMA must be available.
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn product16<W: Rows16>(
    first: usize,
    batch: usize,
    x: &[f32],
    w: &[W],
    pre: Option<&PreAct>,
    h: &mut [f32],
) {
    let rows = h.len() / (16 * batch);
    assert!(x.len() >= (first + rows) * batch * 16 && w.len() >= (first + rows) * 256);
    let mut t = [0f32; CHUNK * 16];
    let tp = t.as_mut_ptr();
    let xp = x.as_ptr();
    let hp = h.as_mut_ptr();
    // SAFETY: AVX2 is this function's contract. Node l < first + rows reads x rows
    // `(l·B + b)·16 .. + 16` and kernel `l·256 .. + 256`, in bounds by the assertion; the
    // scratch `t` holds CHUNK rows and `c ≤ CHUNK`; h rows `(r·B + b0)·16 .. + 16c` lie within
    // `h.len() = rows·B·16`.
    unsafe {
        let pre = Pre::new(pre);
        for r in 0..rows {
            let l = first + r;
            for b0 in (0..batch).step_by(CHUNK) {
                let c = CHUNK.min(batch - b0);
                for b in 0..c {
                    pre.row(xp.add((l * batch + b0 + b) * 16), tp.add(b * 16));
                }
                let out = hp.add((r * batch + b0) * 16);
                if b0 == 0 {
                    prefetch_kernel(w, l + PREFETCH_NODES);
                }
                kernel_chunk(w.as_ptr().add(l * 256), tp, c, out);
            }
        }
    }
}

/// Rows `j0 .. j0 + R` (R ≤ [`MIX_ROWS`]) of output node k, each half with two partial sums
/// over alternate neighbours: stored to `y` when `store`, and pre-activated for the next layer
/// into `next: [R, 16]` when given.
///
/// # Safety
/// AVX2 must be available; `nb` and `a` must have the same length, every `nb[q]` must be a
/// node whose block `h + nb[q]·width + (j0 .. j0 + R)·16` is readable, the rows
/// `y + (j0 .. j0 + R)·16` readable (when `add`) and writable (when `store`), and `next`'s
/// `R·16` values writable.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn mix_rows<const R: usize>(
    nb: &[u32],
    a: &[f32],
    width: usize,
    j0: usize,
    h: *const f32,
    bias: [__m256; 2],
    y: *mut f32,
    add: bool,
    store: bool,
    next: Option<(&Pre, *mut f32)>,
) {
    // SAFETY: the unchecked indices stay below `nb.len() = a.len()`; every pointer stays in
    // the ranges the caller guarantees; AVX2 and FMA are the caller's contract.
    unsafe {
        // acc[row][half][parity]
        let mut acc = [[[_mm256_setzero_ps(); 2]; 2]; R];
        let h = h.add(j0 * 16);
        let pairs = nb.len() / 2;
        for q in 0..pairs {
            let (l0, l1) = (*nb.get_unchecked(2 * q), *nb.get_unchecked(2 * q + 1));
            let s0 = _mm256_broadcast_ss(a.get_unchecked(2 * q));
            let s1 = _mm256_broadcast_ss(a.get_unchecked(2 * q + 1));
            let h0 = h.add(l0 as usize * width);
            let h1 = h.add(l1 as usize * width);
            for (j, accj) in acc.iter_mut().enumerate() {
                for (half, ah) in accj.iter_mut().enumerate() {
                    let o = j * 16 + half * 8;
                    ah[0] = _mm256_fmadd_ps(s0, _mm256_loadu_ps(h0.add(o)), ah[0]);
                    ah[1] = _mm256_fmadd_ps(s1, _mm256_loadu_ps(h1.add(o)), ah[1]);
                }
            }
        }
        if nb.len() % 2 == 1 {
            let q = nb.len() - 1;
            let s0 = _mm256_broadcast_ss(a.get_unchecked(q));
            let h0 = h.add(*nb.get_unchecked(q) as usize * width);
            for (j, accj) in acc.iter_mut().enumerate() {
                for (half, ah) in accj.iter_mut().enumerate() {
                    let o = j * 16 + half * 8;
                    ah[0] = _mm256_fmadd_ps(s0, _mm256_loadu_ps(h0.add(o)), ah[0]);
                }
            }
        }
        for (j, accj) in acc.iter().enumerate() {
            let next = next.map(|(pre, tp)| (pre, tp.add(j * 16)));
            finish_row(accj, bias, y.add((j0 + j) * 16), add, store, next);
        }
    }
}

/// The end of one output row's neighbour sum: its two partial sums per half `acc[half]`
/// added, plus the bias (and the old row at `y` when `add`), stored to `y` when `store`, and
/// pre-activated for the next layer into `next` when given.
///
/// # Safety
/// AVX2 and FMA; `y .. y + 16` readable (when `add`) and writable (when `store`), the next
/// row's 16 values writable.
#[inline(always)]
unsafe fn finish_row(
    acc: &[[__m256; 2]; 2],
    bias: [__m256; 2],
    y: *mut f32,
    add: bool,
    store: bool,
    next: Option<(&Pre, *mut f32)>,
) {
    // SAFETY: the caller's contract.
    unsafe {
        for (half, [a0, a1]) in acc.iter().enumerate() {
            let s = _mm256_add_ps(*a0, *a1);
            let yp = y.add(half * 8);
            let o = if add {
                _mm256_add_ps(_mm256_add_ps(_mm256_loadu_ps(yp), bias[half]), s)
            } else {
                _mm256_add_ps(bias[half], s)
            };
            if store {
                _mm256_storeu_ps(yp, o);
            }
            if let Some((pre, tp)) = next {
                _mm256_storeu_ps(tp.add(half * 8), pre.apply(o, half));
            }
        }
    }
}

/// Neighbours 2q and 2q + 1 of a row (`nb`, `a`) into `acc[half][parity]` (B = 1).
///
/// # Safety
/// AVX2 and FMA; 2q + 1 < `nb.len()` = `a.len()`, every `nb[i]`'s row of 16 in `h`.
#[inline(always)]
unsafe fn neighbour_pair(
    acc: &mut [[__m256; 2]; 2],
    nb: &[u32],
    a: &[f32],
    q: usize,
    h: *const f32,
) {
    // SAFETY: the caller's contract.
    unsafe {
        let (l0, l1) = (*nb.get_unchecked(2 * q), *nb.get_unchecked(2 * q + 1));
        let s0 = _mm256_broadcast_ss(a.get_unchecked(2 * q));
        let s1 = _mm256_broadcast_ss(a.get_unchecked(2 * q + 1));
        let (h0, h1) = (h.add(l0 as usize * 16), h.add(l1 as usize * 16));
        for (half, ah) in acc.iter_mut().enumerate() {
            ah[0] = _mm256_fmadd_ps(s0, _mm256_loadu_ps(h0.add(half * 8)), ah[0]);
            ah[1] = _mm256_fmadd_ps(s1, _mm256_loadu_ps(h1.add(half * 8)), ah[1]);
        }
    }
}

/// [`mix_rows`] for one row (B = 1) of each of two nodes with their own neighbourhoods
/// `rows[j] = (neighbours, weights)`, the two nodes' chains interleaved: node j's sum goes to
/// `y + 16j` (when `store`) and pre-activated to `next + 16j`. Each node's sum is in the same
/// order as in [`mix_rows`], so a frame's rows equal a batch's.
///
/// # Safety
/// As [`mix_rows`] with R = 1 for each node, `y` rows `0 .. 32` and `next`'s 32 values.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn mix_node_pair(
    rows: [(&[u32], &[f32]); 2],
    h: *const f32,
    bias: [[__m256; 2]; 2],
    y: *mut f32,
    add: bool,
    store: bool,
    pre: &Pre,
    next: *mut f32,
) {
    // SAFETY: as in `mix_rows`: every index stays below its row's length, every neighbour
    // block lies in `h` (B = 1, a row of 16 per node).
    unsafe {
        // acc[node][half][parity]
        let mut acc = [[[_mm256_setzero_ps(); 2]; 2]; 2];
        let pairs = [rows[0].0.len() / 2, rows[1].0.len() / 2];
        let common = pairs[0].min(pairs[1]);
        for q in 0..common {
            let [a0, a1] = &mut acc;
            neighbour_pair(a0, rows[0].0, rows[0].1, q, h);
            neighbour_pair(a1, rows[1].0, rows[1].1, q, h);
        }
        for (j, (nb, a)) in rows.iter().enumerate() {
            for q in common..pairs[j] {
                neighbour_pair(&mut acc[j], nb, a, q, h);
            }
            if nb.len() % 2 == 1 {
                let q = nb.len() - 1;
                let s0 = _mm256_broadcast_ss(a.get_unchecked(q));
                let h0 = h.add(*nb.get_unchecked(q) as usize * 16);
                for (half, ah) in acc[j].iter_mut().enumerate() {
                    ah[0] = _mm256_fmadd_ps(s0, _mm256_loadu_ps(h0.add(half * 8)), ah[0]);
                }
            }
        }
        for (j, accj) in acc.iter().enumerate() {
            let next = Some((pre, next.add(j * 16)));
            finish_row(accj, bias[j], y.add(j * 16), add, store, next);
        }
    }
}

/// [`mix_rows`] for the `c` rows left (all [`MIX_ROWS`] from there up).
///
/// # Safety
/// As [`mix_rows`] with R = min(c, MIX_ROWS).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn rows_of(
    c: usize,
    nb: &[u32],
    a: &[f32],
    width: usize,
    j0: usize,
    h: *const f32,
    b: [__m256; 2],
    y: *mut f32,
    add: bool,
    store: bool,
    next: Option<(&Pre, *mut f32)>,
) {
    // SAFETY: the caller's contract is `mix_rows`'s for this R.
    unsafe {
        match c {
            1 => mix_rows::<1>(nb, a, width, j0, h, b, y, add, store, next),
            _ => mix_rows::<MIX_ROWS>(nb, a, width, j0, h, b, y, add, store, next),
        }
    }
}

/// The layer after a neighbour sum, fused into it: its kernels `[N, 16, 16]`, the
/// pre-activation of its input and its product's output `[rows, B, 16]`.
pub(crate) struct Next<'a, W> {
    pub w: &'a [W],
    pub pre: Option<&'a PreAct>,
    pub h: &'a mut [f32],
}

/// y[r, b] (=, or += when `add`) b_k + Σ_l a_kl h[l, b] for the nodes k = `first + r` of
/// `y: [rows, B, 16]` (not written unless `store`). With `next`, node k's rows then go
/// straight through the next layer's pre-activation and product:
/// `next.h[r, b] = K'_kᵀ pre'(y[r, b])`.
///
/// # Safety
/// AVX2 and FMA must be available. The neighbour ids are not re-checked on every pass: a
/// [`SagcTopology`] only holds a graph that `SagcTopology::sparse` validated (every id < N).
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn mix16<W: Rows16>(
    first: usize,
    batch: usize,
    topology: &SagcTopology,
    bias: &[f32],
    h: &[f32],
    y: &mut [f32],
    add: bool,
    store: bool,
    next: Option<Next<'_, W>>,
) {
    let Some(graph) = topology.graph() else {
        return;
    };
    let width = 16 * batch;
    let rows = y.len() / width;
    let n = graph.num_nodes();
    assert!(h.len() >= n * width && bias.len() >= (first + rows) * 16);
    assert!(first + rows <= n);
    let hp = h.as_ptr();
    let yp = y.as_mut_ptr();
    let bias_of = |k: usize| {
        // SAFETY: row k < first + rows of `bias` is in bounds by the assertion; AVX2 is this
        // function's contract.
        unsafe {
            let p = bias.as_ptr().add(k * 16);
            [_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8))]
        }
    };
    match next {
        None => {
            // One block of sample rows over all the nodes, then the next: consecutive nodes
            // share most neighbours, so their blocks are still in L1.
            for j0 in (0..batch).step_by(MIX_ROWS) {
                for r in 0..rows {
                    let k = first + r;
                    let (nb, a) = graph.row(k);
                    // SAFETY: AVX2 is this function's contract; y row r < rows is in bounds by
                    // the assertions; every neighbour id is < N (a validated graph) and h holds
                    // N·width values.
                    unsafe {
                        let yk = yp.add(r * width);
                        let b = bias_of(k);
                        rows_of(batch - j0, nb, a, width, j0, hp, b, yk, add, store, None);
                    }
                }
            }
        }
        Some(next) => {
            assert!(next.w.len() >= (first + rows) * 256 && next.h.len() >= rows * width);
            let mut t = [0f32; CHUNK * 16];
            let tp = t.as_mut_ptr();
            let hn = next.h.as_mut_ptr();
            // SAFETY: as in the arm above; the scratch `t` holds the CHUNK rows each pass
            // writes, the next kernel `k·256 .. + 256` and output rows `(r·B + b0)·16 .. + 16c`
            // are in bounds by the assertion.
            unsafe {
                let pre = Pre::new(next.pre);
                // One frame: two nodes at a time (their sums and products interleaved), the
                // last one of an odd chunk below.
                let paired = if batch == 1 { rows / 2 * 2 } else { 0 };
                for r in (0..paired).step_by(2) {
                    let k = first + r;
                    prefetch_kernel(next.w, k + PREFETCH_NODES);
                    prefetch_kernel(next.w, k + PREFETCH_NODES + 1);
                    let b = [bias_of(k), bias_of(k + 1)];
                    let nbs = [graph.row(k), graph.row(k + 1)];
                    mix_node_pair(nbs, hp, b, yp.add(r * 16), add, store, &pre, tp);
                    kernel_rows::<2, 256, W>(next.w.as_ptr().add(k * 256), tp, hn.add(r * 16));
                }
                for r in paired..rows {
                    let k = first + r;
                    let (nb, a) = graph.row(k);
                    let b = bias_of(k);
                    let yk = yp.add(r * width);
                    for b0 in (0..batch).step_by(CHUNK) {
                        let c = CHUNK.min(batch - b0);
                        for j0 in (b0..b0 + c).step_by(MIX_ROWS) {
                            let tj = Some((&pre, tp.add((j0 - b0) * 16)));
                            rows_of(b0 + c - j0, nb, a, width, j0, hp, b, yk, add, store, tj);
                        }
                        let out = hn.add((r * batch + b0) * 16);
                        if b0 == 0 {
                            prefetch_kernel(next.w, k + PREFETCH_NODES);
                        }
                        kernel_chunk(next.w.as_ptr().add(k * 256), tp, c, out);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pair order round-trips, and a pair-order row widens to the standard row's values.
    #[test]
    fn pair_order_rows_widen_to_the_standard_rows() {
        let bits: Vec<Bf16> = (0..64u16)
            .map(|i| Bf16(half::bf16::from_f32(i as f32 * 0.37 - 7.0).to_bits()))
            .collect();
        let pairs = pair_rows(&bits);
        assert_eq!(unpair_rows(&pairs), bits);
        let Some(isa) = crate::Isa::new(crate::IsaLevel::Avx2) else {
            eprintln!("pair order: avx2 skipped (CPU lacks it)");
            return;
        };
        eprintln!("pair order: {isa} tested");
        for r in 0..4 {
            let (mut a, mut b) = ([0f32; 16], [0f32; 16]);
            // SAFETY: AVX2 was detected (`isa`); each row has 16 values.
            unsafe {
                let [p0, p1] = Bf16Pair::row16(pairs.as_ptr().add(16 * r));
                let [s0, s1] = Bf16::row16(bits.as_ptr().add(16 * r));
                _mm256_storeu_ps(a.as_mut_ptr(), p0);
                _mm256_storeu_ps(a.as_mut_ptr().add(8), p1);
                _mm256_storeu_ps(b.as_mut_ptr(), s0);
                _mm256_storeu_ps(b.as_mut_ptr().add(8), s1);
            }
            assert_eq!(a, b, "row {r}");
        }
    }
}
