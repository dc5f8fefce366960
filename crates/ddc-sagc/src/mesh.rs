//! Mesh helpers: [`ring_graph`], the R-ring neighbourhoods of an adjacency with the weights of
//! Eq. 6, unlabelled (how every network's graph is built from the character's mesh or embedded
//! graph, in training and in the runtime alike), and [`grid_adjacency`], a triangulated grid for
//! tests and benchmarks (a 3-ring of its valence-6 interior has 37 entries per row, the sparsity
//! of a body template).

use std::collections::VecDeque;

use crate::{SagcError, SagcGraph};

/// Vertex adjacency of an `nx × ny` grid whose quads are split along one diagonal, so that
/// interior vertices have valence 6. Returns one sorted neighbour list per vertex.
pub fn grid_adjacency(nx: usize, ny: usize) -> Vec<Vec<u32>> {
    let id = |i: usize, j: usize| (j * nx + i) as u32;
    let mut adj = vec![Vec::new(); nx * ny];
    let mut link = |a: u32, b: u32| {
        adj[a as usize].push(b);
        adj[b as usize].push(a);
    };
    for j in 0..ny {
        for i in 0..nx {
            if i + 1 < nx {
                link(id(i, j), id(i + 1, j));
            }
            if j + 1 < ny {
                link(id(i, j), id(i, j + 1));
            }
            if i + 1 < nx && j + 1 < ny {
                link(id(i, j), id(i + 1, j + 1));
            }
        }
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    adj
}

/// R-ring neighbourhoods of an adjacency by breadth-first search, with the weights a_kl of
/// Eq. 6 (unlabelled).
///
/// The inverse ring value used here is r_kl = R + 1 − ring(k, l) (R + 1 on the node itself, 1
/// on the outermost ring), so that all R rings contribute; rows are sorted by node id.
pub fn ring_graph(adj: &[Vec<u32>], rings: u32) -> Result<SagcGraph, SagcError> {
    let n = adj.len();
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0u32);
    let (mut neighbors, mut values) = (Vec::new(), Vec::new());
    let mut ring = vec![u32::MAX; n];
    let mut queue = VecDeque::new();
    let mut visited = Vec::new();
    for k in 0..n {
        ring[k] = 0;
        visited.push(k as u32);
        queue.push_back(k as u32);
        while let Some(v) = queue.pop_front() {
            let d = ring[v as usize];
            if d == rings {
                continue;
            }
            for &u in &adj[v as usize] {
                if (u as usize) < n && ring[u as usize] == u32::MAX {
                    ring[u as usize] = d + 1;
                    visited.push(u);
                    queue.push_back(u);
                }
            }
        }
        visited.sort_unstable();
        for &l in &visited {
            neighbors.push(l);
            values.push((rings + 1 - ring[l as usize]) as f32);
            ring[l as usize] = u32::MAX;
        }
        visited.clear();
        offsets.push(neighbors.len() as u32);
    }
    SagcGraph::from_inverse_ring_values(offsets, neighbors, &values)
}
