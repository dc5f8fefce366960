//! R-ring neighbourhoods for the structure-aware graph convolution (paper Eq. 5–6,
//! both unlabelled, in `sec:graphConvOperator`; equations counted in the order the paper
//! numbers them).
//!
//! For node k, N_R(k) is every node l within R−1 hops of k (k itself included). The inverse
//! ring value is r_kl = R − hops(k, l): R for l = k, R−1 for direct neighbours, …, 1 for the
//! nodes exactly R−1 hops away (nodes R hops away would get 0 and are left out). The SAGC
//! weight is a_kl = r_kl / Σ_{l ∈ N_R(k)} r_kl (Eq. 6, unlabelled), so every row of `weight`
//! sums to 1. R = 1 gives only the node itself with a_kk = 1.

use crate::error::{CharacterError, Result};
use crate::geodesic::Adjacency;

/// R-ring neighbourhoods in CSR form, rows sorted by neighbour index:
/// `offsets: [N+1]`, `neighbors: [nnz]`, `ring: [nnz]` (r_kl, integers 1..=R),
/// `weight: [nnz]` (a_kl).
#[derive(Debug, Clone, PartialEq)]
pub struct Rings {
    /// The R they were built with.
    pub r: u32,
    /// Row starts `[N+1]`.
    pub offsets: Vec<u32>,
    /// l ∈ N_R(k) `[nnz]`, ascending per row (k itself included).
    pub neighbors: Vec<u32>,
    /// Inverse ring value r_kl = R − hops `[nnz]`.
    pub ring: Vec<u32>,
    /// a_kl = r_kl / Σ_l r_kl `[nnz]`.
    pub weight: Vec<f32>,
}

impl Rings {
    /// The R-ring neighbourhoods of every node of `adjacency` (graph or mesh). `r` ≥ 1.
    pub fn new(adjacency: &Adjacency, r: u32) -> Result<Rings> {
        if r == 0 {
            return Err(CharacterError::Invalid {
                what: "ring size R",
                index: 0,
                message: "must be at least 1".into(),
            });
        }
        adjacency.validate()?;
        let n = adjacency.len();
        let mut out = Rings {
            r,
            offsets: Vec::with_capacity(n + 1),
            neighbors: Vec::new(),
            ring: Vec::new(),
            weight: Vec::new(),
        };
        out.offsets.push(0);
        // Hop distance per node, reset through `seen` after each BFS (O(row), not O(N)).
        let mut hops = vec![u32::MAX; n];
        let mut seen: Vec<u32> = Vec::new();
        let mut row: Vec<(u32, u32)> = Vec::new();
        for k in 0..n {
            seen.clear();
            hops[k] = 0;
            seen.push(k as u32);
            let mut head = 0;
            while head < seen.len() {
                let v = seen[head] as usize;
                head += 1;
                let h = hops[v];
                if h + 1 >= r {
                    continue;
                }
                for &u in adjacency.neighbors(v) {
                    if hops[u as usize] == u32::MAX {
                        hops[u as usize] = h + 1;
                        seen.push(u);
                    }
                }
            }
            row.clear();
            row.extend(seen.iter().map(|&l| (l, r - hops[l as usize])));
            row.sort_unstable();
            let total: u32 = row.iter().map(|e| e.1).sum();
            for &(l, ring) in &row {
                out.neighbors.push(l);
                out.ring.push(ring);
                out.weight.push(ring as f32 / total as f32);
            }
            out.offsets.push(out.neighbors.len() as u32);
            for &l in &seen {
                hops[l as usize] = u32::MAX;
            }
        }
        Ok(out)
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when there are no nodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of stored `(k, l)` pairs.
    pub fn nnz(&self) -> usize {
        self.neighbors.len()
    }

    /// Node k's row: `(neighbors, ring values r_kl, weights a_kl)`. Panics when k ≥ `len()`,
    /// like slice indexing.
    pub fn row(&self, k: usize) -> (&[u32], &[u32], &[f32]) {
        let r = self.offsets[k] as usize..self.offsets[k + 1] as usize;
        (
            &self.neighbors[r.clone()],
            &self.ring[r.clone()],
            &self.weight[r],
        )
    }
}
