//! Register-blocked AVX-512 kernels for the 16 → 16 SAGC layers that make up almost all of
//! the work (any batch size, B = 1 included, so that a batch gives bit-identical rows to
//! single frames):
//!
//! * product: node l's 16×16 kernel is loaded once into 16 zmm registers; for each of its B
//!   input rows the pre-activation ELU(x·scale + shift) is applied once (one vector), spilled
//!   to a 64-byte stack slot and each element broadcast into two independent FMA chains.
//! * mix: for output node k the B rows are processed 8 at a time, each with 2 partial sums
//!   over alternate neighbours (16 accumulators in registers), streaming each neighbour's
//!   contiguous `[B, 16]` block.
//!
//! Every function here needs AVX-512 F/VL/BW with AVX2 and FMA (the `# Safety` sections say
//! "AVX-512"): callers hold an [`crate::Isa`] at [`crate::IsaLevel::Avx512`] or above.

use std::arch::x86_64::*;

use super::simd::{Bf16, PreAct, EXP};
use crate::SagcTopology;

/// A stored weight type the kernel can widen 16 at a time.
pub(crate) trait Load16: Copy {
    /// Loads 16 consecutive weights at `p` as f32.
    ///
    /// # Safety
    /// `p .. p + 16` must be readable and AVX-512 available.
    unsafe fn load16(p: *const Self) -> __m512;
}

impl Load16 for f32 {
    #[inline(always)]
    unsafe fn load16(p: *const f32) -> __m512 {
        // SAFETY: 16 readable values at `p` and AVX-512 are the caller's contract.
        unsafe { _mm512_loadu_ps(p) }
    }
}

impl Load16 for Bf16 {
    #[inline(always)]
    unsafe fn load16(p: *const Bf16) -> __m512 {
        // SAFETY: as for f32; 16 `Bf16` are the 32 bytes of one unaligned 256-bit load.
        unsafe {
            let raw = _mm256_loadu_si256(p as *const __m256i);
            _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(raw), 16))
        }
    }
}

/// e^x for x ≤ 0, 16 lanes: the polynomial of [`super::simd::exp_nonpositive`].
///
/// # Safety
/// AVX-512 must be available.
#[inline(always)]
unsafe fn exp_nonpositive(x: __m512) -> __m512 {
    // SAFETY: register arithmetic only; AVX-512 is the caller's contract.
    unsafe {
        let x = _mm512_min_ps(_mm512_max_ps(x, _mm512_set1_ps(-87.0)), _mm512_setzero_ps());
        let n = _mm512_roundscale_ps(
            _mm512_fmadd_ps(
                x,
                _mm512_set1_ps(std::f32::consts::LOG2_E),
                _mm512_set1_ps(0.5),
            ),
            _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC,
        );
        let r = _mm512_fnmadd_ps(n, _mm512_set1_ps(EXP.ln2_hi), x);
        let r = _mm512_fnmadd_ps(n, _mm512_set1_ps(EXP.ln2_lo), r);
        let mut p = _mm512_set1_ps(EXP.poly[0]);
        for &c in &EXP.poly[1..] {
            p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(c));
        }
        let y = _mm512_fmadd_ps(
            _mm512_mul_ps(p, r),
            r,
            _mm512_add_ps(r, _mm512_set1_ps(1.0)),
        );
        let e = _mm512_slli_epi32(
            _mm512_add_epi32(_mm512_cvtps_epi32(n), _mm512_set1_epi32(127)),
            23,
        );
        _mm512_mul_ps(y, _mm512_castsi512_ps(e))
    }
}

/// The pre-activation of a layer's input in registers.
#[derive(Clone, Copy)]
pub(crate) struct Pre {
    scale: __m512,
    shift: __m512,
    alpha: __m512,
    elu: bool,
}

impl Pre {
    /// The registers of `pre` (identity for `None`).
    ///
    /// # Safety
    /// AVX-512 must be available.
    #[inline(always)]
    pub(crate) unsafe fn new(pre: Option<&PreAct>) -> Pre {
        // SAFETY: the loads read 16 values of slices asserted to hold at least 16; AVX-512 is
        // the caller's contract.
        unsafe {
            match pre {
                Some(p) => {
                    let (scale, shift) = match &p.norm {
                        Some((s, t)) => {
                            assert!(s.len() >= 16 && t.len() >= 16);
                            (_mm512_loadu_ps(s.as_ptr()), _mm512_loadu_ps(t.as_ptr()))
                        }
                        None => (_mm512_set1_ps(1.0), _mm512_setzero_ps()),
                    };
                    Pre {
                        scale,
                        shift,
                        alpha: _mm512_set1_ps(p.alpha),
                        elu: true,
                    }
                }
                None => Pre {
                    scale: _mm512_set1_ps(1.0),
                    shift: _mm512_setzero_ps(),
                    alpha: _mm512_setzero_ps(),
                    elu: false,
                },
            }
        }
    }

    /// ELU(v·scale + shift), or v without a pre-activation.
    ///
    /// # Safety
    /// AVX-512 must be available.
    #[inline(always)]
    pub(crate) unsafe fn apply(&self, v: __m512) -> __m512 {
        if !self.elu {
            return v;
        }
        // SAFETY: register arithmetic only; AVX-512 is the caller's contract.
        unsafe {
            let v = _mm512_fmadd_ps(v, self.scale, self.shift);
            let e = _mm512_mul_ps(
                self.alpha,
                _mm512_sub_ps(exp_nonpositive(v), _mm512_set1_ps(1.0)),
            );
            let pos = _mm512_cmp_ps_mask(v, _mm512_setzero_ps(), _CMP_GT_OQ);
            _mm512_mask_blend_ps(pos, e, v)
        }
    }
}

/// Pre-activated rows of up to `CHUNK` samples live in a stack scratch: written by one loop,
/// broadcast from memory by the next (vbroadcastss is a load; broadcasting from a register
/// would be two shuffles on the one shuffle port).
const CHUNK: usize = 16;

/// `out[b] = Kᵀ t[b]` for the `c ≤ CHUNK` pre-activated rows `t: [c, 16]` and the kernel
/// `K: [16, 16]` at `wp` (loaded once into 16 registers).
///
/// # Safety
/// AVX-512 must be available; `wp .. wp + 256` and `tp .. tp + 16c` must be readable and
/// `out .. out + 16c` writable.
#[inline(always)]
unsafe fn kernel_rows<W: Load16>(wp: *const W, tp: *const f32, c: usize, out: *mut f32) {
    // SAFETY: every pointer stays within the ranges the caller guarantees; the empty asm only
    // names `tp` (it reads and writes nothing).
    unsafe {
        // Keeps the compiler from forwarding the scratch stores into register shuffles.
        std::arch::asm!("/* {0} */", in(reg) tp, options(nostack, preserves_flags));
        let k: [__m512; 16] = std::array::from_fn(|i| W::load16(wp.add(i * 16)));
        for b in 0..c {
            let tb = tp.add(b * 16);
            let mut a0 = _mm512_mul_ps(_mm512_set1_ps(*tb), k[0]);
            let mut a1 = _mm512_mul_ps(_mm512_set1_ps(*tb.add(1)), k[1]);
            for i in (2..16).step_by(2) {
                a0 = _mm512_fmadd_ps(_mm512_set1_ps(*tb.add(i)), k[i], a0);
                a1 = _mm512_fmadd_ps(_mm512_set1_ps(*tb.add(i + 1)), k[i + 1], a1);
            }
            _mm512_storeu_ps(out.add(b * 16), _mm512_add_ps(a0, a1));
        }
    }
}

/// h[r, b] = K_lᵀ pre(x[l, b]) for the nodes l = `first + r` of `h: [rows, B, 16]`, with
/// 16 input and 16 output features.
///
/// # Safety
/// AVX-512 must be available.
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx2,fma")]
pub(crate) unsafe fn product16<W: Load16>(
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
    // SAFETY: AVX-512 is this function's contract. Node l < first + rows reads x rows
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
                    let v = _mm512_loadu_ps(xp.add((l * batch + b0 + b) * 16));
                    _mm512_storeu_ps(tp.add(b * 16), pre.apply(v));
                }
                kernel_rows(
                    w.as_ptr().add(l * 256),
                    tp,
                    c,
                    hp.add((r * batch + b0) * 16),
                );
            }
        }
    }
}

/// Rows `j0 .. j0 + R` (R ≤ 8) of output node k, each with two partial sums over alternate
/// neighbours (16 accumulators in registers at R = 8): stored to `y` when `store`, and
/// pre-activated for the next layer into `next: [R, 16]` when given.
///
/// # Safety
/// AVX-512 must be available; `nb` and `a` must have the same length, every `nb[q]` must be a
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
    bias: __m512,
    y: *mut f32,
    add: bool,
    store: bool,
    next: Option<(&Pre, *mut f32)>,
) {
    // SAFETY: the unchecked indices stay below `nb.len() = a.len()`; every pointer stays in
    // the ranges the caller guarantees; AVX-512 is the caller's contract.
    unsafe {
        let mut acc = [[_mm512_setzero_ps(); 2]; R];
        let h = h.add(j0 * 16);
        let pairs = nb.len() / 2;
        for q in 0..pairs {
            let (l0, l1) = (*nb.get_unchecked(2 * q), *nb.get_unchecked(2 * q + 1));
            let s0 = _mm512_set1_ps(*a.get_unchecked(2 * q));
            let s1 = _mm512_set1_ps(*a.get_unchecked(2 * q + 1));
            let h0 = h.add(l0 as usize * width);
            let h1 = h.add(l1 as usize * width);
            for (j, accj) in acc.iter_mut().enumerate() {
                accj[0] = _mm512_fmadd_ps(s0, _mm512_loadu_ps(h0.add(j * 16)), accj[0]);
                accj[1] = _mm512_fmadd_ps(s1, _mm512_loadu_ps(h1.add(j * 16)), accj[1]);
            }
        }
        if nb.len() % 2 == 1 {
            let q = nb.len() - 1;
            let s0 = _mm512_set1_ps(*a.get_unchecked(q));
            let h0 = h.add(*nb.get_unchecked(q) as usize * width);
            for (j, accj) in acc.iter_mut().enumerate() {
                accj[0] = _mm512_fmadd_ps(s0, _mm512_loadu_ps(h0.add(j * 16)), accj[0]);
            }
        }
        for (j, [a0, a1]) in acc.iter().enumerate() {
            let s = _mm512_add_ps(*a0, *a1);
            let yp = y.add((j0 + j) * 16);
            let o = if add {
                _mm512_add_ps(_mm512_add_ps(_mm512_loadu_ps(yp), bias), s)
            } else {
                _mm512_add_ps(bias, s)
            };
            if store {
                _mm512_storeu_ps(yp, o);
            }
            if let Some((pre, tp)) = next {
                _mm512_storeu_ps(tp.add(j * 16), pre.apply(o));
            }
        }
    }
}

/// [`mix_rows`] for the `c` rows left (all eight from 8 up).
///
/// # Safety
/// As [`mix_rows`] with R = min(c, 8).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn rows_of(
    c: usize,
    nb: &[u32],
    a: &[f32],
    width: usize,
    j0: usize,
    h: *const f32,
    b: __m512,
    y: *mut f32,
    add: bool,
    store: bool,
    next: Option<(&Pre, *mut f32)>,
) {
    // SAFETY: the caller's contract is `mix_rows`'s for this R.
    unsafe {
        match c {
            1 => mix_rows::<1>(nb, a, width, j0, h, b, y, add, store, next),
            2 => mix_rows::<2>(nb, a, width, j0, h, b, y, add, store, next),
            3 => mix_rows::<3>(nb, a, width, j0, h, b, y, add, store, next),
            4 => mix_rows::<4>(nb, a, width, j0, h, b, y, add, store, next),
            5 => mix_rows::<5>(nb, a, width, j0, h, b, y, add, store, next),
            6 => mix_rows::<6>(nb, a, width, j0, h, b, y, add, store, next),
            7 => mix_rows::<7>(nb, a, width, j0, h, b, y, add, store, next),
            _ => mix_rows::<8>(nb, a, width, j0, h, b, y, add, store, next),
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
/// straight through the next layer's pre-activation and product (while they are in
/// registers and its kernel is loaded once): `next.h[r, b] = K'_kᵀ pre'(y[r, b])`.
///
/// # Safety
/// AVX-512 must be available. The neighbour ids are not re-checked on every pass: a
/// [`SagcTopology`] only holds a graph that `SagcTopology::sparse` validated (every id < N).
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn mix16<W: Load16>(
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
    match next {
        None => {
            // One block of 8 sample rows over all the nodes, then the next: consecutive nodes
            // share most neighbours, so their half-blocks are still in L1.
            for j0 in (0..batch).step_by(8) {
                for r in 0..rows {
                    let k = first + r;
                    let (nb, a) = graph.row(k);
                    // SAFETY: AVX-512 is this function's contract; bias row k < first + rows
                    // and y row r < rows are in bounds by the assertions; every neighbour id is
                    // < N (a validated graph) and h holds N·width values.
                    unsafe {
                        let b = _mm512_loadu_ps(bias.as_ptr().add(k * 16));
                        let yk = yp.add(r * width);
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
                for r in 0..rows {
                    let k = first + r;
                    let (nb, a) = graph.row(k);
                    let b = _mm512_loadu_ps(bias.as_ptr().add(k * 16));
                    let yk = yp.add(r * width);
                    for b0 in (0..batch).step_by(CHUNK) {
                        let c = CHUNK.min(batch - b0);
                        for j0 in (b0..b0 + c).step_by(8) {
                            let tj = Some((&pre, tp.add((j0 - b0) * 16)));
                            rows_of(b0 + c - j0, nb, a, width, j0, hp, b, yk, add, store, tj);
                        }
                        let out = hn.add((r * batch + b0) * 16);
                        kernel_rows(next.w.as_ptr().add(k * 256), tp, c, out);
                    }
                }
            }
        }
    }
}
