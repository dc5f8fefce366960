//! The node order the plain network runs in (`ddc_sagc::order`): a permutation with
//! locality whatever order the graph came in, graphs and weights renumbered consistently, and
//! a network whose nodes are renumbered giving the same outputs, renumbered.

mod common;

use std::sync::Arc;

use common::{weights, Shape};
use ddc_sagc::mesh::{grid_adjacency, ring_graph};
use ddc_sagc::order::{inverse, locality_order, mean_neighbour_distance};
use ddc_sagc::{Isa, IsaLevel, PlainSagcn, Precision, SagcGraph, SagcTopology};

/// `adj` renumbered: new id of old node i is `perm[i]`.
fn renumbered(adj: &[Vec<u32>], perm: &[u32]) -> Vec<Vec<u32>> {
    let mut out = vec![Vec::new(); adj.len()];
    for (old, list) in adj.iter().enumerate() {
        let mut l: Vec<u32> = list.iter().map(|&u| perm[u as usize]).collect();
        l.sort_unstable();
        out[perm[old] as usize] = l;
    }
    out
}

/// A random permutation of 0..n (Fisher–Yates on the testkit's values).
fn random_permutation(n: usize, seed: u64) -> Vec<u32> {
    let v = ddc_testkit::signed_values(n, seed);
    let mut p: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        let j = (((v[i] + 1.0) * 0.5 * (i + 1) as f32) as usize).min(i);
        p.swap(i, j);
    }
    p
}

#[test]
fn the_locality_order_undoes_a_shuffle() {
    let grid = grid_adjacency(30, 20);
    let shuffled = renumbered(&grid, &random_permutation(grid.len(), 3));
    let in_grid = ring_graph(&grid, 3).expect("rings");
    let g = ring_graph(&shuffled, 3).expect("rings");
    let order = locality_order(&g);
    assert!(
        inverse(&order, g.num_nodes()).is_some(),
        "not a permutation"
    );
    let ordered = g.permuted(&order).expect("permutation");
    let (d_grid, d_shuffled, d_ordered) = (
        mean_neighbour_distance(&in_grid),
        mean_neighbour_distance(&g),
        mean_neighbour_distance(&ordered),
    );
    eprintln!("mean |k - l|: grid {d_grid:.1}, shuffled {d_shuffled:.1}, ordered {d_ordered:.1}");
    assert!(
        d_ordered <= 1.5 * d_grid && d_ordered * 5.0 < d_shuffled,
        "ordered {d_ordered} against grid {d_grid} and shuffled {d_shuffled}"
    );
    assert_eq!(locality_order(&g), order, "deterministic");
}

#[test]
fn a_permuted_graph_is_the_same_graph_relabelled() {
    let g = ring_graph(
        &renumbered(&grid_adjacency(9, 7), &random_permutation(63, 5)),
        2,
    )
    .expect("rings");
    let order = locality_order(&g);
    let new_id = inverse(&order, g.num_nodes()).expect("permutation");
    let p = g.permuted(&order).expect("permutation");
    for (k, &old) in order.iter().enumerate() {
        let (nb, a) = p.row(k);
        assert!(nb.windows(2).all(|w| w[0] < w[1]), "row {k} sorted");
        let (onb, oa) = g.row(old as usize);
        let mut want: Vec<(u32, u32)> = onb
            .iter()
            .zip(oa)
            .map(|(&l, w)| (new_id[l as usize], w.to_bits()))
            .collect();
        want.sort_unstable();
        let got: Vec<(u32, u32)> = nb.iter().zip(a).map(|(&l, w)| (l, w.to_bits())).collect();
        assert_eq!(got, want, "row {k} (old {old})");
    }
    assert!(g.permuted(&[0, 1]).is_none(), "too short");
    let mut twice = order.clone();
    twice[1] = twice[0];
    assert!(g.permuted(&twice).is_none(), "not a permutation");
}

/// The shapes of EGNet and DeltaNet at 63 nodes.
const SHAPES: [(&str, Shape); 2] = [
    (
        "egnet",
        Shape {
            nodes: 63,
            rings: 2,
            input: 18,
            hidden: 16,
            output: 6,
            before: 1,
            after: 1,
            dense: false,
            batch_norm: true,
        },
    ),
    (
        "deltanet",
        Shape {
            nodes: 63,
            rings: 2,
            input: 9,
            hidden: 16,
            output: 3,
            before: 1,
            after: 1,
            dense: true,
            batch_norm: false,
        },
    ),
];

#[test]
fn a_renumbered_network_gives_the_renumbered_outputs() {
    let grid = grid_adjacency(9, 7);
    let perm = random_permutation(grid.len(), 8);
    // order[new] = old for the weights: new node perm[i] is old node i.
    let order = inverse(&perm, grid.len()).expect("permutation");
    let shuffled = renumbered(&grid, &perm);
    for (name, shape) in SHAPES {
        let w = weights(shape, 2);
        let ws = w.permuted(&order);
        let topo = |adj: &[Vec<u32>]| -> Arc<SagcTopology> {
            let g: SagcGraph = ring_graph(adj, w.rings).expect("rings");
            Arc::new(SagcTopology::sparse(g).expect("topology"))
        };
        let (hi, ho, n) = (w.input, w.output, w.nodes);
        for batch in [1, 3] {
            let x = ddc_testkit::signed_values(n * batch * hi, 4);
            let xs: Vec<f32> = order
                .iter()
                .flat_map(|&old| x[old as usize * batch * hi..][..batch * hi].to_vec())
                .collect();
            for level in IsaLevel::ALL {
                let Some(isa) = Isa::new(level) else {
                    eprintln!("renumbered {name}: sagc isa {level}: skipped (CPU lacks it)");
                    continue;
                };
                for precision in [Precision::F32, Precision::Bf16] {
                    let run = |w, t, x: &[f32]| {
                        PlainSagcn::new(w, t, precision)
                            .expect("plain")
                            .with_batch_capacity(batch)
                            .with_isa(isa)
                            .run_batch(x, batch)
                            .expect("run")
                            .to_vec()
                    };
                    let a = run(&w, topo(&grid), &x);
                    let b = run(&ws, topo(&shuffled), &xs);
                    for (new, &old) in order.iter().enumerate() {
                        let (ra, rb) = (
                            &a[old as usize * batch * ho..][..batch * ho],
                            &b[new * batch * ho..][..batch * ho],
                        );
                        for (i, (p, q)) in ra.iter().zip(rb).enumerate() {
                            assert!(
                                (p - q).abs() <= 1e-5 * (1.0 + p.abs()),
                                "{name} {precision:?} on {isa}, batch {batch}: node {old} \
                                 (renumbered {new}) value {i}: {p} vs {q}"
                            );
                        }
                    }
                }
            }
        }
    }
}
