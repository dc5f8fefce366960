//! The register-blocked product at the heart of both convolutions: an `mr × NR` tile of
//! outputs (mr ≤ [`MR`] output channels, [`NR`] consecutive texels of one row) accumulates
//!
//! ```text
//! acc[r][t] += Σ_k a[k · mr + r] · B[k][t]
//! ```
//!
//! with `a` a block of packed weights (`[K, mr]`, k-major) and B's K rows of NR contiguous
//! texels ([`Rows`]) either copied into a panel (`[K, NR]`, [`Taps::gather`], once for all the
//! blocks of output channels that read them) or read straight from the convolution's planes
//! through its tap offsets (for layers with one block of output channels, where a copy would
//! cost as much as the product). The AVX2 tile keeps 2·mr accumulators (12 for mr = 6) in
//! registers: one broadcast weight and two loads per k.

use crate::isa::{Isa, IsaLevel};

/// Texels per tile (two 8-lane registers).
pub const NR: usize = 16;
/// Output channels per tile, at most.
pub const MR: usize = 6;

/// The indirection of one convolution: tap offsets and their range.
#[derive(Clone, Debug)]
pub struct Taps {
    /// `offsets[k]`: where tap k of texel 0 lies, relative to the tile's base index.
    pub offsets: Vec<isize>,
    /// The smallest offset.
    pub min: isize,
    /// The largest offset.
    pub max: isize,
}

impl Taps {
    /// The taps `offsets` with their range.
    pub fn new(offsets: Vec<isize>) -> Taps {
        let min = offsets.iter().copied().min().unwrap_or(0);
        let max = offsets.iter().copied().max().unwrap_or(0);
        Taps { offsets, min, max }
    }

    /// Checks that every tap of the tile at `base` lies inside `planes`.
    fn check(&self, planes: &[f32], base: usize) {
        let lo = base as isize + self.min;
        let hi = base as isize + self.max + NR as isize;
        assert!(
            lo >= 0 && hi <= planes.len() as isize,
            "tap outside the planes"
        );
    }

    /// `panel[k · NR + t] = planes[base + offsets[k0 + k] + t]` for `k < panel.len() / NR`.
    ///
    /// # Panics
    /// When a tap would read outside `planes` (`base + min < 0` or `base + max + NR >
    /// planes.len()`) or the range passes the taps: the convolution layers guarantee neither.
    pub fn gather(&self, isa: Isa, planes: &[f32], base: usize, k0: usize, panel: &mut [f32]) {
        self.check(planes, base);
        let offsets = &self.offsets[k0..k0 + panel.len() / NR];
        match isa.level() {
            #[cfg(target_arch = "x86_64")]
            IsaLevel::Avx2 => {
                // SAFETY: AVX2 runs (the `Isa`); every row read lies inside `planes` (checked).
                unsafe { avx2::gather(planes.as_ptr().add(base), offsets, panel) }
            }
            _ => {
                for (row, &off) in panel.chunks_exact_mut(NR).zip(offsets) {
                    let start = (base as isize + off) as usize;
                    row.copy_from_slice(&planes[start..start + NR]);
                }
            }
        }
    }
}

/// The K rows of B of one tile.
#[derive(Clone, Copy, Debug)]
pub enum Rows<'a> {
    /// A panel `[K, NR]`.
    Panel(&'a [f32]),
    /// Taps `k0..k1` of `taps` at `base` in `planes`: row k is
    /// `planes[base + offsets[k0 + k] ..][..NR]`.
    Planes {
        /// The zero-padded planes.
        planes: &'a [f32],
        /// Index of the tile's texel 0 (its taps at offset 0).
        base: usize,
        /// The indirection.
        taps: &'a Taps,
        /// First tap.
        k0: usize,
        /// End of the taps.
        k1: usize,
    },
}

impl Rows<'_> {
    /// K.
    pub fn len(&self) -> usize {
        match self {
            Rows::Panel(p) => p.len() / NR,
            Rows::Planes { k0, k1, .. } => k1 - k0,
        }
    }

    /// Whether K = 0.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// `acc[r] += Σ_k a[k · mr + r] · B[k]` for r < mr, k < K = `rows.len()` (see the module
/// docs).
///
/// # Panics
/// When `mr` is not in `1..=MR`, `a` does not hold `K · mr` values, `acc` has fewer than `mr`
/// rows, or a row of B lies outside its slice.
pub fn accumulate(isa: Isa, mr: usize, a: &[f32], rows: Rows<'_>, acc: &mut [[f32; NR]]) {
    let k = rows.len();
    assert!(
        (1..=MR).contains(&mr) && a.len() == k * mr && acc.len() >= mr,
        "tile operands"
    );
    let acc = &mut acc[..mr];
    if let Rows::Planes {
        planes, base, taps, ..
    } = rows
    {
        taps.check(planes, base);
    }
    match isa.level() {
        #[cfg(target_arch = "x86_64")]
        IsaLevel::Avx2 => {
            // SAFETY: an `Isa` at AVX2 exists only where the CPU runs AVX2 and FMA; the operand
            // sizes and the rows' bounds are checked above.
            unsafe {
                match rows {
                    Rows::Panel(p) => avx2::dispatch(mr, a, avx2::Panel(p.as_ptr()), acc),
                    Rows::Planes {
                        planes,
                        base,
                        taps,
                        k0,
                        ..
                    } => {
                        let src =
                            avx2::Indirect(planes.as_ptr().add(base), taps.offsets[k0..].as_ptr());
                        avx2::dispatch(mr, a, src, acc)
                    }
                }
            }
        }
        _ => {
            let row = |k: usize| -> &[f32] {
                match rows {
                    Rows::Panel(p) => &p[k * NR..][..NR],
                    Rows::Planes {
                        planes,
                        base,
                        taps,
                        k0,
                        ..
                    } => &planes[(base as isize + taps.offsets[k0 + k]) as usize..][..NR],
                }
            };
            match mr {
                1 => portable::<1>(a, k, row, acc),
                2 => portable::<2>(a, k, row, acc),
                3 => portable::<3>(a, k, row, acc),
                4 => portable::<4>(a, k, row, acc),
                5 => portable::<5>(a, k, row, acc),
                _ => portable::<6>(a, k, row, acc),
            }
        }
    }
}

fn portable<'a, const R: usize>(
    a: &[f32],
    k: usize,
    row: impl Fn(usize) -> &'a [f32],
    out: &mut [[f32; NR]],
) {
    let mut acc = [[0f32; NR]; R];
    acc.copy_from_slice(&out[..R]);
    for (kk, ak) in a.chunks_exact(R).enumerate().take(k) {
        let b: &[f32; NR] = row(kk).try_into().expect("NR values");
        for (row, &w) in acc.iter_mut().zip(ak) {
            for (o, &x) in row.iter_mut().zip(b) {
                *o += w * x;
            }
        }
    }
    out[..R].copy_from_slice(&acc);
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::NR;
    use std::arch::x86_64::*;

    /// Where row k of B starts.
    pub(super) trait Source: Copy {
        /// # Safety
        /// `k` is below the K the source was made for.
        unsafe fn row(self, k: usize) -> *const f32;
    }

    /// A panel `[K, NR]`.
    #[derive(Clone, Copy)]
    pub(super) struct Panel(pub *const f32);

    impl Source for Panel {
        #[inline(always)]
        unsafe fn row(self, k: usize) -> *const f32 {
            // SAFETY: row k < K of the panel (the caller's contract).
            unsafe { self.0.add(k * NR) }
        }
    }

    /// Row k at `base + offsets[k]`.
    #[derive(Clone, Copy)]
    pub(super) struct Indirect(pub *const f32, pub *const isize);

    impl Source for Indirect {
        #[inline(always)]
        unsafe fn row(self, k: usize) -> *const f32 {
            // SAFETY: offset k < K exists, and the row it names lies inside the planes (the
            // caller's contract).
            unsafe { self.0.offset(*self.1.add(k)) }
        }
    }

    /// `panel[k · NR ..][..NR] = base[offsets[k] ..][..NR]`.
    ///
    /// # Safety
    /// The CPU runs AVX2; every `base + offsets[k] .. + NR` is readable; `panel` holds
    /// `offsets.len() · NR` values (it may hold more).
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn gather(base: *const f32, offsets: &[isize], panel: &mut [f32]) {
        assert!(panel.len() >= offsets.len() * NR, "panel");
        let dst = panel.as_mut_ptr();
        for (k, &off) in offsets.iter().enumerate() {
            // SAFETY: the source row is readable (the caller's contract), the panel row is in
            // bounds (checked).
            unsafe {
                let s = base.offset(off);
                let d = dst.add(k * NR);
                _mm256_storeu_ps(d, _mm256_loadu_ps(s));
                _mm256_storeu_ps(d.add(8), _mm256_loadu_ps(s.add(8)));
            }
        }
    }

    /// # Safety
    /// The CPU runs AVX2 and FMA; `a` holds `K · mr` values for the K rows `src` yields, and
    /// `acc` `mr` rows.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn dispatch(mr: usize, a: &[f32], src: impl Source, acc: &mut [[f32; NR]]) {
        // SAFETY: the caller's contract, passed on.
        unsafe {
            match mr {
                1 => kernel::<1>(a, src, acc),
                2 => kernel::<2>(a, src, acc),
                3 => kernel::<3>(a, src, acc),
                4 => kernel::<4>(a, src, acc),
                5 => kernel::<5>(a, src, acc),
                _ => kernel::<6>(a, src, acc),
            }
        }
    }

    /// # Safety
    /// As [`dispatch`], with `mr = R` and K = `a.len() / R`.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn kernel<const R: usize>(a: &[f32], src: impl Source, acc: &mut [[f32; NR]]) {
        const { assert!(NR == 16) };
        let mut lo = [_mm256_setzero_ps(); R];
        let mut hi = [_mm256_setzero_ps(); R];
        for r in 0..R {
            let row = acc[r].as_ptr();
            // SAFETY: each row of `acc` holds NR = 16 floats (and `acc` has R rows, the
            // caller's contract).
            unsafe {
                lo[r] = _mm256_loadu_ps(row);
                hi[r] = _mm256_loadu_ps(row.add(8));
            }
        }
        let (k_len, a) = (a.len() / R, a.as_ptr());
        for k in 0..k_len {
            // SAFETY: k < K, so row k of `src` holds NR readable floats and `a + k·R + r`,
            // r < R, is in bounds (the caller's contract).
            unsafe {
                let p = src.row(k);
                let b0 = _mm256_loadu_ps(p);
                let b1 = _mm256_loadu_ps(p.add(8));
                let ak = a.add(k * R);
                for r in 0..R {
                    let w = _mm256_broadcast_ss(&*ak.add(r));
                    lo[r] = _mm256_fmadd_ps(w, b0, lo[r]);
                    hi[r] = _mm256_fmadd_ps(w, b1, hi[r]);
                }
            }
        }
        for r in 0..R {
            let row = acc[r].as_mut_ptr();
            // SAFETY: as for the loads.
            unsafe {
                _mm256_storeu_ps(row, lo[r]);
                _mm256_storeu_ps(row.add(8), hi[r]);
            }
        }
    }
}
