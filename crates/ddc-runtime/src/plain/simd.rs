//! The inner loops of [`super::PlainSagcn`], written so that the compiler vectorises them.
//! [`super::isa`] compiles them three times (baseline, AVX2 + FMA, AVX-512) and picks one at
//! run time.
//!
//! Layouts (batch 1, row-major): activations `[N, H]`, kernels `[N, H, H']` (row l holds K_lᵀ,
//! as in `ddc_learn::sagc::kernel`), biases `[N, H']`.

use ddc_learn::sagc::SagcGraph;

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
#[derive(Clone, Copy, Debug, PartialEq)]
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

/// e^x for x ≤ 0 (clamped at −87): Cephes' polynomial after a Cody–Waite reduction, relative
/// error ~2e-7, branch-free so that rows of it vectorise (libm's `expf` does not).
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.clamp(-87.0, 0.0);
    let n = (x * LOG2E + 0.5).floor();
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 5e-1;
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

/// h[r] = K_lᵀ pre(x[l]) for the rows l = `first + r` covered by `h: [rows, H']`.
/// `FI`/`FO` are the feature counts when known at compile time (0: use `fin`/`fout`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn product<const FI: usize, const FO: usize, W: Elem>(
    first: usize,
    fin: usize,
    fout: usize,
    x: &[f32],
    w: &[W],
    pre: Option<&PreAct>,
    h: &mut [f32],
) {
    let fi = if FI > 0 { FI } else { fin };
    let fo = if FO > 0 { FO } else { fout };
    let mut t = [0f32; CHUNK];
    for (r, hrow) in h.chunks_exact_mut(fo).enumerate() {
        let l = first + r;
        let xrow = &x[l * fi..(l + 1) * fi];
        let wl = &w[l * fi * fo..(l + 1) * fi * fo];
        let hrow = &mut hrow[..fo];
        hrow.fill(0.0);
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
                for (y, wv) in hrow.iter_mut().zip(wrow) {
                    *y += ti * wv.f();
                }
            }
        }
    }
}

/// y[r] (=, or += when `add`) b_k + Σ_l a_kl h[l] for the rows k = `first + r` of `y`.
#[inline(always)]
pub(crate) fn mix<const FO: usize>(
    first: usize,
    fout: usize,
    graph: &SagcGraph,
    bias: &[f32],
    h: &[f32],
    y: &mut [f32],
    add: bool,
) {
    let fo = if FO > 0 { FO } else { fout };
    for (r, yrow) in y.chunks_exact_mut(fo).enumerate() {
        let k = first + r;
        let yrow = &mut yrow[..fo];
        let b = &bias[k * fo..(k + 1) * fo];
        if add {
            yrow.iter_mut().zip(b).for_each(|(o, v)| *o += v);
        } else {
            yrow.copy_from_slice(b);
        }
        let (nb, a) = graph.row(k);
        for (&l, &akl) in nb.iter().zip(a) {
            let l = l as usize;
            let hrow = &h[l * fo..(l + 1) * fo];
            for (o, v) in yrow.iter_mut().zip(hrow) {
                *o += akl * v;
            }
        }
    }
}
