//! The node-major passes (H' = 16 on sparse rings: every hidden layer of the networks). Forward
//! computes h_l = K_l f_l for all batch rows of node l while K_l is in cache (h node-major,
//! `[N, B, 16]`), then gathers each node's neighbour blocks; backward is one sweep over the
//! source nodes l through the transposed CSR, so every output element has one writer.

use rayon::prelude::*;

use super::common::{arr, arr_mut, dot_row, width, SharedRows, GROUP, ROWS_PER_TASK};
use super::{SagcDims, SagcGradsMut};
use crate::graph::{Mixing, SagcTopology};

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
