//! The burn SAGC layer (Eq. 5–6, unlabelled): the fused custom op ≡ the composed tensors,
//! forward and all three gradients; pooled buffers; edge cases (N = 0, N = 1); bad inputs. The
//! kernels themselves (naive loops, central differences, instruction sets) are tested in
//! ddc-sagc.

use ddc_testkit::{assert_slices_close, signed_values, Tol};
use std::sync::Arc;

use burn::tensor::{Device, Distribution, Tensor, TensorData};
use ddc_learn::sagc::mesh::{grid_adjacency, ring_graph};
use ddc_learn::sagc::{Sagc, SagcConfig, SagcError, SagcGraph, SagcImpl, SagcTopology};

fn data(t: Tensor<3>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap_or_default()
}

/// A small irregular graph: 2-rings of a 6 × 5 grid, with one row's weights perturbed.
fn small_topology() -> SagcTopology {
    let g = ring_graph(&grid_adjacency(6, 5), 2).expect("ring graph");
    SagcTopology::sparse(g).expect("topology")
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
    assert_slices_close("y fused vs composed", &yf, &yc, Tol::new(1e-5, 1e-5));
    assert_slices_close("dL/dx fused vs composed", &gxf, &gxc, Tol::new(1e-5, 1e-5));
    assert_slices_close("dL/dK fused vs composed", &gkf, &gkc, Tol::new(1e-5, 1e-5));
    assert_slices_close("dL/db fused vs composed", &gbf, &gbc, Tol::new(1e-5, 1e-5));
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
            TensorData::new(signed_values(4 * 30 * 16, seed), [4, 30, 16]),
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
    assert_slices_close("held output", &data(y1), &v1, Tol::EXACT);
    assert_slices_close("held dL/dK", &data(gk1), &k1, Tol::EXACT);
    assert_eq!(gx1.to_data(), g1, "held dL/dx changed");
    // After the held tensors are gone, the buffers are reused: same results as before.
    let (y, _, gk) = step(&x1);
    assert_slices_close("output on a reused buffer", &data(y), &v1, Tol::EXACT);
    assert_slices_close("dL/dK on a reused buffer", &data(gk), &k1, Tol::EXACT);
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
    let device = Device::flex();
    let layer = Sagc::new(&SagcConfig::new(2, 2), Arc::new(topo), &device);
    let wrong = Tensor::<3>::from_data(TensorData::new(vec![0f32; 6], [1, 3, 2]), &device);
    assert!(matches!(layer.forward(wrong), Err(SagcError::Shape { .. })));
}
