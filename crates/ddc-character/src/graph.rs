//! The embedded graph 𝒢 (paper Sec. 3.1, "Embedded Deformation"): K nodes with rest positions
//! g_k, neighbours N_n(k), radii, and vertex→node weights w_ik of Eq. 2–3 (`eq:vnr`,
//! `eq:vi`).
//!
//! Construction, both ways sharing the same weighting:
//! - [`EmbeddedGraph::from_graph_mesh`]: from a decimated graph OBJ (its vertices are the nodes,
//!   its face edges the graph edges); each node is snapped to the Euclidean-nearest template
//!   vertex;
//! - [`EmbeddedGraph::sample`]: farthest-point sampling by geodesic distance on the template,
//!   per connected component (≥ 1 node each), seeded and deterministic; nodes sit on template
//!   vertices, and two nodes are connected when their geodesic Voronoi regions touch (a mesh
//!   edge joins them).
//!
//! Geodesic distance d is the shortest path along mesh edges ([`crate::geodesic`]) from the
//! node's snapped vertex. Node radius r_k = the largest geodesic distance to a neighbour's
//! snapped vertex (so a node's influence fades out where its neighbours sit); a node without
//! reachable neighbours uses the extent of its Voronoi region (farthest vertex geodesically
//! nearest to it), and at least [`MIN_RADIUS_FRACTION`] of the mean edge length.
//! Weights: with σ_k = r_k/2, w̃_ik = exp(−½(d/σ_k)²) − e⁻² for d < r_k (continuous, zero at
//! the radius), normalised to Σ_k w_ik = 1. A vertex that no node reaches takes its
//! geodesically nearest node (Euclidean nearest when its component has none) with weight 1.

use crate::error::{check_csr, check_len, CharacterError, Result};
use crate::geodesic::{Adjacency, EdgeGraph};
use ddc_core::rng::splitmix64;
use ddc_core::Mesh;
use glam::Vec3;

/// A radius is at least this fraction of the template's mean edge length (a node alone on a
/// one-vertex component would otherwise have radius 0).
pub const MIN_RADIUS_FRACTION: f32 = 0.5;

/// Parameters of [`EmbeddedGraph::sample`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraphParams {
    /// Target node count K (the paper uses ~500 on ~5,000 vertices). Split over connected
    /// components in proportion to their vertex counts, at least one node each, so the total
    /// can exceed the target when there are many tiny components.
    pub target_nodes: usize,
    /// Chooses each component's first node; the same seed gives the same graph.
    pub seed: u64,
}

impl GraphParams {
    /// The paper's ratio of about one node per ten vertices (500 on 5,000), at most 500 and
    /// at least 1.
    pub fn for_vertex_count(n: usize) -> GraphParams {
        GraphParams {
            target_nodes: (n / 10).clamp(1, 500),
            seed: 0,
        }
    }
}

impl Default for GraphParams {
    fn default() -> Self {
        GraphParams {
            target_nodes: 500,
            seed: 0,
        }
    }
}

/// Vertex→node weights w_ik in CSR form: vertex i's nodes are
/// `nodes[offsets[i]..offsets[i+1]]` (ascending) with `weights` summing to 1.
/// `offsets: [N+1]`, `nodes: [nnz]`, `weights: [nnz]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VertexWeights {
    /// Row starts `[N+1]`.
    pub offsets: Vec<u32>,
    /// Node indices k `[nnz]`, ascending per row.
    pub nodes: Vec<u32>,
    /// w_ik `[nnz]`, summing to 1 per row.
    pub weights: Vec<f32>,
}

impl VertexWeights {
    /// Number of vertices N.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Vertex i's `(nodes, weights)`: N_vn(i) and w_ik. Panics when i ≥ `len()`, like slice
    /// indexing.
    pub fn row(&self, i: usize) -> (&[u32], &[f32]) {
        let r = self.offsets[i] as usize..self.offsets[i + 1] as usize;
        (&self.nodes[r.clone()], &self.weights[r])
    }
}

/// The embedded graph of a template with `N` vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct EmbeddedGraph {
    /// Rest positions g_k: `[K]`.
    pub positions: Vec<Vec3>,
    /// Template vertex each node is snapped to: `[K]`. Nodes take its skin weights.
    pub node_vertex: Vec<u32>,
    /// Undirected edges `(k, l)`, k < l, sorted, unique: `[E]`.
    pub edges: Vec<(u32, u32)>,
    /// N_n(k): `offsets [K+1]`, `indices [2E]`.
    pub neighbors: Adjacency,
    /// Node radius r_k in metres: `[K]`.
    pub radius: Vec<f32>,
    /// w_ik: `[N]` rows.
    pub weights: VertexWeights,
}

impl EmbeddedGraph {
    /// Number of nodes K.
    pub fn node_count(&self) -> usize {
        self.positions.len()
    }

    /// Checks the invariants evaluation relies on, so a graph built or edited by hand cannot
    /// make [`crate::deform`] index out of range: `[K]` arrays of equal length, valid CSR
    /// layouts, node indices < K, snapped vertices < N (= `weights.len()`). O(K + N + nnz).
    pub fn validate(&self) -> Result<()> {
        let k = self.positions.len();
        check_len("graph snapped vertices", k, self.node_vertex.len())?;
        check_len("graph radii", k, self.radius.len())?;
        check_len("graph neighbour rows", k + 1, self.neighbors.offsets.len())?;
        self.neighbors.validate()?;
        let w = &self.weights;
        check_csr(
            "graph vertex weights",
            &w.offsets,
            w.nodes.len(),
            w.weights.len(),
        )?;
        let n = w.len();
        let bad = |what, v: &[u32], bound: usize| match v.iter().position(|&x| x as usize >= bound)
        {
            Some(i) => Err(CharacterError::IndexOutOfRange {
                what,
                index: i,
                value: v[i] as usize,
                bound,
            }),
            None => Ok(()),
        };
        bad("graph vertex weight entry", &w.nodes, k)?;
        bad("graph node", &self.node_vertex, n)?;
        for (e, &(a, b)) in self.edges.iter().enumerate() {
            if a as usize >= k || b as usize >= k {
                return Err(CharacterError::IndexOutOfRange {
                    what: "graph edge",
                    index: e,
                    value: a.max(b) as usize,
                    bound: k,
                });
            }
        }
        Ok(())
    }

    /// N_n(k): node k's neighbours, ascending.
    pub fn node_neighbors(&self, k: usize) -> &[u32] {
        self.neighbors.neighbors(k)
    }

    /// From a graph mesh (e.g. the decimated graph OBJ): its vertices are the nodes (rest
    /// positions as given), its face edges the graph edges.
    pub fn from_graph_mesh(template: &Mesh, graph: &Mesh) -> Result<EmbeddedGraph> {
        Self::from_nodes(template, &graph.positions, &graph.edges())
    }

    /// From node positions `[K]` and edges `[E]`; each node is snapped to the Euclidean-nearest
    /// template vertex.
    pub fn from_nodes(
        template: &Mesh,
        nodes: &[Vec3],
        edges: &[(u32, u32)],
    ) -> Result<EmbeddedGraph> {
        check_template(template)?;
        let snapped = nodes
            .iter()
            .enumerate()
            .map(|(k, p)| {
                if !p.is_finite() {
                    return Err(CharacterError::Invalid {
                        what: "graph node",
                        index: k,
                        message: "non-finite position".into(),
                    });
                }
                Ok(nearest_vertex(&template.positions, *p))
            })
            .collect::<Result<Vec<u32>>>()?;
        let eg = EdgeGraph::from_mesh(template)?;
        build(template, &eg, nodes.to_vec(), snapped, edges)
    }

    /// From nodes that sit on given template vertices (`node_vertex: [K]`, e.g. a graph file
    /// written by `ddc character build`), at rest positions `positions: [K]`, with edges `[E]`.
    pub fn from_placed_nodes(
        template: &Mesh,
        positions: &[Vec3],
        node_vertex: &[u32],
        edges: &[(u32, u32)],
    ) -> Result<EmbeddedGraph> {
        check_template(template)?;
        check_len("graph node vertices", positions.len(), node_vertex.len())?;
        let n = template.vertex_count();
        for (k, (&v, p)) in node_vertex.iter().zip(positions).enumerate() {
            if v as usize >= n || !p.is_finite() {
                return Err(CharacterError::Invalid {
                    what: "graph node",
                    index: k,
                    message: format!("on vertex {v} of {n}, at {p}"),
                });
            }
        }
        let eg = EdgeGraph::from_mesh(template)?;
        build(
            template,
            &eg,
            positions.to_vec(),
            node_vertex.to_vec(),
            edges,
        )
    }

    /// Samples about `params.target_nodes` nodes on the template (see the module docs).
    pub fn sample(template: &Mesh, params: &GraphParams) -> Result<EmbeddedGraph> {
        check_template(template)?;
        let eg = EdgeGraph::from_mesh(template)?;
        let node_vertex = farthest_point_sample(&eg, params)?;
        let sources: Vec<(u32, u32)> = node_vertex
            .iter()
            .enumerate()
            .map(|(k, &v)| (v, k as u32))
            .collect();
        let (_, label) = eg.nearest_sources(&sources);
        let mut edges: Vec<(u32, u32)> = Vec::new();
        for v in 0..eg.len() {
            for &u in eg.adjacency.neighbors(v) {
                let (a, b) = (label[v], label[u as usize]);
                if a != b && a != u32::MAX && b != u32::MAX {
                    edges.push((a.min(b), a.max(b)));
                }
            }
        }
        let positions = node_vertex
            .iter()
            .map(|&v| template.positions[v as usize])
            .collect();
        build(template, &eg, positions, node_vertex, &edges)
    }
}

fn check_template(template: &Mesh) -> Result<()> {
    if template.positions.is_empty() {
        return Err(CharacterError::Invalid {
            what: "template",
            index: 0,
            message: "has no vertices".into(),
        });
    }
    for (i, p) in template.positions.iter().enumerate() {
        if !p.is_finite() {
            return Err(CharacterError::Invalid {
                what: "template vertex",
                index: i,
                message: "non-finite position".into(),
            });
        }
    }
    Ok(())
}

fn nearest_vertex(positions: &[Vec3], p: Vec3) -> u32 {
    let mut best = (f32::INFINITY, 0u32);
    for (i, q) in positions.iter().enumerate() {
        let d = q.distance_squared(p);
        if d < best.0 {
            best = (d, i as u32);
        }
    }
    best.1
}

/// Farthest-point sampling by geodesic distance, per connected component.
fn farthest_point_sample(eg: &EdgeGraph, params: &GraphParams) -> Result<Vec<u32>> {
    let n = eg.len();
    let (comp, count) = eg.adjacency.components();
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); count];
    for (v, &c) in comp.iter().enumerate() {
        members[c as usize].push(v as u32);
    }
    // Largest-remainder split of the target, then at least one node and at most the
    // component's vertex count.
    let target = params.target_nodes.max(1) as f64;
    let quotas: Vec<f64> = members
        .iter()
        .map(|m| target * m.len() as f64 / n as f64)
        .collect();
    let mut alloc: Vec<usize> = quotas.iter().map(|q| q.floor() as usize).collect();
    let mut left = params.target_nodes.saturating_sub(alloc.iter().sum());
    let mut order: Vec<usize> = (0..count).collect();
    order.sort_by(|&a, &b| {
        let (ra, rb) = (quotas[a] - quotas[a].floor(), quotas[b] - quotas[b].floor());
        rb.total_cmp(&ra).then(a.cmp(&b))
    });
    for &c in &order {
        if left == 0 {
            break;
        }
        alloc[c] += 1;
        left -= 1;
    }
    let mut dist = vec![f32::INFINITY; n];
    let mut nodes = Vec::new();
    for (c, m) in members.iter().enumerate() {
        let k = alloc[c].clamp(1, m.len());
        // SplitMix64 hashes (ddc_core::rng), so graphs do not depend on a crate's RNG.
        let start = m[(splitmix64(params.seed ^ splitmix64(c as u64)) % m.len() as u64) as usize];
        let mut next = start;
        for _ in 0..k {
            nodes.push(next);
            eg.lower_distances(next, &mut dist)?;
            // Ties go to the smallest vertex index: deterministic.
            let mut best = (-1.0f32, next);
            for &v in m {
                if dist[v as usize] > best.0 {
                    best = (dist[v as usize], v);
                }
            }
            next = best.1;
        }
    }
    Ok(nodes)
}

/// Neighbours, radii and weights for nodes already snapped to template vertices.
fn build(
    template: &Mesh,
    eg: &EdgeGraph,
    positions: Vec<Vec3>,
    node_vertex: Vec<u32>,
    edges: &[(u32, u32)],
) -> Result<EmbeddedGraph> {
    let k_count = positions.len();
    if k_count == 0 {
        return Err(CharacterError::Invalid {
            what: "embedded graph",
            index: 0,
            message: "has no nodes".into(),
        });
    }
    let neighbors = Adjacency::from_edges(k_count, edges)?;
    let mut edge_list: Vec<(u32, u32)> = (0..k_count)
        .flat_map(|k| neighbors.neighbors(k).iter().map(move |&l| (k as u32, l)))
        .filter(|(k, l)| k < l)
        .collect();
    edge_list.sort_unstable();

    let n = eg.len();
    let sources: Vec<(u32, u32)> = node_vertex
        .iter()
        .enumerate()
        .map(|(k, &v)| (v, k as u32))
        .collect();
    let (voronoi_dist, label) = eg.nearest_sources(&sources);
    let mut extent = vec![0.0f32; k_count];
    for v in 0..n {
        if label[v] != u32::MAX {
            let e = &mut extent[label[v] as usize];
            *e = e.max(voronoi_dist[v]);
        }
    }
    let mean_edge = if eg.lengths.is_empty() {
        0.0
    } else {
        eg.lengths.iter().sum::<f32>() / eg.lengths.len() as f32
    };
    let min_radius = (MIN_RADIUS_FRACTION * mean_edge).max(1e-6);

    let mut rows: Vec<Vec<(u32, f32)>> = vec![Vec::new(); n];
    let mut radius = vec![0.0f32; k_count];
    let mut scratch = vec![f32::INFINITY; n];
    let mut stamp = vec![u32::MAX; n];
    let mut settled: Vec<(u32, f32)> = Vec::new();
    for k in 0..k_count {
        // Mark the neighbours' vertices (stamps are per node, so they need no reset). The
        // Dijkstra from node k learns r_k once all of them are settled, then runs on until
        // the distance reaches r_k: one search gives both the radius and the weights.
        let mut pending = 0usize;
        for &l in neighbors.neighbors(k) {
            let v = node_vertex[l as usize] as usize;
            if stamp[v] != k as u32 {
                stamp[v] = k as u32;
                pending += 1;
            }
        }
        let mut far_neighbour = None::<f32>;
        let mut r = if pending == 0 {
            Some(extent[k].max(min_radius))
        } else {
            None
        };
        settled.clear();
        eg.visit_from(node_vertex[k], &mut scratch, |v, d| {
            if let Some(r) = r {
                if d >= r {
                    return false;
                }
            }
            settled.push((v, d));
            if stamp[v as usize] == k as u32 {
                stamp[v as usize] = u32::MAX;
                far_neighbour = Some(d);
                pending -= 1;
                if pending == 0 {
                    r = Some(d.max(min_radius));
                }
            }
            true
        })?;
        // Unreachable neighbours (another component): fall back to what was reached.
        let r = r.unwrap_or_else(|| far_neighbour.unwrap_or(extent[k]).max(min_radius));
        radius[k] = r;
        let sigma = r / 2.0;
        let floor = (-2.0f32).exp();
        for &(v, d) in &settled {
            if d < r {
                let w = (-0.5 * (d / sigma).powi(2)).exp() - floor;
                if w > 0.0 {
                    rows[v as usize].push((k as u32, w));
                }
            }
        }
    }

    let mut weights = VertexWeights {
        offsets: Vec::with_capacity(n + 1),
        ..Default::default()
    };
    weights.offsets.push(0);
    for (v, row) in rows.iter_mut().enumerate() {
        if row.is_empty() {
            let k = if label[v] != u32::MAX {
                label[v]
            } else {
                nearest_vertex(&positions, template.positions[v])
            };
            row.push((k, 1.0));
        }
        row.sort_unstable_by_key(|e| e.0);
        let sum: f32 = row.iter().map(|e| e.1).sum();
        for &(k, w) in row.iter() {
            weights.nodes.push(k);
            weights.weights.push(w / sum);
        }
        weights.offsets.push(weights.nodes.len() as u32);
    }
    Ok(EmbeddedGraph {
        positions,
        node_vertex,
        edges: edge_list,
        neighbors,
        radius,
        weights,
    })
}
