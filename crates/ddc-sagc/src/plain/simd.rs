//! The inner loops of [`super::PlainSagcn`], written so that the compiler vectorises them.
//! [`super::dispatch`] compiles them three times (baseline, AVX2 + FMA, AVX-512) and picks one at
//! run time.
//!
//! Layouts (row-major): activations node-major `[N, B, H]` for a batch of B frames (B = 1 is
//! the single-frame `[N, H]`), kernels `[N, H, H']` (row l holds K_lᵀ, as in
//! [`crate::kernel`]), biases `[N, H']`. Node-major activations let a batch read each
//! kernel once (the B products of node l run while K_l is in L1) and gather each neighbour's B
//! rows as one contiguous block.

use crate::SagcGraph;

/// A stored weight: `f32`, or the upper half of one (bf16 bits).
pub(crate) trait Elem: Copy + Send + Sync {
    /// The value as f32 (exact for both).
    fn f(self) -> f32;
}

impl Elem for f32 {
    #[inline(always)]
    fn f(self) -> f32 {
        self
    }
}

/// bf16 as raw bits; widening is a 16-bit shift, which vectorises (a conversion with a NaN
/// branch would not).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(transparent)]
pub(crate) struct Bf16(pub u16);

impl Elem for Bf16 {
    #[inline(always)]
    fn f(self) -> f32 {
        f32::from_bits((self.0 as u32) << 16)
    }
}

/// The pre-activation ELU(x·scale + shift) applied to a layer's input rows.
#[derive(Clone, Debug)]
pub(crate) struct PreAct {
    /// Folded batch norm (scale, shift), `[H]` each; `None` is the identity.
    pub norm: Option<(Vec<f32>, Vec<f32>)>,
    /// ELU α.
    pub alpha: f32,
}

/// The constants of e^x for x ≤ 0, shared by the scalar loop and the vector kernels
/// (`avx2`, `avx512`): the Cody–Waite split of ln 2 and Cephes' polynomial coefficients, the
/// highest power first (p = ((((c0·r + c1)·r + c2)·r + c3)·r + c4)·r + c5, e^r ≈ p·r² + r + 1).
pub(crate) struct ExpConstants {
    /// ln 2's high part (exact in a few bits, so n·LN2_HI is exact).
    pub ln2_hi: f32,
    /// ln 2 − `ln2_hi`.
    pub ln2_lo: f32,
    /// The polynomial's coefficients, highest power first.
    pub poly: [f32; 6],
}

/// See [`ExpConstants`].
pub(crate) const EXP: ExpConstants = ExpConstants {
    ln2_hi: 0.693_359_4,
    ln2_lo: -2.121_944_4e-4,
    poly: [
        1.987_569_1e-4,
        1.398_199_9e-3,
        8.333_452e-3,
        4.166_579_6e-2,
        1.666_666_5e-1,
        5e-1,
    ],
};

/// e^x for x ≤ 0 (clamped at −87): Cephes' polynomial after a Cody–Waite reduction
/// ([`EXP`]), relative error ~2e-7, branch-free so that rows of it vectorise (libm's `expf`
/// does not).
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    let x = x.clamp(-87.0, 0.0);
    let n = (x * LOG2E + 0.5).floor();
    let r = x - n * EXP.ln2_hi - n * EXP.ln2_lo;
    let mut p = EXP.poly[0];
    for c in &EXP.poly[1..] {
        p = p * r + c;
    }
    let y = p * r * r + r + 1.0;
    y * f32::from_bits(((n as i32 + 127) << 23) as u32)
}

/// ELU(v) = v for v > 0, α(eᵛ − 1) otherwise.
#[inline(always)]
pub(crate) fn elu(v: f32, alpha: f32) -> f32 {
    let e = alpha * (exp_nonpositive(v) - 1.0);
    if v > 0.0 {
        v
    } else {
        e
    }
}

/// Inputs handled per pass of the product: the pre-activated chunk lives on the stack.
const CHUNK: usize = 16;

/// h[r, b] = K_lᵀ pre(x[l, b]) for the nodes l = `first + r` covered by `h: [rows, B, H']`
/// and the `batch` frames b. `FI`/`FO` are the feature counts when known at compile time (0:
/// use `fin`/`fout`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn product<const FI: usize, const FO: usize, W: Elem>(
    first: usize,
    fin: usize,
    fout: usize,
    batch: usize,
    x: &[f32],
    w: &[W],
    pre: Option<&PreAct>,
    h: &mut [f32],
) {
    let fi = if FI > 0 { FI } else { fin };
    let fo = if FO > 0 { FO } else { fout };
    let mut t = [0f32; CHUNK];
    for (r, hl) in h.chunks_exact_mut(fo * batch).enumerate() {
        let l = first + r;
        let wl = &w[l * fi * fo..(l + 1) * fi * fo];
        for (b, hrow) in hl.chunks_exact_mut(fo).enumerate() {
            let xrow = &x[(l * batch + b) * fi..(l * batch + b + 1) * fi];
            let hrow = &mut hrow[..fo];
            // With a constant width the row accumulates in registers (a row in memory makes
            // every step wait for the previous store).
            let mut acc = [0f32; 16];
            let hacc: &mut [f32] = if FO > 0 && FO <= 16 {
                &mut acc[..FO]
            } else {
                hrow.fill(0.0);
                &mut *hrow
            };
            for c0 in (0..fi).step_by(CHUNK) {
                let c = CHUNK.min(fi - c0);
                let t = &mut t[..c];
                t.copy_from_slice(&xrow[c0..c0 + c]);
                if let Some(p) = pre {
                    if let Some((scale, shift)) = &p.norm {
                        for ((v, s), b) in t.iter_mut().zip(&scale[c0..]).zip(&shift[c0..]) {
                            *v = *v * s + b;
                        }
                    }
                    for v in t.iter_mut() {
                        *v = elu(*v, p.alpha);
                    }
                }
                for (i, &ti) in t.iter().enumerate() {
                    let wrow = &wl[(c0 + i) * fo..(c0 + i + 1) * fo];
                    for (y, wv) in hacc.iter_mut().zip(wrow) {
                        *y += ti * wv.f();
                    }
                }
            }
            if FO > 0 && FO <= 16 {
                hrow.copy_from_slice(&acc[..FO]);
            }
        }
    }
}

/// y[r, b] (=, or += when `add`) b_k + Σ_l a_kl h[l, b] for the nodes k = `first + r` of
/// `y: [rows, B, H']` and the `batch` frames b.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn mix<const FO: usize>(
    first: usize,
    fout: usize,
    batch: usize,
    graph: &SagcGraph,
    bias: &[f32],
    h: &[f32],
    y: &mut [f32],
    add: bool,
) {
    let fo = if FO > 0 { FO } else { fout };
    if FO > 0 && FO <= 16 {
        // Constant width (the output layers: 3 or 6 features): each neighbour's B rows are one
        // contiguous block, summed as vectors in chunks with four partial sums over alternate
        // neighbours (four independent add chains instead of one that waits ~4 cycles per
        // neighbour). Each element is summed in the same order for every batch size, so a
        // batch gives exactly the single-frame rows.
        const CH: usize = 64;
        let width = FO * batch;
        for (r, yk) in y.chunks_exact_mut(width).enumerate() {
            let k = first + r;
            let b = &bias[k * FO..(k + 1) * FO];
            let (nb, a) = graph.row(k);
            for c0 in (0..width).step_by(CH) {
                let c = CH.min(width - c0);
                let mut acc = [[0f32; CH]; 4];
                for (ls, als) in nb.chunks(4).zip(a.chunks(4)) {
                    for ((&l, &akl), part) in ls.iter().zip(als).zip(acc.iter_mut()) {
                        let at = l as usize * width + c0;
                        for (o, v) in part[..c].iter_mut().zip(&h[at..at + c]) {
                            *o += akl * v;
                        }
                    }
                }
                let [a0, a1, a2, a3] = &acc;
                for (i, o) in yk[c0..c0 + c].iter_mut().enumerate() {
                    let s = (a0[i] + a1[i]) + (a2[i] + a3[i]);
                    let bo = b[(c0 + i) % FO];
                    *o = if add { *o + bo + s } else { bo + s };
                }
            }
        }
        return;
    }
    // Each neighbour contributes one contiguous block of B rows.
    let width = fo * batch;
    for (r, yk) in y.chunks_exact_mut(width).enumerate() {
        let k = first + r;
        let b = &bias[k * fo..(k + 1) * fo];
        for yrow in yk.chunks_exact_mut(fo) {
            if add {
                yrow.iter_mut().zip(b).for_each(|(o, v)| *o += v);
            } else {
                yrow.copy_from_slice(b);
            }
        }
        let (nb, a) = graph.row(k);
        for (&l, &akl) in nb.iter().zip(a) {
            let l = l as usize;
            let hl = &h[l * width..(l + 1) * width];
            for (o, v) in yk.iter_mut().zip(hl) {
                *o += akl * v;
            }
        }
    }
}
