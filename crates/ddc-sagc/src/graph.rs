//! The neighbourhood structure a SAGC layer convolves over (Eq. 5–6 of the paper, unlabelled): a
//! CSR list of the R-ring neighbourhoods N_R(k) with their normalised weights a_kl, plus the
//! transposed list the backward pass scatters through, precomputed once so that no atomics are
//! needed.

use std::fmt;

use crate::SagcError;

/// CSR R-ring neighbourhoods with the normalised SAGC weights a_kl of Eq. 6 (unlabelled).
///
/// Row `k` lists `neighbors[offsets[k]..offsets[k + 1]]` (the nodes l ∈ N_R(k), including k
/// itself) with the matching `weights` a_kl. `offsets` has N + 1 entries, starting at 0 and
/// non-decreasing; `neighbors` and `weights` have `offsets[N]` entries each.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SagcGraph {
    /// Row starts, `[N + 1]`.
    pub offsets: Vec<u32>,
    /// Neighbour node ids l, `[nnz]`, each `< N`.
    pub neighbors: Vec<u32>,
    /// Weights a_kl, `[nnz]`, finite.
    pub weights: Vec<f32>,
}

impl SagcGraph {
    /// Checks the CSR invariants and wraps the arrays.
    pub fn new(
        offsets: Vec<u32>,
        neighbors: Vec<u32>,
        weights: Vec<f32>,
    ) -> Result<Self, SagcError> {
        let g = Self {
            offsets,
            neighbors,
            weights,
        };
        g.validate()?;
        Ok(g)
    }

    /// Builds the weights of Eq. 6 (unlabelled) from inverse ring values: a_kl = r_kl / Σ_l r_kl
    /// per row.
    ///
    /// `inverse_ring[j]` is r_kl for the entry `neighbors[j]` (the paper: R for l = k, R − 1
    /// for direct neighbours, and so on). A row whose values sum to zero is an error, because
    /// its weights would be undefined.
    pub fn from_inverse_ring_values(
        offsets: Vec<u32>,
        neighbors: Vec<u32>,
        inverse_ring: &[f32],
    ) -> Result<Self, SagcError> {
        let mut weights = inverse_ring.to_vec();
        let probe = Self {
            offsets,
            neighbors,
            weights: Vec::new(),
        };
        probe.validate_structure(inverse_ring.len())?;
        for k in 0..probe.num_nodes() {
            let (s, e) = (probe.offsets[k] as usize, probe.offsets[k + 1] as usize);
            let row = &mut weights[s..e];
            let sum: f32 = row.iter().sum();
            if !(sum.is_finite() && sum > 0.0) {
                return Err(SagcError::ZeroRingSum { node: k, sum });
            }
            row.iter_mut().for_each(|w| *w /= sum);
        }
        Self::new(probe.offsets, probe.neighbors, weights)
    }

    /// Number of nodes N.
    pub fn num_nodes(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of stored (k, l) pairs.
    pub fn nnz(&self) -> usize {
        self.neighbors.len()
    }

    /// The neighbours and weights of row `k` (empty when `k` is out of range).
    pub fn row(&self, k: usize) -> (&[u32], &[f32]) {
        if k + 1 >= self.offsets.len() {
            return (&[], &[]);
        }
        let (s, e) = (self.offsets[k] as usize, self.offsets[k + 1] as usize);
        (&self.neighbors[s..e], &self.weights[s..e])
    }

    fn validate_structure(&self, n_values: usize) -> Result<(), SagcError> {
        if self.offsets.is_empty() {
            return Err(SagcError::Csr(
                "offsets must have N + 1 entries, got 0".into(),
            ));
        }
        if self.offsets[0] != 0 {
            return Err(SagcError::Csr(format!(
                "offsets[0] must be 0, got {}",
                self.offsets[0]
            )));
        }
        if let Some(i) = self.offsets.windows(2).position(|w| w[1] < w[0]) {
            return Err(SagcError::Csr(format!(
                "offsets decrease at {i}: {} > {}",
                self.offsets[i],
                self.offsets[i + 1]
            )));
        }
        let nnz = *self.offsets.last().unwrap_or(&0) as usize;
        if self.neighbors.len() != nnz || n_values != nnz {
            return Err(SagcError::Csr(format!(
                "offsets end at {nnz} but neighbors has {} and weights {} entries",
                self.neighbors.len(),
                n_values
            )));
        }
        let n = self.num_nodes();
        if let Some(j) = self.neighbors.iter().position(|&l| l as usize >= n) {
            return Err(SagcError::Csr(format!(
                "neighbors[{j}] = {} is not a node id < {n}",
                self.neighbors[j]
            )));
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), SagcError> {
        self.validate_structure(self.weights.len())?;
        if let Some(j) = self.weights.iter().position(|w| !w.is_finite()) {
            return Err(SagcError::Csr(format!(
                "weights[{j}] = {} is not finite",
                self.weights[j]
            )));
        }
        Ok(())
    }
}

/// What a SAGC layer sums over: the sparse R-ring neighbourhoods, or the dense block.
pub(crate) enum Mixing {
    /// Eq. 5 (unlabelled) over N_R(k), with the transposed CSR for the backward pass.
    Sparse {
        graph: SagcGraph,
        /// Transposed rows: for source l, the targets k with l ∈ N_R(k).
        t_offsets: Vec<u32>,
        t_targets: Vec<u32>,
        t_weights: Vec<f32>,
        /// Widest row, for the padded composed formulation.
        max_degree: usize,
    },
    /// The dense block: every a_kl = 1 and N_R(k) = all nodes.
    Dense,
}

/// A prepared, immutable SAGC neighbourhood operator shared by layers and the custom op.
pub struct SagcTopology {
    pub(crate) n: usize,
    pub(crate) mixing: Mixing,
}

impl fmt::Debug for SagcTopology {
    // The arrays are large; print only their sizes.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.mixing {
            Mixing::Sparse { graph, .. } => write!(
                f,
                "SagcTopology {{ nodes: {}, nnz: {} }}",
                self.n,
                graph.nnz()
            ),
            Mixing::Dense => write!(f, "SagcTopology {{ nodes: {}, dense }}", self.n),
        }
    }
}

impl SagcTopology {
    /// The sparse operator of Eq. 5 (unlabelled) over the given neighbourhoods.
    pub fn sparse(graph: SagcGraph) -> Result<Self, SagcError> {
        graph.validate()?;
        let n = graph.num_nodes();
        // Counting sort of the (k, l) pairs by l gives the transposed CSR.
        let mut t_offsets = vec![0u32; n + 1];
        for &l in &graph.neighbors {
            t_offsets[l as usize + 1] += 1;
        }
        for i in 0..n {
            t_offsets[i + 1] += t_offsets[i];
        }
        let mut cursor: Vec<u32> = t_offsets[..n].to_vec();
        let mut t_targets = vec![0u32; graph.nnz()];
        let mut t_weights = vec![0f32; graph.nnz()];
        let mut max_degree = 0;
        for k in 0..n {
            let (nb, w) = graph.row(k);
            max_degree = max_degree.max(nb.len());
            for (&l, &a) in nb.iter().zip(w) {
                let c = &mut cursor[l as usize];
                t_targets[*c as usize] = k as u32;
                t_weights[*c as usize] = a;
                *c += 1;
            }
        }
        Ok(Self {
            n,
            mixing: Mixing::Sparse {
                graph,
                t_offsets,
                t_targets,
                t_weights,
                max_degree,
            },
        })
    }

    /// The dense block over `n` nodes: f'_k = b_k + Σ_l K_l f_l with every a_kl = 1.
    pub fn dense(n: usize) -> Self {
        Self {
            n,
            mixing: Mixing::Dense,
        }
    }

    /// Number of nodes N.
    pub fn num_nodes(&self) -> usize {
        self.n
    }

    /// Whether this is the dense block.
    pub fn is_dense(&self) -> bool {
        matches!(self.mixing, Mixing::Dense)
    }

    /// The neighbourhoods, `None` for the dense block.
    pub fn graph(&self) -> Option<&SagcGraph> {
        match &self.mixing {
            Mixing::Sparse { graph, .. } => Some(graph),
            Mixing::Dense => None,
        }
    }

    /// The widest row max_k |N_R(k)| (for a padded formulation), 0 for the dense block.
    pub fn max_degree(&self) -> usize {
        match &self.mixing {
            Mixing::Sparse { max_degree, .. } => *max_degree,
            Mixing::Dense => 0,
        }
    }
}
