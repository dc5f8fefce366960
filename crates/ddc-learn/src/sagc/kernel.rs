//! Framework-free SAGC kernel on `f32` slices (Eq. 4 of the paper), forward and backward.
//!
//! Layouts (row-major): inputs `x: [B, N, H]`, kernels `w: [N, H, H']` (row l holds K_lᵀ, the
//! burn `Linear` convention `d_input × d_output`, so that K_l f_l is an axpy over contiguous
//! rows), biases `bias: [N, H']`, outputs `y: [B, N, H']`.
//!
//! Forward is two passes: first h_l = K_l f_l for every node l and all batch rows at once
//! (each kernel is read once per call, the rows' accumulators stay in registers), then each
//! node k reads its neighbour list once and gathers the neighbours' h blocks for all batch
//! rows (h is kept node-major, `[N, B, H']`, so a block is contiguous). Backward is one pass
//! over the source nodes l: dL/dh_l is gathered through the transposed CSR that
//! [`SagcTopology`] precomputed, and dL/dx_l, dL/dK_l and dL/db_l follow while it is still in
//! registers, so every output element has exactly one writer and rayon needs no atomics.
//!
//! The node-major paths cover H' = 16 on sparse rings (every hidden layer of the networks);
//! other widths and the dense block run the row-by-row loops.

use rayon::prelude::*;

use super::graph::{Mixing, SagcTopology};
use super::SagcError;

/// Rows handed to one rayon task: large enough to amortise scheduling, small enough to balance.
const ROWS_PER_TASK: usize = 64;

/// Batch rows handled together per node: their accumulators (4 × H' values) fit the vector
/// registers, and each kernel row and neighbour index is loaded once for the group.
const GROUP: usize = 4;

/// An output buffer that rayon tasks write through in disjoint rows (the node-major passes
/// write `[B, N, ·]` outputs, whose rows for one node are not one contiguous range).
#[derive(Clone, Copy)]
struct SharedRows {
    ptr: *mut f32,
    len: usize,
}

// SAFETY: the pointer is only dereferenced through `rows`, whose callers write disjoint ranges.
unsafe impl Send for SharedRows {}
// SAFETY: as above.
unsafe impl Sync for SharedRows {}

impl SharedRows {
    fn new(s: &mut [f32]) -> Self {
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
    unsafe fn rows<'a>(self, start: usize, len: usize) -> &'a mut [f32] {
        assert!(start + len <= self.len, "row range out of bounds");
        // SAFETY: in bounds (checked above); exclusivity is the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), len) }
    }
}

/// The first `N` values of `s` as an array reference (one bounds check instead of `N`).
#[inline(always)]
fn arr<const N: usize>(s: &[f32]) -> &[f32; N] {
    match s[..N].try_into() {
        Ok(a) => a,
        Err(_) => unreachable!("slice of length N"),
    }
}

/// Mutable [`arr`].
#[inline(always)]
fn arr_mut<const N: usize>(s: &mut [f32]) -> &mut [f32; N] {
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

/// Sizes of one SAGC application.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SagcDims {
    /// Batch size B.
    pub batch: usize,
    /// Number of nodes N.
    pub nodes: usize,
    /// Input features per node H.
    pub fin: usize,
    /// Output features per node H'.
    pub fout: usize,
}

impl SagcDims {
    fn check(&self, what: &'static str, len: usize, expected: usize) -> Result<(), SagcError> {
        if len == expected {
            Ok(())
        } else {
            Err(SagcError::Shape {
                what,
                expected: format!("{expected} values for {self:?}"),
                got: format!("{len}"),
            })
        }
    }
}

/// Gradients of a loss with respect to the three inputs of a SAGC layer.
#[derive(Clone, Debug, PartialEq)]
pub struct SagcGrads {
    /// dL/dx, `[B, N, H]`.
    pub x: Vec<f32>,
    /// dL/dw, `[N, H, H']`.
    pub kernels: Vec<f32>,
    /// dL/dbias, `[N, H']`.
    pub bias: Vec<f32>,
}

/// Dot product of the first `W` (or, for `W = 0`, all common) entries, with eight independent
/// accumulators so that it vectorises without fast-math.
#[inline(always)]
fn dot<const W: usize>(a: &[f32], b: &[f32]) -> f32 {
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
fn axpy<const W: usize>(y: &mut [f32], a: f32, x: &[f32]) {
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

fn check_topology(topo: &SagcTopology, d: &SagcDims) -> Result<(), SagcError> {
    if topo.n != d.nodes {
        return Err(SagcError::Shape {
            what: "node count",
            expected: format!("{} nodes of the graph", topo.n),
            got: format!("{}", d.nodes),
        });
    }
    Ok(())
}

/// The row width: the compile-time `W` when non-zero (so that the hot loops unroll for the
/// common 16-feature layers), else the run-time value.
#[inline(always)]
fn width<const W: usize>(rt: usize) -> usize {
    if W > 0 {
        W
    } else {
        rt
    }
}

/// Emits `$base` (baseline ISA), `$fast` (compiled for AVX2 + FMA; the closures inside
/// inherit the features) and `$name`, which picks one by run-time CPU detection. The bodies are
/// identical: only the instruction set differs.
macro_rules! multiversion {
    ($(#[$m:meta])* fn $name:ident / $base:ident / $fast:ident
     <$(const $c:ident: usize),*> ($($a:ident: $t:ty),* $(,)?) $body:block) => {
        #[inline(always)]
        fn $base<$(const $c: usize),*>($($a: $t),*) $body
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn $fast<$(const $c: usize),*>($($a: $t),*) $body
        $(#[$m])*
        fn $name<$(const $c: usize),*>($($a: $t),*) {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU was just detected to support AVX2 and FMA, the only
                // requirement of the target-feature function.
                return unsafe { $fast::<$($c),*>($($a),*) };
            }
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

multiversion! {
/// h[b, l, :] = K_l x[b, l, :] for every row, into `h: [B, N, H']`.
fn per_node_product / per_node_product_base / per_node_product_avx2 <const FI: usize, const FO: usize> (
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    h: &mut [f32],
) {
    let (n, fi, fo) = (d.nodes, width::<FI>(d.fin), width::<FO>(d.fout));
    h.par_chunks_mut(fo * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (r, hrow) in chunk.chunks_mut(fo).enumerate() {
                let row = c * ROWS_PER_TASK + r;
                let l = row % n;
                let xrow = &x[row * fi..(row + 1) * fi];
                let wl = &w[l * fi * fo..(l + 1) * fi * fo];
                hrow.fill(0.0);
                for (i, &xi) in xrow.iter().enumerate() {
                    axpy::<FO>(hrow, xi, &wl[i * fo..(i + 1) * fo]);
                }
            }
        });
}
}

/// Forward pass of Eq. 4 into caller-owned buffers (no allocation): `h` is scratch of
/// `[B, N, H']`, `y` receives `[B, N, H']`.
pub fn forward_into(
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    bias: &[f32],
    h: &mut [f32],
    y: &mut [f32],
) -> Result<(), SagcError> {
    check_topology(topo, d)?;
    let (b, n, fi, fo) = (d.batch, d.nodes, d.fin, d.fout);
    d.check("x", x.len(), b * n * fi)?;
    d.check("kernels", w.len(), n * fi * fo)?;
    d.check("bias", bias.len(), n * fo)?;
    d.check("scratch", h.len(), b * n * fo)?;
    d.check("y", y.len(), b * n * fo)?;
    if b * n * fo == 0 {
        return Ok(());
    }
    if node_major(topo, d) {
        match d.fin {
            16 => forward_nodes::<16>(topo, d, x, w, bias, h, y),
            _ => forward_nodes::<0>(topo, d, x, w, bias, h, y),
        }
        return Ok(());
    }
    specialised!(d, per_node_product(d, x, w, h));
    specialised!(d, mix_forward(topo, d, bias, h, y));
    Ok(())
}

/// Whether the node-major passes apply: sparse rings and H' = 16.
fn node_major(topo: &SagcTopology, d: &SagcDims) -> bool {
    d.fout == 16 && matches!(topo.mixing, Mixing::Sparse { .. })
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

/// h[l, b0 + j, :] = K_l x[b0 + j, l, :] for `NB` batch rows; `hl` is node l's block of h.
#[inline(always)]
fn product_group<const FI: usize, const FO: usize, const NB: usize>(
    d: &SagcDims,
    l: usize,
    b0: usize,
    x: &[f32],
    wl: &[f32],
    hl: &mut [f32],
) {
    let (n, fi) = (d.nodes, width::<FI>(d.fin));
    let mut acc = [[0f32; FO]; NB];
    for i in 0..fi {
        let wrow = arr::<FO>(&wl[i * FO..]);
        for (j, a) in acc.iter_mut().enumerate() {
            let xi = x[((b0 + j) * n + l) * fi + i];
            for o in 0..FO {
                a[o] += xi * wrow[o];
            }
        }
    }
    for (j, a) in acc.iter().enumerate() {
        arr_mut::<FO>(&mut hl[(b0 + j) * FO..]).copy_from_slice(a);
    }
}

/// y[b0 + j, k, :] = b_k + Σ_l a_kl h[l, b0 + j, :] for `NB` batch rows.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn mix_group<const FI: usize, const FO: usize, const NB: usize>(
    d: &SagcDims,
    k: usize,
    b0: usize,
    nb: &[u32],
    a: &[f32],
    bias: &[f32],
    h: &[f32],
    y: SharedRows,
) {
    let (bt, n) = (d.batch, d.nodes);
    let mut acc = [[0f32; FO]; NB];
    for (&l, &akl) in nb.iter().zip(a) {
        let hl = &h[(l as usize * bt + b0) * FO..];
        for (j, s) in acc.iter_mut().enumerate() {
            let hrow = arr::<FO>(&hl[j * FO..]);
            for o in 0..FO {
                s[o] += akl * hrow[o];
            }
        }
    }
    let bk = arr::<FO>(&bias[k * FO..]);
    for (j, s) in acc.iter().enumerate() {
        // SAFETY: row (b0 + j, k) is written only by the task that owns node k.
        let yrow = unsafe { y.rows(((b0 + j) * n + k) * FO, FO) };
        let yrow = arr_mut::<FO>(yrow);
        for o in 0..FO {
            yrow[o] = bk[o] + s[o];
        }
    }
}

multiversion! {
/// Both forward passes in node-major order (H' = 16, sparse rings); `h: [N, B, 16]` scratch.
fn forward_nodes / forward_nodes_base / forward_nodes_avx2 <const FI: usize> (
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    bias: &[f32],
    h: &mut [f32],
    y: &mut [f32],
) {
    const FO: usize = 16;
    let Mixing::Sparse { graph, .. } = &topo.mixing else {
        return;
    };
    let (bt, n, fi) = (d.batch, d.nodes, width::<FI>(d.fin));
    h.par_chunks_mut(bt * FO * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (r, hl) in chunk.chunks_mut(bt * FO).enumerate() {
                let l = c * ROWS_PER_TASK + r;
                let wl = &w[l * fi * FO..(l + 1) * fi * FO];
                for b0 in (0..bt).step_by(GROUP) {
                    grouped!(GROUP.min(bt - b0), product_group::<FI>(d, l, b0, x, wl, hl));
                }
            }
        });
    let h = &*h;
    let out = SharedRows::new(y);
    (0..n.div_ceil(ROWS_PER_TASK))
        .into_par_iter()
        .for_each(|c| {
            for k in c * ROWS_PER_TASK..n.min((c + 1) * ROWS_PER_TASK) {
                let (nb, a) = graph.row(k);
                for b0 in (0..bt).step_by(GROUP) {
                    grouped!(GROUP.min(bt - b0), mix_group::<FI>(d, k, b0, nb, a, bias, h, out));
                }
            }
        });
}
}

/// For `NB` batch rows at source node l: gh_j = Σ_k a_kl gy[b0 + j, k, :] over the transposed
/// neighbour list (`targets`, `weights`), then dL/dK_l += Σ_j x_jᵀ gh_j, dL/db_l += Σ_j
/// gy[b0 + j, l, :] and dL/dx[b0 + j, l, :] = K_l gh_j.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn backward_group<const FI: usize, const FO: usize, const NB: usize>(
    d: &SagcDims,
    l: usize,
    b0: usize,
    (targets, weights): (&[u32], &[f32]),
    (x, wl, gy): (&[f32], &[f32], &[f32]),
    gw: &mut [f32],
    gb: &mut [f32],
    gx: SharedRows,
) {
    let (n, fi) = (d.nodes, width::<FI>(d.fin));
    let mut gh = [[0f32; FO]; NB];
    for (&k, &a) in targets.iter().zip(weights) {
        for (j, g) in gh.iter_mut().enumerate() {
            let row = arr::<FO>(&gy[((b0 + j) * n + k as usize) * FO..]);
            for o in 0..FO {
                g[o] += a * row[o];
            }
        }
    }
    for i in 0..fi {
        let gwr = arr_mut::<FO>(&mut gw[i * FO..]);
        for (j, g) in gh.iter().enumerate() {
            let xi = x[((b0 + j) * n + l) * fi + i];
            for o in 0..FO {
                gwr[o] += xi * g[o];
            }
        }
    }
    let gb = arr_mut::<FO>(gb);
    for j in 0..NB {
        let row = arr::<FO>(&gy[((b0 + j) * n + l) * FO..]);
        for o in 0..FO {
            gb[o] += row[o];
        }
    }
    for (j, g) in gh.iter().enumerate() {
        // SAFETY: row (b0 + j, l) is written only by the task that owns node l.
        let gxr = unsafe { gx.rows(((b0 + j) * n + l) * fi, fi) };
        for (i, v) in gxr.iter_mut().enumerate() {
            *v = dot_row::<FO>(arr::<FO>(&wl[i * FO..]), g);
        }
    }
}

/// [`dot16`] for the node-major width (the only one [`node_major`] admits).
#[inline(always)]
fn dot_row<const FO: usize>(a: &[f32; FO], b: &[f32; FO]) -> f32 {
    match (
        <&[f32; 16]>::try_from(&a[..]),
        <&[f32; 16]>::try_from(&b[..]),
    ) {
        (Ok(a), Ok(b)) => dot16(a, b),
        _ => dot::<FO>(a, b),
    }
}

multiversion! {
/// The backward pass in one node-major sweep (H' = 16, sparse rings); overwrites `grads`.
fn backward_nodes / backward_nodes_base / backward_nodes_avx2 <const FI: usize> (
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
    grads: &mut SagcGradsMut<'_>,
) {
    const FO: usize = 16;
    let Mixing::Sparse {
        t_offsets,
        t_targets,
        t_weights,
        ..
    } = &topo.mixing
    else {
        return;
    };
    let (bt, fi) = (d.batch, width::<FI>(d.fin));
    let gx = SharedRows::new(grads.x);
    grads
        .kernels
        .par_chunks_mut(fi * FO * ROWS_PER_TASK)
        .zip(grads.bias.par_chunks_mut(FO * ROWS_PER_TASK))
        .enumerate()
        .for_each(|(c, (gw, gb))| {
            for (r, (gwl, gbl)) in gw.chunks_mut(fi * FO).zip(gb.chunks_mut(FO)).enumerate() {
                let l = c * ROWS_PER_TASK + r;
                let (s, e) = (t_offsets[l] as usize, t_offsets[l + 1] as usize);
                let t = (&t_targets[s..e], &t_weights[s..e]);
                let wl = &w[l * fi * FO..(l + 1) * fi * FO];
                gwl.fill(0.0);
                gbl.fill(0.0);
                for b0 in (0..bt).step_by(GROUP) {
                    grouped!(
                        GROUP.min(bt - b0),
                        backward_group::<FI>(d, l, b0, t, (x, wl, gy), gwl, gbl, gx)
                    );
                }
            }
        });
}
}

multiversion! {
/// y[b, k, :] = b_k + Σ_l a_kl h[b, l, :] (sparse) or b_k + Σ_l h[b, l, :] (dense).
fn mix_forward / mix_forward_base / mix_forward_avx2 <const FI: usize, const FO: usize> (
    topo: &SagcTopology,
    d: &SagcDims,
    bias: &[f32],
    h: &[f32],
    y: &mut [f32],
) {
    let (n, fo) = (d.nodes, width::<FO>(d.fout));
    match &topo.mixing {
        Mixing::Sparse { graph, .. } => {
            y.par_chunks_mut(fo * ROWS_PER_TASK)
                .enumerate()
                .for_each(|(c, chunk)| {
                    for (r, yrow) in chunk.chunks_mut(fo).enumerate() {
                        let row = c * ROWS_PER_TASK + r;
                        let (bb, k) = (row / n, row % n);
                        yrow.copy_from_slice(&bias[k * fo..(k + 1) * fo]);
                        let (nb, a) = graph.row(k);
                        let hb = &h[bb * n * fo..(bb + 1) * n * fo];
                        for (&l, &akl) in nb.iter().zip(a) {
                            let l = l as usize;
                            axpy::<FO>(yrow, akl, &hb[l * fo..(l + 1) * fo]);
                        }
                    }
                });
        }
        Mixing::Dense => {
            // Σ_l K_l f_l is the same for every k: compute it once per batch row (O(N)).
            y.par_chunks_mut(n * fo)
                .zip(h.par_chunks(n * fo))
                .for_each(|(yb, hb)| {
                    let (first, rest) = yb.split_at_mut(fo);
                    first.fill(0.0);
                    for hrow in hb.chunks(fo) {
                        axpy::<FO>(first, 1.0, hrow);
                    }
                    for (k, yrow) in rest.chunks_mut(fo).enumerate() {
                        for ((yo, s), bo) in yrow.iter_mut().zip(&*first).zip(&bias[(k + 1) * fo..])
                        {
                            *yo = s + bo;
                        }
                    }
                    axpy::<FO>(first, 1.0, &bias[..fo]);
                });
        }
    }
}
}

thread_local! {
    /// Per-thread scratch for h (forward) and dL/dh (backward), kept between calls so that
    /// training steps do not page-fault a fresh buffer every layer.
    static SCRATCH: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Runs `f` on this thread's scratch buffer of `len` values (contents unspecified).
pub(crate) fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f32]) -> R) -> R {
    let mut buf = SCRATCH.with(|s| std::mem::take(&mut *s.borrow_mut()));
    buf.resize(len, 0.0);
    let r = f(&mut buf[..len]);
    SCRATCH.with(|s| *s.borrow_mut() = buf);
    r
}

/// Forward pass of Eq. 4, allocating its output `[B, N, H']`.
pub fn forward(
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    bias: &[f32],
) -> Result<Vec<f32>, SagcError> {
    let len = d.batch * d.nodes * d.fout;
    let mut y = vec![0f32; len];
    with_scratch(len, |h| forward_into(topo, d, x, w, bias, h, &mut y))?;
    Ok(y)
}

/// Backward pass of Eq. 4: given dL/dy `[B, N, H']`, returns dL/dx, dL/dw and dL/dbias.
pub fn backward(
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
) -> Result<SagcGrads, SagcError> {
    let (b, n, fi, fo) = (d.batch, d.nodes, d.fin, d.fout);
    let mut grads = SagcGrads {
        x: vec![0f32; b * n * fi],
        kernels: vec![0f32; n * fi * fo],
        bias: vec![0f32; n * fo],
    };
    backward_into(
        topo,
        d,
        x,
        w,
        gy,
        SagcGradsMut {
            x: &mut grads.x,
            kernels: &mut grads.kernels,
            bias: &mut grads.bias,
        },
    )?;
    Ok(grads)
}

/// Caller-owned gradient buffers for [`backward_into`]; their previous contents are ignored.
#[derive(Debug)]
pub struct SagcGradsMut<'a> {
    /// dL/dx, `[B, N, H]`.
    pub x: &'a mut [f32],
    /// dL/dw, `[N, H, H']`.
    pub kernels: &'a mut [f32],
    /// dL/dbias, `[N, H']`.
    pub bias: &'a mut [f32],
}

/// Backward pass of Eq. 4 into caller-owned buffers (overwritten, so they may be reused
/// without clearing); allocates nothing on the node-major path (H' = 16, sparse rings).
pub fn backward_into(
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
    mut grads: SagcGradsMut<'_>,
) -> Result<(), SagcError> {
    check_topology(topo, d)?;
    let (b, n, fi, fo) = (d.batch, d.nodes, d.fin, d.fout);
    d.check("x", x.len(), b * n * fi)?;
    d.check("kernels", w.len(), n * fi * fo)?;
    d.check("grad of y", gy.len(), b * n * fo)?;
    d.check("grad of x", grads.x.len(), b * n * fi)?;
    d.check("grad of kernels", grads.kernels.len(), n * fi * fo)?;
    d.check("grad of bias", grads.bias.len(), n * fo)?;
    if b * n * fo == 0 {
        grads.x.fill(0.0);
        grads.kernels.fill(0.0);
        grads.bias.fill(0.0);
        return Ok(());
    }
    if node_major(topo, d) {
        match d.fin {
            16 => backward_nodes::<16>(topo, d, x, w, gy, &mut grads),
            _ => backward_nodes::<0>(topo, d, x, w, gy, &mut grads),
        }
        return Ok(());
    }
    // The row-by-row loops accumulate into dL/dw and dL/dbias.
    grads.kernels.fill(0.0);
    grads.bias.fill(0.0);
    with_scratch(b * n * fo, |gh| {
        specialised!(d, backward_rows(topo, d, x, w, gy, gh, &mut grads))
    });
    Ok(())
}

multiversion! {
fn backward_rows / backward_rows_base / backward_rows_avx2 <const FI: usize, const FO: usize> (
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
    gh: &mut [f32],
    grads: &mut SagcGradsMut<'_>,
) {
    let (b, n, fi, fo) = (d.batch, d.nodes, width::<FI>(d.fin), width::<FO>(d.fout));
    // gh[b, l, :] = dL/dh_l = Σ_{k : l ∈ N(k)} a_kl gy[b, k, :].
    match &topo.mixing {
        Mixing::Sparse {
            t_offsets,
            t_targets,
            t_weights,
            ..
        } => {
            gh.par_chunks_mut(fo * ROWS_PER_TASK)
                .enumerate()
                .for_each(|(c, chunk)| {
                    for (r, grow) in chunk.chunks_mut(fo).enumerate() {
                        let row = c * ROWS_PER_TASK + r;
                        let (bb, l) = (row / n, row % n);
                        let (s, e) = (t_offsets[l] as usize, t_offsets[l + 1] as usize);
                        let gyb = &gy[bb * n * fo..(bb + 1) * n * fo];
                        grow.fill(0.0);
                        for (&k, &a) in t_targets[s..e].iter().zip(&t_weights[s..e]) {
                            let k = k as usize;
                            axpy::<FO>(grow, a, &gyb[k * fo..(k + 1) * fo]);
                        }
                    }
                });
        }
        Mixing::Dense => {
            gh.par_chunks_mut(n * fo)
                .zip(gy.par_chunks(n * fo))
                .for_each(|(ghb, gyb)| {
                    let (first, rest) = ghb.split_at_mut(fo);
                    first.fill(0.0);
                    for grow in gyb.chunks(fo) {
                        axpy::<FO>(first, 1.0, grow);
                    }
                    for grow in rest.chunks_mut(fo) {
                        grow.copy_from_slice(first);
                    }
                });
        }
    }
    // dL/dx[b, l, i] = Σ_o w_l[i, o] gh[b, l, o].
    grads
        .x
        .par_chunks_mut(fi * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (r, gxrow) in chunk.chunks_mut(fi).enumerate() {
                let row = c * ROWS_PER_TASK + r;
                let l = row % n;
                let wl = &w[l * fi * fo..(l + 1) * fi * fo];
                let grow = &gh[row * fo..(row + 1) * fo];
                for (i, g) in gxrow.iter_mut().enumerate() {
                    *g = dot::<FO>(&wl[i * fo..(i + 1) * fo], grow);
                }
            }
        });
    // dL/dw_l[i, o] = Σ_b x[b, l, i] gh[b, l, o]; dL/dbias_k = Σ_b gy[b, k, :].
    grads
        .kernels
        .par_chunks_mut(fi * fo)
        .zip(grads.bias.par_chunks_mut(fo))
        .enumerate()
        .for_each(|(l, (gw, gb))| {
            for bb in 0..b {
                let row = bb * n + l;
                let xrow = &x[row * fi..(row + 1) * fi];
                let grow = &gh[row * fo..(row + 1) * fo];
                for (i, &xi) in xrow.iter().enumerate() {
                    axpy::<FO>(&mut gw[i * fo..(i + 1) * fo], xi, grow);
                }
                axpy::<FO>(gb, 1.0, &gy[row * fo..(row + 1) * fo]);
            }
        });
}
}
