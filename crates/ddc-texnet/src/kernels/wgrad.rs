//! The weight gradient of a down convolution (the training backward; the runtime never
//! needs it):
//!
//! ```text
//! dW[m, k] (+)= Σ_n G[m, n] · B[k, n]
//! ```
//!
//! with G the output gradient `[C_out, H·H]`, B the convolution's taps over its input (row k
//! of texel n = (j, i) at `planes[(j+1)·pad + i + 1 + offsets[k]]`, see [`super::conv`]), and
//! dW `[C_out, K]` in the weight's own order (K = C_in·16, `[C_out, C_in, 4, 4]`). The same
//! function gives a transposed convolution's weight gradient (see
//! [`super::ConvLayer::weight_grad`]). Blocks of [`MW`] × [`KW`] sums live in registers (12
//! accumulators of 8 texels each) while the texels stream past; the blocks of output channels
//! run in parallel, each writing its own rows of dW.

use rayon::prelude::*;

use super::gemm::Taps;
use crate::isa::{Isa, IsaLevel};

/// Output channels per register block.
pub const MW: usize = 3;
/// Taps per register block (K = 16·C_in is a multiple of it).
pub const KW: usize = 4;

/// The geometry the kernel reads B through.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Planes<'a> {
    /// The zero-padded planes holding the input.
    pub planes: &'a [f32],
    /// The convolution's taps (K of them).
    pub taps: &'a Taps,
    /// Padded plane side (grid + 2).
    pub pad: usize,
    /// Side of the output grid.
    pub grid: usize,
}

/// `dw (+)= G · Bᵀ` (see the module docs); `accumulate` adds to `dw` instead of overwriting.
///
/// # Panics
/// When the sizes do not fit (`grad_out: [M, grid²]`, `dw: [M, K]`) or a tap would read outside
/// the planes: the convolution layer guarantees neither.
pub(crate) fn weight_grad(
    isa: Isa,
    p: Planes<'_>,
    grad_out: &[f32],
    dw: &mut [f32],
    accumulate: bool,
) {
    let (k, n) = (p.taps.offsets.len(), p.grid * p.grid);
    assert!(
        k.is_multiple_of(KW) && n > 0 && grad_out.len().is_multiple_of(n),
        "weight gradient sizes"
    );
    let m = grad_out.len() / n;
    assert_eq!(dw.len(), m * k, "weight gradient sizes");
    // Every texel's taps lie in the planes: texel (0, 0) at the lowest, (grid−1, grid−1) at
    // the highest base.
    let lo = (p.pad + 1) as isize + p.taps.min;
    let hi = ((p.grid * p.pad + 1 + p.grid) as isize) + p.taps.max;
    assert!(
        lo >= 0 && hi <= p.planes.len() as isize,
        "tap outside the planes"
    );
    let vector = isa.level() == IsaLevel::Avx2 && p.grid.is_multiple_of(8);
    dw.par_chunks_mut(MW * k)
        .zip(grad_out.par_chunks(MW * n))
        .for_each(|(dw, g)| {
            let rows = g.len() / n;
            for k0 in (0..k).step_by(KW) {
                let mut sums = [[0f32; KW]; MW];
                #[cfg(target_arch = "x86_64")]
                if vector {
                    // SAFETY: AVX2 and FMA run (the `Isa`); `g` holds `rows` rows of n values and
                    // every tap read lies inside the planes (checked above), grid a multiple of 8.
                    unsafe { avx2::block(rows, p, g, k0, &mut sums) };
                } else {
                    portable(rows, p, g, k0, &mut sums);
                }
                #[cfg(not(target_arch = "x86_64"))]
                portable(rows, p, g, k0, &mut sums);
                for (r, s) in sums[..rows].iter().enumerate() {
                    let dst = &mut dw[r * k + k0..r * k + k0 + KW];
                    for (d, &v) in dst.iter_mut().zip(s) {
                        *d = if accumulate { *d + v } else { v };
                    }
                }
            }
        });
}

/// The portable loop of one block (any grid).
fn portable(rows: usize, p: Planes<'_>, g: &[f32], k0: usize, sums: &mut [[f32; KW]; MW]) {
    let n = p.grid * p.grid;
    let offsets = &p.taps.offsets[k0..k0 + KW];
    for j in 0..p.grid {
        let base = (j + 1) * p.pad + 1;
        for (r, sum) in sums[..rows].iter_mut().enumerate() {
            let grow = &g[r * n + j * p.grid..][..p.grid];
            for (s, &off) in sum.iter_mut().zip(offsets) {
                let start = (base as isize + off) as usize;
                let b = &p.planes[start..start + p.grid];
                *s += grow.iter().zip(b).map(|(x, y)| x * y).sum::<f32>();
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Planes, KW, MW};
    use std::arch::x86_64::*;

    /// # Safety
    /// The CPU runs AVX2 and FMA; `rows ≤ MW`, `g` holds `rows · grid²` values, `grid` is a
    /// multiple of 8 and every tap `k0..k0 + KW` of every texel lies inside the planes.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn block(
        rows: usize,
        p: Planes<'_>,
        g: &[f32],
        k0: usize,
        sums: &mut [[f32; KW]; MW],
    ) {
        // SAFETY: the caller's contract, passed on.
        unsafe {
            match rows {
                1 => kernel::<1>(p, g, k0, sums),
                2 => kernel::<2>(p, g, k0, sums),
                _ => kernel::<3>(p, g, k0, sums),
            }
        }
    }

    /// # Safety
    /// As [`block`], with `rows = R`.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn kernel<const R: usize>(
        p: Planes<'_>,
        g: &[f32],
        k0: usize,
        sums: &mut [[f32; KW]; MW],
    ) {
        let n = p.grid * p.grid;
        let mut acc = [[_mm256_setzero_ps(); KW]; R];
        let offsets: [isize; KW] = std::array::from_fn(|s| p.taps.offsets[k0 + s]);
        let (planes, gp) = (p.planes.as_ptr(), g.as_ptr());
        for j in 0..p.grid {
            let base = ((j + 1) * p.pad + 1) as isize;
            for i in (0..p.grid).step_by(8) {
                // SAFETY: texel (j, i..i+8) of every row r < R is inside `g`, and its taps are
                // inside the planes (the caller's contract).
                unsafe {
                    let b: [__m256; KW] = std::array::from_fn(|s| {
                        _mm256_loadu_ps(planes.offset(base + i as isize + offsets[s]))
                    });
                    for (r, acc) in acc.iter_mut().enumerate() {
                        let gv = _mm256_loadu_ps(gp.add(r * n + j * p.grid + i));
                        for (a, &bv) in acc.iter_mut().zip(&b) {
                            *a = _mm256_fmadd_ps(gv, bv, *a);
                        }
                    }
                }
            }
        }
        for (sum, acc) in sums.iter_mut().zip(&acc) {
            for (s, &a) in sum.iter_mut().zip(acc) {
                let mut lanes = [0f32; 8];
                // SAFETY: `lanes` holds 8 floats.
                unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), a) };
                *s = lanes.iter().sum();
            }
        }
    }
}
