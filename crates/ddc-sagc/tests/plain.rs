//! [`PlainSagcn`] against the SAGCN written out by definition (f64, exact exp), on every
//! instruction set this machine has (each forced in turn, the ones it lacks printed as
//! skipped), at f32, bf16 and bf16-on-AMX, for batches and single samples; errors.

mod common;

use std::sync::Arc;

use common::{weights, Shape};
use ddc_sagc::mesh::{grid_adjacency, ring_graph};
use ddc_sagc::{
    BatchNormWeights, Isa, IsaLevel, LayerWeights, PlainSagcn, Precision, SagcError, SagcGraph,
    SagcTopology, SagcnWeights,
};

/// EGNet's shape: batch norm, no dense block, 6(F+1) → 6.
const EG: Shape = Shape {
    nodes: 154,
    rings: 2,
    input: 18,
    hidden: 16,
    output: 6,
    before: 2,
    after: 2,
    dense: false,
    batch_norm: true,
};

/// DeltaNet's shape: the dense block, no batch norm, 3(F+1) → 3.
const DELTA: Shape = Shape {
    dense: true,
    batch_norm: false,
    input: 9,
    output: 3,
    ..EG
};

/// DeltaNet's shape with batch norm as well (every batch-norm slot, the dense block's too).
const DELTA_BN: Shape = Shape {
    batch_norm: true,
    ..DELTA
};

/// 14 × 11 grid: 154 nodes, an odd last AMX block, local node order.
fn adjacency() -> Vec<Vec<u32>> {
    grid_adjacency(14, 11)
}

fn rings(w: &SagcnWeights) -> Arc<SagcTopology> {
    let g = ring_graph(&adjacency(), w.rings).expect("rings");
    Arc::new(SagcTopology::sparse(g).expect("topology"))
}

/// Node-major inputs `[N, B, H]` in [-2, 2).
fn inputs(n: usize, batch: usize, h: usize, seed: u64) -> Vec<f32> {
    ddc_testkit::signed_values(n * batch * h, seed)
        .into_iter()
        .map(|v| 2.0 * v)
        .collect()
}

/// Eq. 5 (unlabelled) in f64: `x: [N, H]` → `[N, H']` over `graph` (or the dense block).
fn sagc(layer: &LayerWeights, graph: Option<&SagcGraph>, n: usize, x: &[f64]) -> Vec<f64> {
    let (fi, fo) = (layer.fin, layer.fout);
    let h: Vec<f64> = (0..n)
        .flat_map(|l| {
            (0..fo).map(move |o| {
                (0..fi)
                    .map(|i| layer.kernels[(l * fi + i) * fo + o] as f64 * x[l * fi + i])
                    .sum::<f64>()
            })
        })
        .collect();
    let mut y = vec![0f64; n * fo];
    for k in 0..n {
        let pairs: Vec<(usize, f64)> = match graph {
            Some(g) => {
                let (nb, a) = g.row(k);
                nb.iter()
                    .map(|&l| l as usize)
                    .zip(a.iter().map(|&v| v as f64))
                    .collect()
            }
            None => (0..n).map(|l| (l, 1.0)).collect(),
        };
        for o in 0..fo {
            let s: f64 = pairs.iter().map(|&(l, a)| a * h[l * fo + o]).sum();
            y[k * fo + o] = layer.bias[k * fo + o] as f64 + s;
        }
    }
    y
}

/// ELU(BN(x)) with the running statistics, exactly.
fn act(bn: Option<&BatchNormWeights>, alpha: f64, x: &[f64], h: usize) -> Vec<f64> {
    x.iter()
        .enumerate()
        .map(|(i, &v)| {
            let v = match bn {
                Some(b) => {
                    let f = i % h;
                    let var = b.running_var[f] as f64 + b.epsilon as f64;
                    (v - b.running_mean[f] as f64) / var.sqrt() * b.gamma[f] as f64
                        + b.beta[f] as f64
                }
                None => v,
            };
            if v > 0.0 {
                v
            } else {
                alpha * v.exp_m1()
            }
        })
        .collect()
}

/// The SAGCN by definition for one sample `x: [N, H_input]`.
fn reference(w: &SagcnWeights, graph: &SagcGraph, x: &[f32]) -> Vec<f32> {
    let (n, h, a) = (w.nodes, w.hidden, w.elu_alpha as f64);
    let x: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    let mut t = sagc(&w.input_layer, Some(graph), n, &x);
    let residual = |t: &mut Vec<f64>, blocks: &[ddc_sagc::BlockWeights]| {
        for b in blocks {
            let u = sagc(&b.conv1, Some(graph), n, &act(b.bn1.as_ref(), a, t, h));
            let u = sagc(&b.conv2, Some(graph), n, &act(b.bn2.as_ref(), a, &u, h));
            t.iter_mut().zip(u).for_each(|(s, v)| *s += v);
        }
    };
    residual(&mut t, &w.before);
    if let Some(d) = &w.dense {
        let u = sagc(&d.conv, None, n, &act(d.bn.as_ref(), a, &t, h));
        if w.dense_skip {
            t.iter_mut().zip(u).for_each(|(s, v)| *s += v);
        } else {
            t = u;
        }
    }
    residual(&mut t, &w.after);
    sagc(&w.output_layer, Some(graph), n, &act(None, a, &t, h))
        .into_iter()
        .map(|v| v as f32)
        .collect()
}

/// Every level with whether it ran, printed per test.
fn isas(test: &str) -> Vec<Isa> {
    let mut out = Vec::new();
    for level in IsaLevel::ALL {
        match Isa::new(level) {
            Some(isa) => {
                eprintln!("{test}: sagc isa {level}: tested");
                out.push(isa);
            }
            None => eprintln!("{test}: sagc isa {level}: skipped (CPU or OS lacks it)"),
        }
    }
    out
}

/// Largest |a − b| with its index.
fn worst(a: &[f32], b: &[f32]) -> (f32, usize) {
    assert_eq!(a.len(), b.len(), "lengths");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .enumerate()
        .fold(
            (0f32, 0),
            |m, (i, d)| if d > m.0 || d.is_nan() { (d, i) } else { m },
        )
}

/// Sample j's rows `[N, H]` of a node-major batch `[N, B, H]`.
fn sample(batch: &[f32], n: usize, b: usize, h: usize, j: usize) -> Vec<f32> {
    (0..n)
        .flat_map(|l| batch[(l * b + j) * h..(l * b + j + 1) * h].to_vec())
        .collect()
}

#[test]
fn plain_network_matches_the_definition_on_every_isa() {
    let graph = ring_graph(&adjacency(), 2).expect("rings");
    for (name, shape) in [
        ("egnet", EG),
        ("deltanet", DELTA),
        ("deltanet+bn", DELTA_BN),
    ] {
        let w = weights(shape, 1);
        let x = inputs(w.nodes, 1, w.input, 2);
        let want = reference(&w, &graph, &x);
        let scale = want.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
        for isa in isas(&format!("plain_network_matches_the_definition {name}")) {
            let mut p = PlainSagcn::new(&w, rings(&w), Precision::F32)
                .expect("plain")
                .with_isa(isa);
            let got = p.run(&x).expect("run");
            let (d, at) = worst(got, &want);
            assert!(
                d <= 1e-5 * scale,
                "{name} on {isa}: index {at}: {} vs {}, difference {d} (scale {scale})",
                got[at],
                want[at]
            );
        }
    }
}

/// Each instruction set's batched and single-sample outputs equal the portable loops' at the
/// same precision; on AMX, the tiles' batch rows equal their single frames and stay within
/// bf16 precision of f32.
#[test]
fn plain_isas_agree_for_batches_and_single_samples() {
    let batch = 19;
    for (name, shape) in [("egnet", EG), ("deltanet", DELTA)] {
        let w = weights(shape, 3);
        let n = w.nodes;
        let x = inputs(n, batch, w.input, 4);
        let run = |precision, isa| {
            let mut p = PlainSagcn::new(&w, rings(&w), precision)
                .expect("plain")
                .with_batch_capacity(batch)
                .with_isa(isa);
            let batched = p.run_batch(&x, batch).expect("batch").to_vec();
            let single = p
                .run(&sample(&x, n, batch, w.input, 0))
                .expect("run")
                .to_vec();
            (batched, single, p.isa())
        };
        for isa in isas(&format!("plain_isas_agree {name}")) {
            for precision in [Precision::F32, Precision::Bf16] {
                let (b0, s0, _) = run(precision, Isa::portable());
                let (b1, s1, ran) = run(precision, isa);
                let scale = b0.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
                for (what, a, b) in [("batch", &b1, &b0), ("single", &s1, &s0)] {
                    let (d, at) = worst(a, b);
                    assert!(
                        d <= 1e-5 * scale,
                        "{name} {precision:?} {what} on {ran}: index {at}: {} vs {}, difference {d}",
                        a[at],
                        b[at]
                    );
                }
            }
            let (bt, st, ran) = run(Precision::Bf16Amx, isa);
            // Both graphs have a local node order: on AMX the tiles run.
            let want = if isa.level() == IsaLevel::Amx {
                "avx512+amx"
            } else {
                isa.at_most(IsaLevel::Avx512).name()
            };
            assert_eq!(ran, want, "{name}: Bf16Amx on {isa}");
            let (d, at) = worst(&sample(&bt, n, batch, w.output, 0), &st);
            assert!(
                d <= 1e-6,
                "{name} Bf16Amx on {ran}: batch row 0 vs single at {at}: {d}"
            );
            let (f32s, _, _) = run(Precision::F32, Isa::portable());
            let scale = f32s.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
            let (d, at) = worst(&bt, &f32s);
            println!("{name} Bf16Amx on {ran}: error {d:.3e} at {at} of max |y| {scale:.3e}");
            assert!(
                d < 0.03 * scale,
                "{name} Bf16Amx on {ran}: {d} at {at} vs scale {scale}"
            );
        }
    }
}

/// `run_batch` on node-major samples equals `run` on each sample, above the kernels' row
/// blocks (16 samples per product pass, 8 per neighbour sum on AVX-512, 2 on AVX2), at every
/// precision and on every instruction set.
#[test]
fn plain_batch_equals_single_samples() {
    for isa in isas("plain_batch_equals_single_samples") {
        batch_equals_single_samples(isa);
    }
}

fn batch_equals_single_samples(isa: Isa) {
    for batch in [3, 19] {
        for precision in [Precision::F32, Precision::Bf16, Precision::Bf16Amx] {
            for shape in [EG, DELTA] {
                let w = weights(shape, 5);
                let (n, hi, ho) = (w.nodes, w.input, w.output);
                let x = inputs(n, batch, hi, 6);
                let mut p = PlainSagcn::new(&w, rings(&w), precision)
                    .expect("plain")
                    .with_batch_capacity(batch)
                    .with_isa(isa);
                let got = p.run_batch(&x, batch).expect("batch").to_vec();
                for j in 0..batch {
                    let want = p.run(&sample(&x, n, batch, hi, j)).expect("run").to_vec();
                    let (d, at) = worst(&sample(&got, n, batch, ho, j), &want);
                    assert!(
                        d <= 1e-6 * (1.0 + want[at].abs()),
                        "{precision:?} on {}: sample {j} of {batch}: index {at}, difference {d}",
                        p.isa()
                    );
                }
                assert!(p.run_batch(&x, batch + 1).is_err(), "above capacity");
                assert!(p.run_batch(&x[1..], batch).is_err(), "short input");
                assert!(p.run_batch(&x, 0).is_err(), "empty batch");
            }
        }
    }
}

/// bf16 weights: within bf16's relative precision of the f32 result; kernels halve, biases
/// stay f32.
#[test]
fn bf16_weights_stay_close_and_halve_the_kernels() {
    for shape in [EG, DELTA] {
        let w = weights(shape, 7);
        let x = inputs(w.nodes, 1, w.input, 8);
        let mut f32s = PlainSagcn::new(&w, rings(&w), Precision::F32).expect("f32");
        let mut bf16 = PlainSagcn::new(&w, rings(&w), Precision::Bf16).expect("bf16");
        let want = f32s.run(&x).expect("run").to_vec();
        let got = bf16.run(&x).expect("run");
        let scale = want.iter().fold(0f32, |m, v| m.max(v.abs()));
        let (d, at) = worst(got, &want);
        assert!(d < 0.03 * scale, "bf16 error {d} at {at} vs scale {scale}");
        let ratio = bf16.weight_bytes() as f64 / f32s.weight_bytes() as f64;
        assert!(
            (0.5..0.6).contains(&ratio),
            "bf16 / f32 weight bytes {ratio}"
        );
    }
}

#[test]
fn mismatched_weights_and_graphs_are_errors() {
    let w = weights(EG, 9);
    // A graph of another size.
    let other = ring_graph(&grid_adjacency(5, 5), 2).expect("rings");
    let other = Arc::new(SagcTopology::sparse(other).expect("topology"));
    assert!(matches!(
        PlainSagcn::new(&w, other, Precision::F32),
        Err(SagcError::Shape { .. })
    ));
    // The dense block as the neighbourhoods.
    let dense = Arc::new(SagcTopology::dense(w.nodes));
    assert!(matches!(
        PlainSagcn::new(&w, dense, Precision::F32),
        Err(SagcError::Shape { .. })
    ));
    // Weights inconsistent in themselves.
    let mut bad = w.clone();
    bad.after[0].conv1.bias.pop();
    assert!(matches!(
        PlainSagcn::new(&bad, rings(&w), Precision::F32),
        Err(SagcError::Weights(_))
    ));
    // From an adjacency: the ring radius comes from the weights.
    let mut p = PlainSagcn::from_adjacency(&w, &adjacency(), Precision::F32).expect("plain");
    assert!(
        p.run(&vec![0.0; w.nodes * w.input + 1]).is_err(),
        "long input"
    );
    assert!(PlainSagcn::from_adjacency(&w, &grid_adjacency(3, 3), Precision::F32).is_err());
}

/// An irregular graph in a random node order: 150 random points of the unit square, each
/// linked to its 5 nearest (both ways), so degrees vary and ids carry no locality.
fn random_adjacency(seed: u64) -> Vec<Vec<u32>> {
    let n = 150;
    let v = ddc_testkit::signed_values(2 * n, seed);
    let p: Vec<(f32, f32)> = (0..n).map(|i| (v[2 * i], v[2 * i + 1])).collect();
    let mut adj = vec![Vec::new(); n];
    for i in 0..n {
        let mut by: Vec<(f32, usize)> = (0..n)
            .filter(|&j| j != i)
            .map(|j| ((p[i].0 - p[j].0).powi(2) + (p[i].1 - p[j].1).powi(2), j))
            .collect();
        by.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(_, j) in &by[..5] {
            adj[i].push(j as u32);
            adj[j].push(i as u32);
        }
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    adj
}

/// On an irregular graph in a random order (the network renumbers it for locality inside):
/// every instruction set, one sample and a batch, equals the definition; the batch rows equal
/// single samples.
#[test]
fn plain_network_on_a_random_graph_matches_the_definition_on_every_isa() {
    let adj = random_adjacency(11);
    for (name, shape) in [("egnet", EG), ("deltanet", DELTA)] {
        let w = weights(
            Shape {
                nodes: adj.len(),
                ..shape
            },
            4,
        );
        let graph = ring_graph(&adj, w.rings).expect("rings");
        let topology = Arc::new(SagcTopology::sparse(graph.clone()).expect("topology"));
        let batch = 5;
        let x = inputs(w.nodes, batch, w.input, 9);
        for isa in isas(&format!("plain_network_on_a_random_graph {name}")) {
            for precision in [Precision::F32, Precision::Bf16] {
                let mut p = PlainSagcn::new(&w, topology.clone(), precision)
                    .expect("plain")
                    .with_batch_capacity(batch)
                    .with_isa(isa);
                let many = p.run_batch(&x, batch).expect("batch").to_vec();
                for j in 0..batch {
                    let xj = sample(&x, w.nodes, batch, w.input, j);
                    let want = reference(&w, &graph, &xj);
                    let scale = want.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
                    let tol = match precision {
                        Precision::F32 => 1e-5,
                        _ => 2e-2,
                    } * scale;
                    let one = p.run(&xj).expect("run").to_vec();
                    let (d, at) = worst(&one, &want);
                    assert!(
                        d <= tol,
                        "{name} {precision:?} on {isa}, sample {j}: index {at}: {} vs {}, \
                         difference {d} (scale {scale})",
                        one[at],
                        want[at]
                    );
                    let (d, at) = worst(&sample(&many, w.nodes, batch, w.output, j), &one);
                    assert!(
                        d <= 1e-6 * (1.0 + one[at].abs()),
                        "{name} {precision:?} on {isa}: batch row {j} vs one sample: index \
                         {at}, difference {d}"
                    );
                }
            }
        }
    }
}
