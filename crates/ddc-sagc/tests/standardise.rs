//! [`InputStandardisation`]: μ and σ against their definition, the folded bias against the sum
//! of Eq. 5 written out, and the folded network on raw inputs against the trained one on
//! standardised inputs (EGNet's and DeltaNet's shapes); errors.

mod common;

use std::sync::Arc;

use common::{weights, Shape};
use ddc_sagc::mesh::{grid_adjacency, ring_graph};
use ddc_sagc::{InputStandardisation, PlainSagcn, Precision, SagcTopology};
use ddc_testkit::signed_values;

const EG: Shape = Shape {
    nodes: 48,
    rings: 2,
    input: 18,
    hidden: 16,
    output: 6,
    before: 1,
    after: 1,
    dense: false,
    batch_norm: true,
};

/// Frames of `[N·H]` whose features have per-node offsets and spreads of very different
/// sizes (as M_eg's rotations and translations do), one feature almost constant.
fn frames(shape: Shape, count: usize) -> Vec<Vec<f32>> {
    let (n, h) = (shape.nodes, shape.input);
    (0..count)
        .map(|f| {
            signed_values(n * h, 77 + f as u64)
                .iter()
                .enumerate()
                .map(|(j, v)| {
                    let (node, i) = (j / h, j % h);
                    let offset = 0.5 * node as f32 / n as f32 + i as f32;
                    let spread = if i == 3 { 1e-7 } else { 0.01 * (1 + i) as f32 };
                    offset + spread * v
                })
                .collect()
        })
        .collect()
}

fn topology(shape: Shape) -> Arc<SagcTopology> {
    let adjacency = grid_adjacency(8, shape.nodes / 8);
    Arc::new(SagcTopology::sparse(ring_graph(&adjacency, shape.rings).unwrap()).unwrap())
}

#[test]
fn mean_and_scale_follow_their_definition() {
    let samples = frames(EG, 9);
    let s = InputStandardisation::of(&samples, EG.input).unwrap();
    let (len, h, count) = (samples[0].len(), EG.input, samples.len() as f64);
    let mut widest = vec![0.0f64; h];
    let mut var = vec![0.0f64; len];
    for j in 0..len {
        let m = samples.iter().map(|x| f64::from(x[j])).sum::<f64>() / count;
        var[j] = samples
            .iter()
            .map(|x| (f64::from(x[j]) - m).powi(2))
            .sum::<f64>()
            / count;
        widest[j % h] = widest[j % h].max(var[j].sqrt());
        let dm = (f64::from(s.mean[j]) - m).abs();
        assert!(
            dm <= 1e-6 * m.abs().max(1.0),
            "mean {j}: {} vs {m}",
            s.mean[j]
        );
    }
    for j in 0..len {
        let m = samples.iter().map(|x| f64::from(x[j])).sum::<f64>() / count;
        let eps = (1e-2 * widest[j % h]).max(1e-3 * m.abs()).max(1e-6);
        let want = (var[j] + eps * eps).sqrt();
        let got = f64::from(s.scale[j]);
        assert!(
            (got - want).abs() <= 1e-3 * want,
            "scale {j}: {got} vs {want} (difference {})",
            got - want
        );
    }
    // The almost-constant feature (≈ 3) is held at a thousandth of its size, not blown up.
    assert!(
        s.scale[3] >= 2.9e-3,
        "scale of the constant feature {}",
        s.scale[3]
    );
    let mut x = samples[0].clone();
    s.apply(&mut x);
    assert!(
        x.iter().all(|v| v.abs() < 10.0),
        "standardised values stay small"
    );
}

#[test]
fn folded_bias_is_the_sum_of_eq5_written_out() {
    let w = weights(EG, 3);
    let topo = topology(EG);
    let s = InputStandardisation::of(&frames(EG, 5), EG.input).unwrap();
    let folded = s.fold(&w, &topo).unwrap();
    let (n, h, fo) = (EG.nodes, EG.input, EG.hidden);
    let graph = topo.graph().unwrap();
    for k in 0..n {
        let (ls, a) = graph.row(k);
        for o in 0..fo {
            let mut want = f64::from(w.input_layer.bias[k * fo + o]);
            for (&l, &a) in ls.iter().zip(a) {
                let l = l as usize;
                for i in 0..h {
                    let j = l * h + i;
                    let kernel = f64::from(w.input_layer.kernels[j * fo + o]);
                    want -= f64::from(a) * kernel * f64::from(s.mean[j] / s.scale[j]);
                }
            }
            let got = f64::from(folded.input_layer.bias[k * fo + o]);
            assert!(
                (got - want).abs() <= 1e-4 * want.abs().max(1.0),
                "bias of node {k}, output {o}: {got} vs {want} (difference {})",
                got - want
            );
        }
    }
}

fn check_fold(shape: Shape) {
    let w = weights(shape, 5);
    let topo = topology(shape);
    let samples = frames(shape, 7);
    let s = InputStandardisation::of(&samples, shape.input).unwrap();
    let folded = s.fold(&w, &topo).unwrap();
    let mut trained = PlainSagcn::new(&w, topo.clone(), Precision::F32).unwrap();
    let mut shipped = PlainSagcn::new(&folded, topo, Precision::F32).unwrap();
    for raw in &samples {
        let mut standardised = raw.clone();
        s.apply(&mut standardised);
        let want = trained.run(&standardised).unwrap().to_vec();
        let got = shipped.run(raw).unwrap();
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                (g - w).abs() <= 2e-4 * w.abs().max(1.0),
                "{shape:?}: output {i}: folded {g}, trained {w} (difference {})",
                g - w
            );
        }
    }
}

#[test]
fn folded_network_on_raw_inputs_is_the_trained_one_on_standardised_inputs() {
    check_fold(EG);
    check_fold(Shape {
        input: 9,
        output: 3,
        dense: true,
        batch_norm: false,
        ..EG
    });
}

#[test]
fn mismatched_sizes_are_errors() {
    let samples = frames(EG, 3);
    assert!(InputStandardisation::of(&[], EG.input).is_err());
    assert!(InputStandardisation::of(&samples, 0).is_err());
    assert!(
        InputStandardisation::of(&samples, 7).is_err(),
        "N·H not a multiple of 7"
    );
    let mut ragged = samples.clone();
    ragged[1].pop();
    assert!(InputStandardisation::of(&ragged, EG.input).is_err());
    let s = InputStandardisation::of(&samples, EG.input).unwrap();
    let other = Shape { input: 9, ..EG };
    assert!(s.fold(&weights(other, 1), &topology(other)).is_err());
}
