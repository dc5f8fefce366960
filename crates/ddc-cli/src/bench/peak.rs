//! The machine's measured limits beside which `ddc bench geometry` states its figures: the
//! FMA peak (multiply-adds per second on every rayon thread, in registers) and the CPU's
//! model name.

use std::time::Instant;

use ddc_runtime::IsaLevel;
use rayon::prelude::*;

/// Independent FMA chains per thread: enough to cover the FMA latency on both ports.
const CHAINS: usize = 12;

/// Multiply-adds per second at `level` (AVX2 + FMA: 8 lanes, AVX-512: 16 lanes; the portable
/// level: scalar `mul_add`) on all rayon threads at once, best of three passes of `iters`
/// iterations per thread.
pub fn fma_peak(level: IsaLevel, iters: usize) -> f64 {
    let threads = rayon::current_num_threads().max(1);
    let mut best = 0f64;
    for _ in 0..3 {
        let t = Instant::now();
        let lanes: usize = (0..threads)
            .into_par_iter()
            .map(|i| chains(level, iters, i as f32))
            .sum();
        let secs = t.elapsed().as_secs_f64();
        best = best.max((lanes * CHAINS * iters) as f64 / secs);
    }
    best
}

/// Runs the chains on one thread; returns the lanes per FMA.
fn chains(level: IsaLevel, iters: usize, seed: f32) -> usize {
    #[cfg(target_arch = "x86_64")]
    match level {
        IsaLevel::Avx512 | IsaLevel::Amx if ddc_sagc::Isa::new(IsaLevel::Avx512).is_some() => {
            // SAFETY: `Isa::new` is `Some` only where the CPU has the level (AVX-512 F
            // included).
            return unsafe { x86::chains512(iters, seed) };
        }
        IsaLevel::Avx2 | IsaLevel::Avx512 | IsaLevel::Amx
            if ddc_sagc::Isa::new(IsaLevel::Avx2).is_some() =>
        {
            // SAFETY: as above, AVX2 and FMA.
            return unsafe { x86::chains256(iters, seed) };
        }
        _ => {}
    }
    let _ = level;
    let mut acc = [seed; CHAINS];
    for _ in 0..iters {
        for a in acc.iter_mut() {
            *a = a.mul_add(0.999_999, 1e-7);
        }
    }
    std::hint::black_box(acc);
    1
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::CHAINS;
    use std::arch::x86_64::*;

    /// # Safety
    /// AVX2 and FMA must be available.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn chains256(iters: usize, seed: f32) -> usize {
        let (m, c) = (_mm256_set1_ps(0.999_999), _mm256_set1_ps(1e-7));
        let mut acc = [_mm256_set1_ps(seed); CHAINS];
        for _ in 0..iters {
            for a in acc.iter_mut() {
                *a = _mm256_fmadd_ps(*a, m, c);
            }
        }
        std::hint::black_box(acc);
        8
    }

    /// # Safety
    /// AVX-512 F must be available.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn chains512(iters: usize, seed: f32) -> usize {
        let (m, c) = (_mm512_set1_ps(0.999_999), _mm512_set1_ps(1e-7));
        let mut acc = [_mm512_set1_ps(seed); CHAINS];
        for _ in 0..iters {
            for a in acc.iter_mut() {
                *a = _mm512_fmadd_ps(*a, m, c);
            }
        }
        std::hint::black_box(acc);
        16
    }
}

/// The CPU's model name (`/proc/cpuinfo` on Linux; "unknown" elsewhere).
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".to_string())
}
