//! The training kernels (Eq. 5–6, unlabelled) against the naive loops, central differences, and
//! each other across instruction sets; edge cases (N = 0, the dense block at scale); bad inputs.

mod common;

use ddc_sagc::kernel::{self, SagcDims, SagcGradsMut};
use ddc_sagc::mesh::{grid_adjacency, ring_graph};
use ddc_sagc::{Isa, IsaLevel, SagcError, SagcGraph, SagcTopology};
use ddc_testkit::{assert_slices_close, signed_values, Tol};

/// A small irregular graph: 2-rings of a 6 × 5 grid.
fn small_topology() -> SagcTopology {
    let g = ring_graph(&grid_adjacency(6, 5), 2).expect("ring graph");
    SagcTopology::sparse(g).expect("topology")
}

/// Eq. 5 (unlabelled) by definition, straight loops: y[b,k] = bias_k + Σ a_kl K_l x[b,l].
fn naive(topo: &SagcTopology, d: &SagcDims, x: &[f32], w: &[f32], bias: &[f32]) -> Vec<f32> {
    let (n, fi, fo) = (d.nodes, d.fin, d.fout);
    let mut y = vec![0f32; d.batch * n * fo];
    for b in 0..d.batch {
        for k in 0..n {
            let pairs: Vec<(usize, f32)> = match topo.graph() {
                Some(g) => {
                    let (nb, a) = g.row(k);
                    nb.iter()
                        .map(|&l| l as usize)
                        .zip(a.iter().copied())
                        .collect()
                }
                None => (0..n).map(|l| (l, 1.0)).collect(),
            };
            for o in 0..fo {
                let mut acc = bias[k * fo + o];
                for &(l, a) in &pairs {
                    for i in 0..fi {
                        acc += a * w[(l * fi + i) * fo + o] * x[(b * n + l) * fi + i];
                    }
                }
                y[(b * n + k) * fo + o] = acc;
            }
        }
    }
    y
}

/// The training kernels' instruction sets on this machine (they are built for the portable
/// target and AVX2; AVX-512 machines run the AVX2 build), printing which ran.
fn kernel_isas(test: &str) -> Vec<Isa> {
    let mut out = Vec::new();
    for level in [IsaLevel::Portable, IsaLevel::Avx2] {
        match Isa::new(level) {
            Some(isa) => {
                eprintln!("{test}: sagc isa {level}: tested");
                out.push(isa);
            }
            None => eprintln!("{test}: sagc isa {level}: skipped (CPU lacks it)"),
        }
    }
    out
}

/// (batch, H, H') covering the row-by-row loops and the node-major passes (H' = 16 on rings)
/// with batches that fill groups of four exactly, partly, and not at all.
const CASES: [(usize, usize, usize); 5] =
    [(3, 5, 4), (4, 16, 16), (5, 16, 16), (6, 7, 16), (1, 16, 16)];

#[test]
fn kernel_forward_matches_naive_sparse_and_dense_on_every_isa() {
    for isa in kernel_isas("kernel_forward_matches_naive") {
        for (batch, fin, fout) in CASES {
            for topo in [small_topology(), SagcTopology::dense(30)] {
                let d = SagcDims {
                    batch,
                    nodes: 30,
                    fin,
                    fout,
                };
                let x = signed_values(batch * 30 * fin, 1);
                let w = signed_values(30 * fin * fout, 2);
                let b = signed_values(30 * fout, 3);
                let y = kernel::forward_with(isa, &topo, &d, &x, &w, &b).expect("forward");
                let what = format!("{isa}: kernel vs naive, {d:?}");
                assert_slices_close(
                    &what,
                    &y,
                    &naive(&topo, &d, &x, &w, &b),
                    Tol::new(1e-5, 1e-5),
                );
            }
        }
    }
}

#[test]
fn kernel_isas_agree_forward_and_backward() {
    let isas = kernel_isas("kernel_isas_agree");
    let (base, rest) = isas.split_first().expect("portable always runs");
    for (batch, fin, fout) in CASES {
        for topo in [small_topology(), SagcTopology::dense(30)] {
            let d = SagcDims {
                batch,
                nodes: 30,
                fin,
                fout,
            };
            let x = signed_values(batch * 30 * fin, 31);
            let w = signed_values(30 * fin * fout, 32);
            let b = signed_values(30 * fout, 33);
            let g = signed_values(batch * 30 * fout, 34);
            let y0 = kernel::forward_with(*base, &topo, &d, &x, &w, &b).expect("forward");
            let g0 = kernel::backward_with(*base, &topo, &d, &x, &w, &g).expect("backward");
            for &isa in rest {
                let what = |t: &str| format!("{isa} vs {base}: {t}, {d:?}");
                let y = kernel::forward_with(isa, &topo, &d, &x, &w, &b).expect("forward");
                assert_slices_close(&what("y"), &y, &y0, Tol::new(1e-6, 1e-6));
                let gr = kernel::backward_with(isa, &topo, &d, &x, &w, &g).expect("backward");
                assert_slices_close(&what("dL/dx"), &gr.x, &g0.x, Tol::new(1e-6, 1e-6));
                assert_slices_close(
                    &what("dL/dK"),
                    &gr.kernels,
                    &g0.kernels,
                    Tol::new(1e-6, 1e-6),
                );
                assert_slices_close(&what("dL/db"), &gr.bias, &g0.bias, Tol::new(1e-6, 1e-6));
            }
        }
    }
}

#[test]
fn kernel_into_buffers_overwrites_stale_contents() {
    // The op reuses gradient buffers without clearing them; backward_into must overwrite.
    for (batch, fin, fout) in [(5, 16, 16), (2, 3, 4)] {
        let topo = small_topology();
        let d = SagcDims {
            batch,
            nodes: 30,
            fin,
            fout,
        };
        let x = signed_values(batch * 30 * fin, 11);
        let w = signed_values(30 * fin * fout, 12);
        let g = signed_values(batch * 30 * fout, 13);
        let want = kernel::backward(&topo, &d, &x, &w, &g).expect("backward");
        let mut gx = vec![f32::NAN; want.x.len()];
        let mut gk = vec![7.0; want.kernels.len()];
        let mut gb = vec![-3.0; want.bias.len()];
        let grads = SagcGradsMut {
            x: &mut gx,
            kernels: &mut gk,
            bias: &mut gb,
        };
        kernel::backward_into(&topo, &d, &x, &w, &g, grads).expect("backward_into");
        assert_slices_close("dL/dx into stale buffer", &gx, &want.x, Tol::EXACT);
        assert_slices_close("dL/dK into stale buffer", &gk, &want.kernels, Tol::EXACT);
        assert_slices_close("dL/db into stale buffer", &gb, &want.bias, Tol::EXACT);
    }
}

#[test]
fn kernel_gradients_match_central_differences_on_every_isa() {
    // L = Σ y ⊙ g is linear in each of x, w, bias separately, so a central difference with a
    // large step is exact up to rounding.
    for isa in kernel_isas("kernel_gradients_match_central_differences") {
        let cases = [
            (small_topology(), 2, 3, 4),
            (SagcTopology::dense(30), 2, 3, 4),
            (small_topology(), 5, 3, 16),
        ];
        for (topo, batch, fin, fout) in cases {
            let d = SagcDims {
                batch,
                nodes: 30,
                fin,
                fout,
            };
            let x = signed_values(batch * 30 * fin, 4);
            let w = signed_values(30 * fin * fout, 5);
            let b = signed_values(30 * fout, 6);
            let g = signed_values(batch * 30 * fout, 7);
            let loss = |x: &[f32], w: &[f32], b: &[f32]| -> f64 {
                let y = kernel::forward_with(isa, &topo, &d, x, w, b).expect("forward");
                y.iter()
                    .zip(&g)
                    .map(|(a, b)| (*a as f64) * (*b as f64))
                    .sum()
            };
            let grads = kernel::backward_with(isa, &topo, &d, &x, &w, &g).expect("backward");
            let h = 0.5f32;
            let fd = |which: usize, len: usize| -> Vec<f32> {
                (0..len)
                    .map(|i| {
                        let mut args = [x.clone(), w.clone(), b.clone()];
                        args[which][i] += h;
                        let p = loss(&args[0], &args[1], &args[2]);
                        args[which][i] -= 2.0 * h;
                        let m = loss(&args[0], &args[1], &args[2]);
                        ((p - m) / (2.0 * h as f64)) as f32
                    })
                    .collect()
            };
            assert_slices_close(
                &format!("{isa}: dL/dx vs FD"),
                &grads.x,
                &fd(0, x.len()),
                Tol::new(1e-4, 1e-4),
            );
            let dk = fd(1, w.len());
            assert_slices_close(
                &format!("{isa}: dL/dK vs FD"),
                &grads.kernels,
                &dk,
                Tol::new(1e-4, 1e-4),
            );
            assert_slices_close(
                &format!("{isa}: dL/db vs FD"),
                &grads.bias,
                &fd(2, b.len()),
                Tol::new(1e-4, 1e-4),
            );
        }
    }
}

#[test]
fn empty_graph_gives_empty_output() {
    let g = SagcGraph::new(vec![0], vec![], vec![]).expect("empty graph");
    let topo = SagcTopology::sparse(g).expect("topology");
    let d = SagcDims {
        batch: 2,
        nodes: 0,
        fin: 3,
        fout: 4,
    };
    assert!(kernel::forward(&topo, &d, &[], &[], &[])
        .expect("forward")
        .is_empty());
    let grads = kernel::backward(&topo, &d, &[], &[], &[]).expect("backward");
    assert!(grads.x.is_empty() && grads.kernels.is_empty() && grads.bias.is_empty());
}

#[test]
fn dense_block_is_o_n_and_matches_naive_at_scale() {
    // 2000 nodes: the naive loop is O(N²); the kernel must agree with it.
    let n = 2000;
    let topo = SagcTopology::dense(n);
    let d = SagcDims {
        batch: 1,
        nodes: n,
        fin: 2,
        fout: 2,
    };
    let x = signed_values(n * 2, 8);
    let w = signed_values(n * 4, 9);
    let b = signed_values(n * 2, 10);
    let y = kernel::forward(&topo, &d, &x, &w, &b).expect("forward");
    assert_slices_close(
        "dense kernel vs naive",
        &y,
        &naive(&topo, &d, &x, &w, &b),
        Tol::new(1e-4, 1e-4),
    );
}

#[test]
fn bad_inputs_are_errors() {
    assert!(matches!(
        SagcGraph::new(vec![0, 2], vec![0], vec![1.0]),
        Err(SagcError::Csr(_))
    ));
    assert!(matches!(
        SagcGraph::new(vec![0, 1], vec![3], vec![1.0]),
        Err(SagcError::Csr(_))
    ));
    assert!(matches!(
        SagcGraph::new(vec![1], vec![], vec![]),
        Err(SagcError::Csr(_))
    ));
    assert!(matches!(
        SagcGraph::new(vec![0, 1], vec![0], vec![f32::NAN]),
        Err(SagcError::Csr(_))
    ));
    assert!(matches!(
        SagcGraph::from_inverse_ring_values(vec![0, 1], vec![0], &[0.0]),
        Err(SagcError::ZeroRingSum { node: 0, .. })
    ));
    let topo = small_topology();
    let d = SagcDims {
        batch: 1,
        nodes: 30,
        fin: 2,
        fout: 2,
    };
    assert!(matches!(
        kernel::forward(&topo, &d, &[0.0; 3], &[], &[]),
        Err(SagcError::Shape { .. })
    ));
    let wrong_nodes = SagcDims { nodes: 29, ..d };
    assert!(matches!(
        kernel::forward(&topo, &wrong_nodes, &[0.0; 58], &[0.0; 116], &[0.0; 58]),
        Err(SagcError::Shape { .. })
    ));
}

#[test]
fn ring_weights_are_normalised() {
    let g = ring_graph(&grid_adjacency(8, 8), 3).expect("rings");
    for k in 0..g.num_nodes() {
        let (nb, a) = g.row(k);
        let s: f32 = a.iter().sum();
        assert!((s - 1.0).abs() < 1e-5, "row {k} sums to {s}");
        assert!(nb.contains(&(k as u32)), "row {k} lacks its own node");
    }
    // An interior vertex of a valence-6 grid has 1 + 6 + 12 + 18 = 37 nodes in its 3-ring.
    assert_eq!(g.row(8 * 4 + 4).0.len(), 37);
    let topo = SagcTopology::sparse(g).expect("topology");
    assert_eq!(topo.max_degree(), 37);
    assert_eq!(SagcTopology::dense(5).max_degree(), 0);
}
