//! A node order with locality: [`locality_order`] numbers a graph's nodes so that nodes close
//! in the graph get close ids, and [`SagcGraph::permuted`] renumbers a graph by it.
//!
//! Why: the inference kernels sum, for each output node, the rows of its R-ring neighbours.
//! A template's vertex order is whatever the modelling tool wrote (a farthest-point sample for
//! the embedded graph): in a random order each neighbour row is a cache miss, and on a 2-core
//! AVX2 machine a paper-scale DeltaNet frame took 1.5× as long as in a ring order. In a ring
//! order (rows of a grid) the 3-ring of a node still spans seven rows of the grid, ~33 KiB of
//! 16-feature rows, the size of L1. Recursive bisection keeps every run of consecutive ids a
//! compact patch at every scale, so the neighbourhoods of a run of nodes share their rows in
//! L1, whatever order the nodes came in.

use crate::SagcGraph;

/// A permutation `order` (new id → old id) of the nodes of `graph` in Cuthill–McKee order:
/// breadth first from a pseudo-peripheral node (the last node reached from node 0, searched
/// from again), each node's unvisited neighbours in their row's order; each part of a
/// disconnected graph in turn. Deterministic.
///
/// Breadth-first levels are the wavefronts of a sweep over the surface: a node's R-ring lies in
/// the levels next to its own, so consecutive nodes read neighbour rows from a few runs of
/// consecutive ids, which the hardware prefetcher streams (a recursive bisection into compact
/// patches was measured ~4 % slower than a tube's ring order, which is exactly this order).
pub fn locality_order(graph: &SagcGraph) -> Vec<u32> {
    let n = graph.num_nodes();
    let mut bfs = Bfs::new(n);
    let mut order = Vec::with_capacity(n);
    let mut placed = vec![false; n];
    for s in 0..n as u32 {
        if placed[s as usize] {
            continue;
        }
        // The part of s, searched from its far end.
        let far = *bfs.component(graph, s).last().unwrap_or(&s);
        let far = *bfs.component(graph, far).last().unwrap_or(&far);
        for &v in bfs.component(graph, far) {
            placed[v as usize] = true;
            order.push(v);
        }
    }
    order
}

/// Breadth-first search, with its buffers kept between calls.
struct Bfs {
    seen: Vec<u32>,
    stamp: u32,
    visit: Vec<u32>,
}

impl Bfs {
    fn new(n: usize) -> Self {
        Self {
            seen: vec![0; n],
            stamp: 0,
            visit: Vec::with_capacity(n),
        }
    }

    /// The nodes reachable from `start` over `graph`'s rows, in breadth-first order.
    fn component(&mut self, graph: &SagcGraph, start: u32) -> &[u32] {
        self.stamp += 1;
        self.visit.clear();
        self.seen[start as usize] = self.stamp;
        self.visit.push(start);
        let mut head = 0;
        while head < self.visit.len() {
            let v = self.visit[head];
            head += 1;
            for &u in graph.row(v as usize).0 {
                if self.seen[u as usize] != self.stamp {
                    self.seen[u as usize] = self.stamp;
                    self.visit.push(u);
                }
            }
        }
        &self.visit
    }
}

impl SagcGraph {
    /// This graph with its nodes renumbered: new node k is old node `order[k]` (`order` a
    /// permutation of 0..N, e.g. [`locality_order`]); each row's entries sorted by new id, the
    /// weights following their entries. `None` when `order` is not a permutation of the nodes.
    pub fn permuted(&self, order: &[u32]) -> Option<SagcGraph> {
        let n = self.num_nodes();
        let new_id = inverse(order, n)?;
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0u32);
        let (mut neighbors, mut weights) = (
            Vec::with_capacity(self.nnz()),
            Vec::with_capacity(self.nnz()),
        );
        let mut row: Vec<(u32, f32)> = Vec::new();
        for &old in order {
            let (nb, w) = self.row(old as usize);
            row.clear();
            row.extend(
                nb.iter()
                    .map(|&l| new_id[l as usize])
                    .zip(w.iter().copied()),
            );
            row.sort_unstable_by_key(|&(l, _)| l);
            neighbors.extend(row.iter().map(|&(l, _)| l));
            weights.extend(row.iter().map(|&(_, w)| w));
            offsets.push(neighbors.len() as u32);
        }
        SagcGraph::new(offsets, neighbors, weights).ok()
    }
}

/// The inverse of the permutation `order` of 0..n (`inverse[order[k]] = k`), or `None` when
/// `order` is not one.
pub fn inverse(order: &[u32], n: usize) -> Option<Vec<u32>> {
    if order.len() != n {
        return None;
    }
    let mut inv = vec![u32::MAX; n];
    for (k, &old) in order.iter().enumerate() {
        let slot = inv.get_mut(old as usize)?;
        if *slot != u32::MAX {
            return None;
        }
        *slot = k as u32;
    }
    Some(inv)
}

/// Mean over the graph's entries of |k − l| (how far apart in memory a node's neighbours are).
pub fn mean_neighbour_distance(graph: &SagcGraph) -> f64 {
    let mut sum = 0f64;
    for k in 0..graph.num_nodes() {
        sum += graph
            .row(k)
            .0
            .iter()
            .map(|&l| (k as f64 - l as f64).abs())
            .sum::<f64>();
    }
    sum / graph.nnz().max(1) as f64
}
