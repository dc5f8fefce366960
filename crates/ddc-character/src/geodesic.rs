//! Geodesic distances on a mesh, approximated by shortest paths along its edges (Dijkstra
//! with Euclidean edge lengths).

use crate::error::{check_csr, check_len, CharacterError, Result};
use ddc_core::Mesh;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Undirected adjacency in CSR form: node i's neighbours are
/// `indices[offsets[i]..offsets[i+1]]`, sorted ascending, without self-loops or duplicates.
/// `offsets: [N+1]`, `indices: [nnz]`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Adjacency {
    /// Row starts `[N+1]`.
    pub offsets: Vec<u32>,
    /// Neighbour indices `[nnz]`.
    pub indices: Vec<u32>,
}

impl Adjacency {
    /// From undirected edges over `n` nodes (either orientation, duplicates and self-loops
    /// dropped).
    pub fn from_edges(n: usize, edges: &[(u32, u32)]) -> Result<Adjacency> {
        let mut lists = vec![Vec::new(); n];
        for (e, &(a, b)) in edges.iter().enumerate() {
            for v in [a, b] {
                if v as usize >= n {
                    return Err(CharacterError::IndexOutOfRange {
                        what: "edge",
                        index: e,
                        value: v as usize,
                        bound: n,
                    });
                }
            }
            if a != b {
                lists[a as usize].push(b);
                lists[b as usize].push(a);
            }
        }
        Ok(Self::from_lists_unchecked(lists))
    }

    /// The vertex adjacency of a mesh (its face edges): the mesh-side input of [`crate::Rings`]
    /// for DeltaNet.
    pub fn from_mesh(mesh: &Mesh) -> Result<Adjacency> {
        Self::from_edges(mesh.vertex_count(), &mesh.edges())
    }

    /// From per-node neighbour lists `[N][*]` (e.g. [`Mesh::adjacency`]), made symmetric.
    pub fn from_lists(lists: &[Vec<u32>]) -> Result<Adjacency> {
        let edges: Vec<(u32, u32)> = lists
            .iter()
            .enumerate()
            .flat_map(|(i, l)| l.iter().map(move |&j| (i as u32, j)))
            .collect();
        Self::from_edges(lists.len(), &edges)
    }

    fn from_lists_unchecked(mut lists: Vec<Vec<u32>>) -> Adjacency {
        let mut adj = Adjacency {
            offsets: Vec::with_capacity(lists.len() + 1),
            indices: Vec::new(),
        };
        adj.offsets.push(0);
        for l in &mut lists {
            l.sort_unstable();
            l.dedup();
            adj.indices.extend_from_slice(l);
            adj.offsets.push(adj.indices.len() as u32);
        }
        adj
    }

    /// Checks the CSR layout and that every index is < the node count.
    pub fn validate(&self) -> Result<()> {
        check_csr(
            "adjacency",
            &self.offsets,
            self.indices.len(),
            self.indices.len(),
        )?;
        let n = self.len();
        match self.indices.iter().position(|&v| v as usize >= n) {
            Some(e) => Err(CharacterError::IndexOutOfRange {
                what: "adjacency entry",
                index: e,
                value: self.indices[e] as usize,
                bound: n,
            }),
            None => Ok(()),
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Node i's neighbours (sorted). Panics when i ≥ `len()`, like slice indexing.
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Connected component id per node `[N]` (ids in order of each component's smallest node)
    /// and the number of components.
    pub fn components(&self) -> (Vec<u32>, usize) {
        let n = self.len();
        let mut comp = vec![u32::MAX; n];
        let mut count = 0;
        let mut stack = Vec::new();
        for s in 0..n {
            if comp[s] != u32::MAX {
                continue;
            }
            comp[s] = count as u32;
            stack.push(s);
            while let Some(v) = stack.pop() {
                for &u in self.neighbors(v) {
                    if comp[u as usize] == u32::MAX {
                        comp[u as usize] = count as u32;
                        stack.push(u as usize);
                    }
                }
            }
            count += 1;
        }
        (comp, count)
    }
}

/// A mesh's vertex graph with edge lengths, and reusable Dijkstra state.
#[derive(Debug, Clone)]
pub struct EdgeGraph {
    /// The vertex adjacency.
    pub adjacency: Adjacency,
    /// Euclidean length per CSR entry: `[nnz]`.
    pub lengths: Vec<f32>,
}

/// A heap entry ordered by ascending distance (then vertex, for determinism).
#[derive(Clone, Copy, PartialEq)]
struct Entry(f32, u32);
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
    }
}

impl EdgeGraph {
    /// The edge graph of `mesh` (its face edges, lengths from `positions`).
    pub fn from_mesh(mesh: &Mesh) -> Result<EdgeGraph> {
        let n = mesh.positions.len();
        let adjacency = Adjacency::from_edges(n, &mesh.edges())?;
        let mut lengths = Vec::with_capacity(adjacency.indices.len());
        for i in 0..n {
            for &j in adjacency.neighbors(i) {
                lengths.push(mesh.positions[i].distance(mesh.positions[j as usize]));
            }
        }
        Ok(EdgeGraph { adjacency, lengths })
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.adjacency.len()
    }

    /// True when there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.adjacency.is_empty()
    }

    /// Multi-source Dijkstra: distance to the nearest source and that source's label per
    /// vertex (`f32::INFINITY` / `u32::MAX` where unreachable). `sources`: `(vertex, label)`.
    pub fn nearest_sources(&self, sources: &[(u32, u32)]) -> (Vec<f32>, Vec<u32>) {
        let n = self.len();
        let mut dist = vec![f32::INFINITY; n];
        let mut label = vec![u32::MAX; n];
        let mut heap = BinaryHeap::new();
        for &(v, l) in sources {
            if (v as usize) < n && dist[v as usize] > 0.0 {
                dist[v as usize] = 0.0;
                label[v as usize] = l;
                heap.push(Entry(0.0, v));
            }
        }
        self.relax(&mut heap, &mut dist, &mut label);
        (dist, label)
    }

    /// Lowers `dist: [N]` with the distances from `source` (incremental farthest-point
    /// sampling): only vertices that get closer are visited.
    pub fn lower_distances(&self, source: u32, dist: &mut [f32]) -> Result<()> {
        check_len("distance buffer", self.len(), dist.len())?;
        self.check_source(source)?;
        let mut label: Vec<u32> = Vec::new();
        let mut heap = BinaryHeap::new();
        if let Some(d) = dist.get_mut(source as usize) {
            *d = 0.0;
            heap.push(Entry(0.0, source));
        }
        self.relax(&mut heap, dist, &mut label);
        Ok(())
    }

    fn check_source(&self, source: u32) -> Result<()> {
        if (source as usize) < self.len() {
            Ok(())
        } else {
            Err(CharacterError::IndexOutOfRange {
                what: "Dijkstra source",
                index: 0,
                value: source as usize,
                bound: self.len(),
            })
        }
    }

    /// Core loop; `label` is propagated when non-empty.
    fn relax(&self, heap: &mut BinaryHeap<Entry>, dist: &mut [f32], label: &mut [u32]) {
        while let Some(Entry(d, v)) = heap.pop() {
            let v = v as usize;
            if d > dist[v] {
                continue;
            }
            let r = self.adjacency.offsets[v] as usize..self.adjacency.offsets[v + 1] as usize;
            for (&u, &len) in self.adjacency.indices[r.clone()]
                .iter()
                .zip(&self.lengths[r])
            {
                let nd = d + len;
                if nd < dist[u as usize] {
                    dist[u as usize] = nd;
                    if !label.is_empty() {
                        label[u as usize] = label[v];
                    }
                    heap.push(Entry(nd, u));
                }
            }
        }
    }

    /// Single-source Dijkstra visiting vertices in order of distance; `visit(v, d)` returns
    /// `false` to stop. `scratch` must hold `[N]` infinities and is restored before returning.
    pub fn visit_from(
        &self,
        source: u32,
        scratch: &mut [f32],
        mut visit: impl FnMut(u32, f32) -> bool,
    ) -> Result<()> {
        check_len("Dijkstra scratch", self.len(), scratch.len())?;
        self.check_source(source)?;
        let mut touched = vec![source];
        let mut heap = BinaryHeap::new();
        scratch[source as usize] = 0.0;
        heap.push(Entry(0.0, source));
        while let Some(Entry(d, v)) = heap.pop() {
            let vi = v as usize;
            if d > scratch[vi] {
                continue;
            }
            if !visit(v, d) {
                break;
            }
            let r = self.adjacency.offsets[vi] as usize..self.adjacency.offsets[vi + 1] as usize;
            for (&u, &len) in self.adjacency.indices[r.clone()]
                .iter()
                .zip(&self.lengths[r])
            {
                let nd = d + len;
                if nd < scratch[u as usize] {
                    if scratch[u as usize].is_infinite() {
                        touched.push(u);
                    }
                    scratch[u as usize] = nd;
                    heap.push(Entry(nd, u));
                }
            }
        }
        for t in touched {
            scratch[t as usize] = f32::INFINITY;
        }
        Ok(())
    }
}
