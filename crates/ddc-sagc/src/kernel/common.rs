//! Helpers shared by the row-by-row ([`super::rows`]) and node-major ([`super::nodes`]) passes:
//! fixed-width row arithmetic, the disjoint-row output handle, and the macros that compile each
//! pass per instruction set and per common feature count.

/// Rows handed to one rayon task: large enough to amortise scheduling, small enough to balance.
pub(super) const ROWS_PER_TASK: usize = 64;

/// Batch rows handled together per node: their accumulators (4 × H' values) fit the vector
/// registers, and each kernel row and neighbour index is loaded once for the group.
pub(super) const GROUP: usize = 4;

/// An output buffer that rayon tasks write through in disjoint rows (the node-major passes
/// write `[B, N, ·]` outputs, whose rows for one node are not one contiguous range).
#[derive(Clone, Copy)]
pub(super) struct SharedRows {
    ptr: *mut f32,
    len: usize,
}

// SAFETY: the pointer is only dereferenced through `rows`, whose callers write disjoint ranges.
unsafe impl Send for SharedRows {}
// SAFETY: as above.
unsafe impl Sync for SharedRows {}

impl SharedRows {
    pub(super) fn new(s: &mut [f32]) -> Self {
        Self {
            ptr: s.as_mut_ptr(),
            len: s.len(),
        }
    }

    /// `len` values from `start`.
    ///
    /// # Safety
    /// No other live reference may overlap `start..start + len` while the result is used, and
    /// the buffer given to [`Self::new`] must outlive it.
    #[inline(always)]
    pub(super) unsafe fn rows<'a>(self, start: usize, len: usize) -> &'a mut [f32] {
        assert!(start + len <= self.len, "row range out of bounds");
        // SAFETY: in bounds (checked above); exclusivity is the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), len) }
    }
}

/// The first `N` values of `s` as an array reference (one bounds check instead of `N`).
#[inline(always)]
pub(super) fn arr<const N: usize>(s: &[f32]) -> &[f32; N] {
    match s[..N].try_into() {
        Ok(a) => a,
        Err(_) => unreachable!("slice of length N"),
    }
}

/// Mutable [`arr`].
#[inline(always)]
pub(super) fn arr_mut<const N: usize>(s: &mut [f32]) -> &mut [f32; N] {
    match (&mut s[..N]).try_into() {
        Ok(a) => a,
        Err(_) => unreachable!("slice of length N"),
    }
}

/// Σ_o a[o] b[o] for 16-wide rows, reduced as a tree (vector halves, then pairs) so that it
/// compiles to a few shuffles rather than a serial chain of scalar adds.
#[inline(always)]
fn dot16(a: &[f32; 16], b: &[f32; 16]) -> f32 {
    let mut s = [0f32; 8];
    for o in 0..8 {
        s[o] = a[o] * b[o] + a[o + 8] * b[o + 8];
    }
    let q = [s[0] + s[4], s[1] + s[5], s[2] + s[6], s[3] + s[7]];
    let p = [q[0] + q[2], q[1] + q[3]];
    p[0] + p[1]
}

/// Dot product of the first `W` (or, for `W = 0`, all common) entries, with eight independent
/// accumulators so that it vectorises without fast-math.
#[inline(always)]
pub(super) fn dot<const W: usize>(a: &[f32], b: &[f32]) -> f32 {
    let n = if W > 0 { W } else { a.len().min(b.len()) };
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0f32; 8];
    let (ac, bc) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ac
        .remainder()
        .iter()
        .zip(bc.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ac.zip(bc) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// y += a·x over the first `W` entries (all common entries for `W = 0`). A constant `W` lets
/// the compiler drop the bounds checks and unroll the row into a few vector operations.
#[inline(always)]
pub(super) fn axpy<const W: usize>(y: &mut [f32], a: f32, x: &[f32]) {
    let n = if W > 0 { W } else { y.len().min(x.len()) };
    let (y, x) = (&mut y[..n], &x[..n]);
    // Eight lanes at a time on fixed-size arrays: the pattern the vectoriser reliably turns
    // into one packed multiply and add per chunk.
    let mut yc = y.chunks_exact_mut(8);
    let mut xc = x.chunks_exact(8);
    for (yy, xx) in (&mut yc).zip(&mut xc) {
        let (Ok(yy), Ok(xx)) = (<&mut [f32; 8]>::try_from(yy), <&[f32; 8]>::try_from(xx)) else {
            continue;
        };
        // Local copies: the vectoriser cannot prove the slices disjoint after inlining.
        let (mut t, u) = (*yy, *xx);
        for i in 0..8 {
            t[i] += a * u[i];
        }
        *yy = t;
    }
    for (yy, xx) in yc.into_remainder().iter_mut().zip(xc.remainder()) {
        *yy += a * xx;
    }
}

/// The row width: the compile-time `W` when non-zero (so that the hot loops unroll for the
/// common 16-feature layers), else the run-time value.
#[inline(always)]
pub(super) fn width<const W: usize>(rt: usize) -> usize {
    if W > 0 {
        W
    } else {
        rt
    }
}

/// [`dot16`] for the node-major width (the only one [`node_major`] admits).
#[inline(always)]
pub(super) fn dot_row<const FO: usize>(a: &[f32; FO], b: &[f32; FO]) -> f32 {
    match (
        <&[f32; 16]>::try_from(&a[..]),
        <&[f32; 16]>::try_from(&b[..]),
    ) {
        (Ok(a), Ok(b)) => dot16(a, b),
        _ => dot::<FO>(a, b),
    }
}

/// Emits `$base` (baseline ISA), `$fast` (compiled for AVX2 + FMA; the closures inside
/// inherit the features) and `$name`, which takes an [`Isa`] and runs `$fast` where it permits
/// AVX2 (AVX-512 machines run the AVX2 build too), else `$base`. The bodies are identical: only
/// the instruction set differs.
macro_rules! multiversion {
    ($(#[$m:meta])* fn $name:ident / $base:ident / $fast:ident
     <$(const $c:ident: usize),*> ($($a:ident: $t:ty),* $(,)?) $body:block) => {
        #[inline(always)]
        fn $base<$(const $c: usize),*>($($a: $t),*) $body
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn $fast<$(const $c: usize),*>($($a: $t),*) $body
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        pub(super) fn $name<$(const $c: usize),*>(isa: $crate::Isa, $($a: $t),*) {
            #[cfg(target_arch = "x86_64")]
            if isa.has($crate::IsaLevel::Avx2) {
                // SAFETY: an `Isa` at AVX2 or above exists only where AVX2 and FMA were
                // detected (`crate::isa`), the only requirement of the target-feature function.
                return unsafe { $fast::<$($c),*>($($a),*) };
            }
            let _ = isa;
            $base::<$($c),*>($($a),*)
        }
    };
}

/// Calls `$f::<FI, FO>` with the feature counts the networks use most as constants.
macro_rules! specialised {
    ($d:expr, $f:ident($($arg:expr),*)) => {
        match ($d.fin, $d.fout) {
            (16, 16) => $f::<16, 16>($($arg),*),
            (_, 16) => $f::<0, 16>($($arg),*),
            (16, _) => $f::<16, 0>($($arg),*),
            _ => $f::<0, 0>($($arg),*),
        }
    };
}

/// Calls `$f::<FI, 16, NB>` for a group of `$nb` ∈ 1..=4 batch rows.
macro_rules! grouped {
    ($nb:expr, $f:ident::<$fi:ident>($($arg:expr),*)) => {
        match $nb {
            4 => $f::<$fi, 16, 4>($($arg),*),
            3 => $f::<$fi, 16, 3>($($arg),*),
            2 => $f::<$fi, 16, 2>($($arg),*),
            _ => $f::<$fi, 16, 1>($($arg),*),
        }
    };
}
