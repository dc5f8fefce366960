//! SAGC (Eq. 4–5): fused kernel ≡ composed tensors ≡ naive loops, gradients against central
//! differences, edge cases (N = 0, N = 1), the dense block against the O(N²) definition.

use std::sync::Arc;

use burn::tensor::{Device, Distribution, Tensor, TensorData};
use ddc_learn::sagc::kernel::{self, SagcDims, SagcGradsMut};
use ddc_learn::sagc::mesh::{grid_adjacency, ring_graph};
use ddc_learn::sagc::{Sagc, SagcConfig, SagcError, SagcGraph, SagcImpl, SagcTopology};

/// Deterministic pseudo-random values in [-1, 1).
fn values(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        })
        .collect()
}

fn assert_close(what: &str, got: &[f32], want: &[f32], tol: f32) {
    assert_eq!(got.len(), want.len(), "{what}: lengths differ");
    let (mut worst, mut at) = (0f32, 0usize);
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let d = (g - w).abs() / (1.0 + w.abs());
        if d > worst || d.is_nan() {
            (worst, at) = (d, i);
        }
    }
    assert!(
        worst <= tol,
        "{what}: relative difference {worst:e} at index {at} (got {}, want {})",
        got[at],
        want[at]
    );
}

fn data(t: Tensor<3>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap_or_default()
}

/// A small irregular graph: 2-rings of a 6 × 5 grid, with one row's weights perturbed.
fn small_topology() -> SagcTopology {
    let g = ring_graph(&grid_adjacency(6, 5), 2).expect("ring graph");
    SagcTopology::sparse(g).expect("topology")
}

/// Eq. 4 by definition, straight loops: y[b,k] = bias_k + Σ a_kl K_l x[b,l].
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

#[test]
fn kernel_forward_matches_naive_sparse_and_dense() {
    // (3, 5, 4): row-by-row loops; H' = 16 on rings: node-major passes, batches that fill
    // groups of four exactly, partly, and not at all.
    for (batch, fin, fout) in [(3, 5, 4), (4, 16, 16), (5, 16, 16), (6, 7, 16), (1, 16, 16)] {
        for topo in [small_topology(), SagcTopology::dense(30)] {
            let d = SagcDims {
                batch,
                nodes: 30,
                fin,
                fout,
            };
            let x = values(batch * 30 * fin, 1);
            let w = values(30 * fin * fout, 2);
            let b = values(30 * fout, 3);
            let y = kernel::forward(&topo, &d, &x, &w, &b).expect("forward");
            let what = format!("kernel vs naive, {d:?}");
            assert_close(&what, &y, &naive(&topo, &d, &x, &w, &b), 1e-5);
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
        let x = values(batch * 30 * fin, 11);
        let w = values(30 * fin * fout, 12);
        let g = values(batch * 30 * fout, 13);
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
        assert_close("dL/dx into stale buffer", &gx, &want.x, 0.0);
        assert_close("dL/dK into stale buffer", &gk, &want.kernels, 0.0);
        assert_close("dL/db into stale buffer", &gb, &want.bias, 0.0);
    }
}

#[test]
fn kernel_gradients_match_central_differences() {
    // L = Σ y ⊙ g is linear in each of x, w, bias separately, so a central difference with a
    // large step is exact up to rounding.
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
        let x = values(batch * 30 * fin, 4);
        let w = values(30 * fin * fout, 5);
        let b = values(30 * fout, 6);
        let g = values(batch * 30 * fout, 7);
        let loss = |x: &[f32], w: &[f32], b: &[f32]| -> f64 {
            let y = kernel::forward(&topo, &d, x, w, b).expect("forward");
            y.iter()
                .zip(&g)
                .map(|(a, b)| (*a as f64) * (*b as f64))
                .sum()
        };
        let grads = kernel::backward(&topo, &d, &x, &w, &g).expect("backward");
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
        assert_close("dL/dx vs FD", &grads.x, &fd(0, x.len()), 1e-4);
        assert_close("dL/dK vs FD", &grads.kernels, &fd(1, w.len()), 1e-4);
        assert_close("dL/db vs FD", &grads.bias, &fd(2, b.len()), 1e-4);
    }
}

/// Forward and all three gradients of the fused custom op against the composed layer.
fn fused_vs_composed(topo: SagcTopology, batch: usize, fin: usize, fout: usize) {
    let n = topo.num_nodes();
    let device = Device::flex().autodiff();
    let fast = Sagc::new(&SagcConfig::new(fin, fout), Arc::new(topo), &device);
    // Non-zero biases so that their gradient path is exercised with a non-trivial forward.
    let mut fast = fast;
    fast.bias = burn::module::Param::from_tensor(Tensor::random(
        [n, fout],
        Distribution::Normal(0.0, 1.0),
        &device,
    ));
    let slow = fast.clone().with_impl(SagcImpl::Composed);
    let x = Tensor::<3>::random([batch, n, fin], Distribution::Normal(0.0, 1.0), &device)
        .require_grad();
    let g = Tensor::<3>::random([batch, n, fout], Distribution::Normal(0.0, 1.0), &device);
    let run = |layer: &Sagc| {
        let y = layer.forward(x.clone()).expect("forward");
        let grads = (y.clone() * g.clone()).sum().backward();
        let gx = x.grad(&grads).map(data).unwrap_or_default();
        let gk = layer.kernels.grad(&grads).map(data).unwrap_or_default();
        let gb = layer
            .bias
            .grad(&grads)
            .map(|t| t.into_data().try_to_vec::<f32>().unwrap_or_default())
            .unwrap_or_default();
        (data(y), gx, gk, gb)
    };
    assert!(
        fast.runs_fused(&x) && !slow.runs_fused(&x),
        "implementation routing"
    );
    let (yf, gxf, gkf, gbf) = run(&fast);
    let (yc, gxc, gkc, gbc) = run(&slow);
    assert!(
        !gxf.is_empty() && !gkf.is_empty() && !gbf.is_empty(),
        "fused op gave no grads"
    );
    assert_close("y fused vs composed", &yf, &yc, 1e-5);
    assert_close("dL/dx fused vs composed", &gxf, &gxc, 1e-5);
    assert_close("dL/dK fused vs composed", &gkf, &gkc, 1e-5);
    assert_close("dL/db fused vs composed", &gbf, &gbc, 1e-5);
}

#[test]
fn fused_op_matches_composed_sparse() {
    fused_vs_composed(small_topology(), 3, 5, 4);
}

#[test]
fn fused_op_matches_composed_node_major() {
    // H' = 16 on rings: the node-major passes (groups of four batch rows and a remainder).
    fused_vs_composed(small_topology(), 5, 16, 16);
    fused_vs_composed(small_topology(), 6, 7, 16);
    fused_vs_composed(small_topology(), 1, 16, 16);
}

#[test]
fn fused_op_results_survive_later_calls() {
    // The op's output and gradient buffers are pooled: tensors a caller still holds must keep
    // their values while the op runs again, and reused buffers must give fresh results.
    let topo = Arc::new(small_topology());
    let device = Device::flex().autodiff();
    let layer = Sagc::new(&SagcConfig::new(16, 16), topo, &device);
    let input = |seed| {
        Tensor::<3>::from_data(
            TensorData::new(values(4 * 30 * 16, seed), [4, 30, 16]),
            &device,
        )
        .require_grad()
    };
    let step = |x: &Tensor<3>| {
        let y = layer.forward(x.clone()).expect("forward");
        let grads = y.clone().sum().backward();
        let gx = x.grad(&grads).expect("dL/dx");
        let gk = layer.kernels.grad(&grads).expect("dL/dK");
        (y, gx, gk)
    };
    let x1 = input(21);
    let (y1, gx1, gk1) = step(&x1);
    let (v1, g1, k1) = (data(y1.clone()), gx1.to_data(), data(gk1.clone()));
    for seed in [22, 23, 24] {
        let x = input(seed);
        let _ = step(&x);
    }
    assert_close("held output", &data(y1), &v1, 0.0);
    assert_close("held dL/dK", &data(gk1), &k1, 0.0);
    assert_eq!(gx1.to_data(), g1, "held dL/dx changed");
    // After the held tensors are gone, the buffers are reused: same results as before.
    let (y, _, gk) = step(&x1);
    assert_close("output on a reused buffer", &data(y), &v1, 0.0);
    assert_close("dL/dK on a reused buffer", &data(gk), &k1, 0.0);
}

#[test]
fn fused_op_matches_composed_dense() {
    fused_vs_composed(SagcTopology::dense(30), 2, 4, 6);
}

#[test]
fn fused_op_matches_composed_single_node() {
    let g = SagcGraph::new(vec![0, 1], vec![0], vec![1.0]).expect("graph");
    fused_vs_composed(SagcTopology::sparse(g).expect("topology"), 2, 3, 2);
    fused_vs_composed(SagcTopology::dense(1), 1, 3, 2);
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
    let device = Device::flex().autodiff();
    let topo = Arc::new(topo);
    for imp in [SagcImpl::Auto, SagcImpl::Composed] {
        let layer = Sagc::new(&SagcConfig::new(3, 4), topo.clone(), &device).with_impl(imp);
        let y = layer
            .forward(Tensor::zeros([2, 0, 3], &device))
            .expect("forward");
        assert_eq!(y.dims(), [2, 0, 4], "{imp:?}");
    }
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
    let x = values(n * 2, 8);
    let w = values(n * 4, 9);
    let b = values(n * 2, 10);
    let y = kernel::forward(&topo, &d, &x, &w, &b).expect("forward");
    assert_close(
        "dense kernel vs naive",
        &y,
        &naive(&topo, &d, &x, &w, &b),
        1e-4,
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
    let device = Device::flex();
    let layer = Sagc::new(&SagcConfig::new(2, 2), Arc::new(topo), &device);
    let wrong = Tensor::<3>::from_data(TensorData::new(vec![0f32; 6], [1, 3, 2]), &device);
    assert!(matches!(layer.forward(wrong), Err(SagcError::Shape { .. })));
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
}

#[test]
fn bench_runs_on_a_small_grid() {
    let cfg = ddc_learn::sagc::bench::BenchConfig {
        side: 12,
        runs: 1,
        ..Default::default()
    };
    let r = ddc_learn::sagc::bench::bench(&cfg).expect("bench");
    assert_eq!(r.nodes, 144);
    assert!(r.kernel_ms > 0.0 && r.composed_ms > 0.0, "{r:?}");
}

/// The full benchmark (N ≈ 5000, B = 4, 16 → 16, 3-ring); run with `--ignored --nocapture`.
#[test]
#[ignore]
fn bench_report() {
    for _ in 0..3 {
        let r = ddc_learn::sagc::bench::bench(&Default::default()).expect("bench");
        println!("{r:?}");
    }
}
