//! The output layers of one frame (B = 1, 16 → H' with H' ≤ 8: DeltaNet's 3 displacements,
//! EGNet's 6 rotation and translation values) on AVX2 + FMA.
//!
//! With one frame a 3- or 6-feature row is a fraction of a vector, and the generic loops summed
//! it lane by lane over every neighbour: the output layer took ~17 % of a paper-scale DeltaNet
//! frame on one thread against ~6 % for a 16-wide layer. Here each node's kernel is stored
//! padded to P = 4 or 8 outputs ([`padded_kernels`], zeros past H'), so a node's product is 16
//! broadcast multiply-adds of one P-lane register, its P-lane row goes to a scratch of rows of
//! P, and the neighbour sum is one multiply-add per neighbour. Only the H' real outputs are
//! written.

use std::arch::x86_64::*;

use super::avx2::{Load8, Pre};
use super::layer::rows;
use super::simd::{Bf16, Elem, PreAct};
use crate::{SagcGraph, SagcTopology};

/// Output lanes a kernel of `fout` outputs is padded to (`None`: not a narrow layer).
pub(crate) fn lanes(fout: usize) -> Option<usize> {
    match fout {
        1..=4 => Some(4),
        5..=8 => Some(8),
        _ => None,
    }
}

/// Kernels `[N, 16, H']` padded to `[N, 16, P]` (zeros past H'), P = [`lanes`]`(H')`.
pub(crate) fn padded_kernels<W: Elem + Default>(w: &[W], nodes: usize, fout: usize) -> Vec<W> {
    let p = lanes(fout).unwrap_or(fout);
    let mut out = vec![W::default(); nodes * 16 * p];
    for (dst, src) in out.chunks_exact_mut(p).zip(w.chunks_exact(fout)) {
        dst[..fout].copy_from_slice(src);
    }
    out
}

/// P-lane registers: 4 lanes (SSE) or 8 (AVX).
///
/// # Safety
/// Every method needs AVX2 and FMA; the pointer ones P readable (or writable) values.
trait Lanes: Copy {
    const P: usize;
    unsafe fn zero() -> Self;
    unsafe fn splat(p: *const f32) -> Self;
    unsafe fn load(p: *const f32) -> Self;
    unsafe fn weights<W: Load8 + Load4>(p: *const W) -> Self;
    unsafe fn fma(a: Self, b: Self, c: Self) -> Self;
    unsafe fn add(a: Self, b: Self) -> Self;
    unsafe fn store(self, p: *mut f32);
}

/// A stored weight type the 4-lane kernels widen 4 at a time.
pub(crate) trait Load4: Copy {
    /// Loads 4 consecutive weights at `p` as f32.
    ///
    /// # Safety
    /// `p .. p + 4` must be readable.
    unsafe fn load4(p: *const Self) -> __m128;
}

impl Load4 for f32 {
    #[inline(always)]
    unsafe fn load4(p: *const f32) -> __m128 {
        // SAFETY: the caller's contract.
        unsafe { _mm_loadu_ps(p) }
    }
}

impl Load4 for Bf16 {
    #[inline(always)]
    unsafe fn load4(p: *const Bf16) -> __m128 {
        // SAFETY: 4 `Bf16` are the 8 bytes of one 64-bit load; SSE4.1 comes with AVX2.
        unsafe {
            let raw = _mm_loadl_epi64(p as *const __m128i);
            _mm_castsi128_ps(_mm_slli_epi32(_mm_cvtepu16_epi32(raw), 16))
        }
    }
}

// SAFETY (both impls): register arithmetic, and loads and stores of P values at pointers the
// callers guarantee; AVX2 and FMA are every caller's contract.
impl Lanes for __m128 {
    const P: usize = 4;
    #[inline(always)]
    unsafe fn zero() -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm_setzero_ps() }
    }
    #[inline(always)]
    unsafe fn splat(p: *const f32) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm_broadcast_ss(&*p) }
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm_loadu_ps(p) }
    }
    #[inline(always)]
    unsafe fn weights<W: Load8 + Load4>(p: *const W) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { W::load4(p) }
    }
    #[inline(always)]
    unsafe fn fma(a: Self, b: Self, c: Self) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn add(a: Self, b: Self) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f32) {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm_storeu_ps(p, self) }
    }
}

impl Lanes for __m256 {
    const P: usize = 8;
    #[inline(always)]
    unsafe fn zero() -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm256_setzero_ps() }
    }
    #[inline(always)]
    unsafe fn splat(p: *const f32) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm256_broadcast_ss(&*p) }
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm256_loadu_ps(p) }
    }
    #[inline(always)]
    unsafe fn weights<W: Load8 + Load4>(p: *const W) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { W::load8(p) }
    }
    #[inline(always)]
    unsafe fn fma(a: Self, b: Self, c: Self) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm256_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn add(a: Self, b: Self) -> Self {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm256_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f32) {
        // SAFETY: the trait's contract (AVX2 and FMA, P values at the pointers).
        unsafe { _mm256_storeu_ps(p, self) }
    }
}

/// One frame through a narrow output layer: `y[k] (=, or += when add) b_k + Σ_l a_kl ·
/// K_lᵀ pre(x_l)` for every node, `x: [N, 16]`, padded kernels `wp: [N, 16, P]`, `h` scratch
/// of `[N, P]`, `y: [N, H']`. Two passes over the nodes (products, then sums), each split over
/// rayon's threads as the other layers' passes are.
///
/// # Safety
/// AVX2 and FMA must be available; `fout ≤ P`, `wp.len() ≥ N·16·P`, `x.len() ≥ 16N`,
/// `h.len() ≥ N·P`, `y.len() ≥ N·fout`, `bias.len() ≥ N·fout`; `topology` sparse and
/// validated (every neighbour id < N).
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn output_layer<W: Load8 + Load4 + Sync>(
    fout: usize,
    topology: &SagcTopology,
    x: &[f32],
    wp: &[W],
    pre: Option<&PreAct>,
    bias: &[f32],
    h: &mut [f32],
    y: &mut [f32],
    add: bool,
) {
    let Some(graph) = topology.graph() else {
        return;
    };
    let Some(p) = lanes(fout) else {
        debug_assert!(false, "not a narrow layer: {fout} outputs");
        return;
    };
    let n = graph.num_nodes();
    assert!(wp.len() >= n * 16 * p && x.len() >= n * 16);
    assert!(h.len() >= n * p && y.len() >= n * fout && bias.len() >= n * fout);
    let h = &mut h[..n * p];
    rows(n, p, 16 * p, h, |first, chunk| {
        // SAFETY: the caller's contract; the chunk's nodes are `first ..` of N.
        unsafe {
            if p == 4 {
                products::<__m128, W>(first, x, wp, pre, chunk)
            } else {
                products::<__m256, W>(first, x, wp, pre, chunk)
            }
        }
    });
    let h = &*h;
    let y = &mut y[..n * fout];
    rows(n, fout, graph.nnz() / n.max(1) * p, y, |first, chunk| {
        // SAFETY: as above.
        unsafe {
            if p == 4 {
                sums::<__m128>(first, fout, graph, h, bias, chunk, add)
            } else {
                sums::<__m256>(first, fout, graph, h, bias, chunk, add)
            }
        }
    });
}

/// h[r] = K_lᵀ pre(x_l) for the nodes l = `first + r` of `h: [rows, P]`.
///
/// # Safety
/// AVX2 and FMA; x rows and padded kernels of those nodes in bounds (see [`output_layer`]).
#[target_feature(enable = "avx2,fma")]
unsafe fn products<L: Lanes, W: Load8 + Load4>(
    first: usize,
    x: &[f32],
    wp: &[W],
    pre: Option<&PreAct>,
    h: &mut [f32],
) {
    let p = L::P;
    // SAFETY: node l < N reads x row l (16 values) and kernel l (16·P values), in bounds by
    // `output_layer`'s assertions; `t` holds the 16 values `row` writes.
    unsafe {
        let pre = Pre::new(pre);
        let mut t = [0f32; 16];
        for (r, out) in h.chunks_exact_mut(p).enumerate() {
            let l = first + r;
            pre.row(x.as_ptr().add(l * 16), t.as_mut_ptr());
            let w = wp.as_ptr().add(l * 16 * p);
            let mut acc = [L::zero(); 2];
            for i in (0..16).step_by(2) {
                acc[0] = L::fma(L::splat(&t[i]), L::weights(w.add(i * p)), acc[0]);
                acc[1] = L::fma(L::splat(&t[i + 1]), L::weights(w.add((i + 1) * p)), acc[1]);
            }
            L::add(acc[0], acc[1]).store(out.as_mut_ptr());
        }
    }
}

/// y[r] (=, or += when `add`) b_k + Σ_l a_kl h[l] for the nodes k = `first + r` of
/// `y: [rows, fout]`, two partial sums over alternate neighbours.
///
/// # Safety
/// AVX2 and FMA; `graph` validated with N rows of `h: [N, P]`; bias rows in bounds.
#[target_feature(enable = "avx2,fma")]
unsafe fn sums<L: Lanes>(
    first: usize,
    fout: usize,
    graph: &SagcGraph,
    h: &[f32],
    bias: &[f32],
    y: &mut [f32],
    add: bool,
) {
    let p = L::P;
    // SAFETY: every neighbour id is < N (a validated graph) and h holds N·P values.
    unsafe {
        let mut o = [0f32; 8];
        for (r, out) in y.chunks_exact_mut(fout).enumerate() {
            let k = first + r;
            let (nb, a) = graph.row(k);
            let mut acc = [L::zero(); 2];
            let pairs = nb.len() / 2;
            for q in 0..pairs {
                let (l0, l1) = (*nb.get_unchecked(2 * q), *nb.get_unchecked(2 * q + 1));
                let v0 = L::load(h.as_ptr().add(l0 as usize * p));
                let v1 = L::load(h.as_ptr().add(l1 as usize * p));
                acc[0] = L::fma(L::splat(a.get_unchecked(2 * q)), v0, acc[0]);
                acc[1] = L::fma(L::splat(a.get_unchecked(2 * q + 1)), v1, acc[1]);
            }
            if nb.len() % 2 == 1 {
                let q = nb.len() - 1;
                let v = L::load(h.as_ptr().add(*nb.get_unchecked(q) as usize * p));
                acc[0] = L::fma(L::splat(a.get_unchecked(q)), v, acc[0]);
            }
            L::add(acc[0], acc[1]).store(o.as_mut_ptr());
            let b = &bias[k * fout..(k + 1) * fout];
            for ((dst, s), bv) in out.iter_mut().zip(&o).zip(b) {
                *dst = if add { *dst + bv + s } else { bv + s };
            }
        }
    }
}
