//! Framework-free SAGC kernel on `f32` slices (Eq. 4 of the paper), forward and backward.
//!
//! Layouts (row-major): inputs `x: [B, N, H]`, kernels `w: [N, H, H']` (row l holds K_lᵀ, the
//! burn `Linear` convention `d_input × d_output`, so that K_l f_l is an axpy over contiguous
//! rows), biases `bias: [N, H']`, outputs `y: [B, N, H']`.
//!
//! Forward is two passes: first h_l = K_l f_l for every (b, l) (each kernel is read once per
//! batch row, the work is a dense 16×16 product), then each output row gathers its
//! neighbours' h rows (one cache line each for H' = 16). Backward scatters through the
//! transposed CSR that [`SagcTopology`] precomputed, so every output element has exactly one
//! writer and rayon needs no atomics.

use rayon::prelude::*;

use super::graph::{Mixing, SagcTopology};
use super::SagcError;

/// Rows handed to one rayon task: large enough to amortise scheduling, small enough to balance.
const ROWS_PER_TASK: usize = 64;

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
    specialised!(d, per_node_product(d, x, w, h));
    specialised!(d, mix_forward(topo, d, bias, h, y));
    Ok(())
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

fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f32]) -> R) -> R {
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
    check_topology(topo, d)?;
    let (b, n, fi, fo) = (d.batch, d.nodes, d.fin, d.fout);
    d.check("x", x.len(), b * n * fi)?;
    d.check("kernels", w.len(), n * fi * fo)?;
    d.check("grad of y", gy.len(), b * n * fo)?;
    let mut grads = SagcGrads {
        x: vec![0f32; b * n * fi],
        kernels: vec![0f32; n * fi * fo],
        bias: vec![0f32; n * fo],
    };
    if b * n * fo == 0 {
        return Ok(grads);
    }
    with_scratch(b * n * fo, |gh| {
        specialised!(d, backward_into(topo, d, x, w, gy, gh, &mut grads))
    });
    Ok(grads)
}

multiversion! {
fn backward_into / backward_into_base / backward_into_avx2 <const FI: usize, const FO: usize> (
    topo: &SagcTopology,
    d: &SagcDims,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
    gh: &mut [f32],
    grads: &mut SagcGrads,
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
