//! The row-by-row passes (any feature counts, sparse rings and the dense block): batch-major
//! `[B, N, ·]` rows, each written by one rayon task.

use rayon::prelude::*;

use super::common::{axpy, dot, width, ROWS_PER_TASK};
use super::{SagcDims, SagcGradsMut};
use crate::graph::{Mixing, SagcTopology};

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

multiversion! {
/// Backward pass of the row-by-row layout: dL/dh through the transposed neighbourhoods (or
/// the dense sum), then dL/dx, dL/dK and dL/dbias (accumulated: the caller zeroes them).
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
