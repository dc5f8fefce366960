//! The register-blocked product at the heart of both convolutions: an `mr × NR` tile of
//! outputs (mr ≤ [`MR`] output channels, [`NR`] consecutive texels of one row)
//!
//! ```text
//! tile[r][t] = Σ_k a[k · mr + r] · planes[base + offsets[k] + t]
//! ```
//!
//! with `a` a block of packed weights (`[K, mr]`, k-major) and `offsets` the indirection of
//! the convolution (where tap k of texel 0 lies in the zero-padded planes; texel t is t further
//! along the row). The B operand is read straight from the planes, never packed: each of its
//! K rows is NR contiguous floats. The AVX2 tile keeps 2·mr accumulators (12 for mr = 6) in
//! registers, one broadcast weight and two loads per k.

use crate::isa::{Isa, IsaLevel};

/// Texels per tile (two 8-lane registers).
pub const NR: usize = 16;
/// Output channels per tile, at most.
pub const MR: usize = 6;

/// One tile of outputs, `[MR][NR]` (rows beyond the block's `mr` untouched).
pub type Tile = [[f32; NR]; MR];

/// The indirection of one convolution: tap offsets and their range, checked once per tile.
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
}

/// Computes the tile at `base` for a weight block `a: [K, mr]` (K = `taps.offsets.len()`).
///
/// # Panics
/// When `mr` is not in `1..=MR`, `a` is shorter than `K · mr`, or a tap would read outside
/// `planes` (`base + min < 0` or `base + max + NR > planes.len()`): the convolution layers
/// guarantee neither happens.
pub fn tile(
    isa: Isa,
    mr: usize,
    a: &[f32],
    planes: &[f32],
    base: usize,
    taps: &Taps,
    out: &mut Tile,
) {
    let k = taps.offsets.len();
    assert!((1..=MR).contains(&mr) && a.len() >= k * mr, "weight block");
    let lo = base as isize + taps.min;
    let hi = base as isize + taps.max + NR as isize;
    assert!(
        lo >= 0 && hi <= planes.len() as isize,
        "tap outside the planes"
    );
    match isa.level() {
        #[cfg(target_arch = "x86_64")]
        IsaLevel::Avx2 => {
            // SAFETY: an `Isa` at AVX2 exists only where the CPU runs AVX2 and FMA; every read
            // `planes[base + offsets[k] + t]`, t < NR, lies in `lo..hi`, inside `planes`
            // (checked above), and `a` holds K · mr values.
            unsafe { avx2::dispatch(mr, a, planes.as_ptr().add(base), &taps.offsets, out) }
        }
        _ => portable_dispatch(mr, a, planes, base, &taps.offsets, out),
    }
}

fn portable_dispatch(
    mr: usize,
    a: &[f32],
    planes: &[f32],
    base: usize,
    offs: &[isize],
    out: &mut Tile,
) {
    match mr {
        1 => portable::<1>(a, planes, base, offs, out),
        2 => portable::<2>(a, planes, base, offs, out),
        3 => portable::<3>(a, planes, base, offs, out),
        4 => portable::<4>(a, planes, base, offs, out),
        5 => portable::<5>(a, planes, base, offs, out),
        _ => portable::<6>(a, planes, base, offs, out),
    }
}

fn portable<const R: usize>(
    a: &[f32],
    planes: &[f32],
    base: usize,
    offs: &[isize],
    out: &mut Tile,
) {
    let mut acc = [[0f32; NR]; R];
    for (ak, &off) in a.chunks_exact(R).zip(offs) {
        let start = (base as isize + off) as usize;
        let b: &[f32; NR] = planes[start..start + NR].try_into().expect("NR values");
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
    use super::{Tile, NR};
    use std::arch::x86_64::*;

    /// # Safety
    /// The CPU runs AVX2 and FMA; `b.offset(offs[k]) .. + NR` is readable for every k, and `a`
    /// holds `offs.len() · mr` values.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn dispatch(
        mr: usize,
        a: &[f32],
        b: *const f32,
        offs: &[isize],
        out: &mut Tile,
    ) {
        // SAFETY: the caller's contract, passed on.
        unsafe {
            match mr {
                1 => kernel::<1>(a, b, offs, out),
                2 => kernel::<2>(a, b, offs, out),
                3 => kernel::<3>(a, b, offs, out),
                4 => kernel::<4>(a, b, offs, out),
                5 => kernel::<5>(a, b, offs, out),
                _ => kernel::<6>(a, b, offs, out),
            }
        }
    }

    /// # Safety
    /// As [`dispatch`], with `mr = R`.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn kernel<const R: usize>(a: &[f32], b: *const f32, offs: &[isize], out: &mut Tile) {
        let mut lo = [_mm256_setzero_ps(); R];
        let mut hi = [_mm256_setzero_ps(); R];
        let a = a.as_ptr();
        for (k, &off) in offs.iter().enumerate() {
            // SAFETY: `b + off .. + NR` is readable (the caller's contract); `a` holds
            // `offs.len() · R` values, so `a + k·R + r` for r < R is in bounds.
            unsafe {
                let p = b.offset(off);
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
            let row = out[r].as_mut_ptr();
            // SAFETY: each row of `out` holds NR = 16 floats.
            unsafe {
                _mm256_storeu_ps(row, lo[r]);
                _mm256_storeu_ps(row.add(8), hi[r]);
            }
        }
        debug_assert_eq!(NR, 16);
    }
}
