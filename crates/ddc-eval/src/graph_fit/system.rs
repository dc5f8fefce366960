//! The normal equations of the graph fit: a symmetric block-sparse matrix with one 6×6 block
//! per pair of nodes that share a vertex or a graph edge (variables per node: the rotation
//! increment ω `[3]`, then the translation increment τ `[3]`), assembled from residuals whose
//! Jacobians touch a few nodes each, and solved by conjugate gradients. The preconditioner
//! keeps what makes the system ill-conditioned: overlapping vertex weights couple the
//! translations of neighbouring nodes, and that translation block (Wᵀ W ⊗ I₃ plus the graph
//! term's Laplacian, W the vertex → node weights) does not depend on the frame, so it is
//! factored once ([`TranslationFactor`]) and solved exactly; the rotations get each node's
//! damped 3×3 diagonal block.

use ddc_core::glam::{DMat3, DVec3};

/// The Jacobian of one 3-vector residual with respect to one node's variables:
/// `[P | Q]`, P = ∂r/∂ω `[3, 3]`, Q = ∂r/∂τ `[3, 3]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NodeJacobian {
    /// The node k.
    pub node: u32,
    /// ∂r/∂ω_k.
    pub p: DMat3,
    /// ∂r/∂τ_k.
    pub q: DMat3,
}

/// A 6×6 block, row-major.
pub(crate) type Block = [f64; 36];

/// The sparsity pattern: per node row, the sorted node columns that have a block.
#[derive(Debug, Clone)]
pub(crate) struct Pattern {
    /// Row starts `[K+1]`.
    offsets: Vec<u32>,
    /// Column node of each block `[nb]`, sorted per row.
    cols: Vec<u32>,
    /// Index of each row's diagonal block `[K]`.
    diagonal: Vec<u32>,
}

impl Pattern {
    /// The pattern of `k` nodes with a block for every listed pair (both orders) and every
    /// diagonal.
    pub(crate) fn new(k: usize, pairs: impl Iterator<Item = (u32, u32)>) -> Pattern {
        let mut rows: Vec<Vec<u32>> = (0..k as u32).map(|r| vec![r]).collect();
        for (a, b) in pairs {
            rows[a as usize].push(b);
            rows[b as usize].push(a);
        }
        let mut offsets = Vec::with_capacity(k + 1);
        let mut cols = Vec::new();
        let mut diagonal = Vec::with_capacity(k);
        offsets.push(0);
        for (r, row) in rows.iter_mut().enumerate() {
            row.sort_unstable();
            row.dedup();
            let start = cols.len();
            cols.extend_from_slice(row);
            let d = row.binary_search(&(r as u32)).unwrap_or_default();
            diagonal.push((start + d) as u32);
            offsets.push(cols.len() as u32);
        }
        Pattern {
            offsets,
            cols,
            diagonal,
        }
    }

    /// Number of blocks.
    pub(crate) fn blocks(&self) -> usize {
        self.cols.len()
    }

    /// Number of node rows K.
    pub(crate) fn nodes(&self) -> usize {
        self.diagonal.len()
    }

    /// The block index of (row, col); `None` outside the pattern.
    fn index(&self, row: u32, col: u32) -> Option<usize> {
        let (a, b) = (
            self.offsets[row as usize] as usize,
            self.offsets[row as usize + 1] as usize,
        );
        self.cols[a..b].binary_search(&col).ok().map(|i| a + i)
    }
}

/// The normal equations H δ = −g of one Gauss–Newton step.
#[derive(Debug, Clone)]
pub(crate) struct System {
    /// H's blocks, in pattern order.
    pub blocks: Vec<Block>,
    /// g `[6K]`.
    pub gradient: Vec<f64>,
}

fn add3(block: &mut Block, row: usize, col: usize, m: DMat3) {
    for r in 0..3 {
        for c in 0..3 {
            // glam is column-major: m.col(c)[r] is row r, column c.
            block[(row + r) * 6 + col + c] += m.col(c)[r];
        }
    }
}

impl System {
    /// Zero H and g for `pattern`.
    pub(crate) fn new(pattern: &Pattern) -> System {
        System {
            blocks: vec![[0.0; 36]; pattern.blocks()],
            gradient: vec![0.0; 6 * pattern.nodes()],
        }
    }

    /// Clears H and g.
    pub(crate) fn clear(&mut self) {
        self.blocks.iter_mut().for_each(|b| *b = [0.0; 36]);
        self.gradient.iter_mut().for_each(|g| *g = 0.0);
    }

    /// Adds residual `r` with node Jacobians `jac`: g += Jᵀ r, H += Jᵀ J. Pairs outside the
    /// pattern are skipped (the pattern is built from every residual's nodes, so none are).
    pub(crate) fn add(&mut self, pattern: &Pattern, jac: &[NodeJacobian], r: DVec3) {
        for a in jac {
            let k = 6 * a.node as usize;
            let (pt, qt) = (a.p.transpose(), a.q.transpose());
            let (gw, gt) = (pt * r, qt * r);
            for i in 0..3 {
                self.gradient[k + i] += gw[i];
                self.gradient[k + 3 + i] += gt[i];
            }
            for b in jac {
                let Some(index) = pattern.index(a.node, b.node) else {
                    continue;
                };
                let block = &mut self.blocks[index];
                add3(block, 0, 0, pt * b.p);
                add3(block, 0, 3, pt * b.q);
                add3(block, 3, 0, qt * b.p);
                add3(block, 3, 3, qt * b.q);
            }
        }
    }

    /// y = (H + damping) x, with `damping` added to the diagonal blocks' diagonals `[6K]`.
    fn apply(&self, pattern: &Pattern, damping: &[f64], x: &[f64], y: &mut [f64]) {
        for row in 0..pattern.nodes() {
            let mut acc = [0.0f64; 6];
            let (a, b) = (
                pattern.offsets[row] as usize,
                pattern.offsets[row + 1] as usize,
            );
            for j in a..b {
                let col = 6 * pattern.cols[j] as usize;
                let block = &self.blocks[j];
                for (r, out) in acc.iter_mut().enumerate() {
                    let m = &block[r * 6..r * 6 + 6];
                    *out += m
                        .iter()
                        .zip(&x[col..col + 6])
                        .map(|(u, v)| u * v)
                        .sum::<f64>();
                }
            }
            for r in 0..6 {
                y[6 * row + r] = acc[r] + damping[6 * row + r] * x[6 * row + r];
            }
        }
    }

    /// Solves (H + diag(`damping`)) δ = −g by preconditioned conjugate gradients, at most
    /// `iterations` iterations or until the residual is below `tolerance` · |g|, preconditioned
    /// with the translation block `translations` (see the module docs); returns δ `[6K]` and
    /// the iterations taken.
    pub(crate) fn solve(
        &self,
        pattern: &Pattern,
        damping: &[f64],
        translations: &TranslationFactor,
        iterations: usize,
        tolerance: f64,
    ) -> (Vec<f64>, usize) {
        let n = self.gradient.len();
        let pre = Preconditioner::new(self, pattern, damping, translations);
        let mut x = vec![0.0; n];
        let mut r: Vec<f64> = self.gradient.iter().map(|g| -g).collect();
        let norm_b = dot(&r, &r).sqrt();
        if norm_b == 0.0 || !norm_b.is_finite() {
            return (x, 0);
        }
        let mut z = pre.apply(&r);
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let mut ap = vec![0.0; n];
        let mut taken = 0;
        for _ in 0..iterations {
            taken += 1;
            self.apply(pattern, damping, &p, &mut ap);
            let pap = dot(&p, &ap);
            if pap <= 0.0 || !pap.is_finite() {
                break;
            }
            let alpha = rz / pap;
            for i in 0..n {
                x[i] += alpha * p[i];
                r[i] -= alpha * ap[i];
            }
            if dot(&r, &r).sqrt() <= tolerance * norm_b {
                break;
            }
            z = pre.apply(&r);
            let rz_next = dot(&r, &z);
            let beta = rz_next / rz;
            rz = rz_next;
            for i in 0..n {
                p[i] = z[i] + beta * p[i];
            }
        }
        (x, taken)
    }

    /// The diagonal entries of H `[6K]`.
    pub(crate) fn diagonal(&self, pattern: &Pattern) -> Vec<f64> {
        let mut d = vec![0.0; self.gradient.len()];
        for (row, &index) in pattern.diagonal.iter().enumerate() {
            for r in 0..6 {
                d[6 * row + r] = self.blocks[index as usize][r * 7];
            }
        }
        d
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The Cholesky factor of the frame-independent translation block of H: a symmetric K×K
/// matrix M with H_ττ = M ⊗ I₃.
#[derive(Debug, Clone)]
pub(crate) struct TranslationFactor {
    k: usize,
    /// L, lower triangle, row-major `[K·K]`.
    l: Vec<f64>,
}

impl TranslationFactor {
    /// Factors `m: [K·K]` (row-major, symmetric positive semi-definite; see [`cholesky`]).
    pub(crate) fn new(mut m: Vec<f64>, k: usize) -> TranslationFactor {
        cholesky(&mut m, k);
        TranslationFactor { k, l: m }
    }

    /// Replaces `r_τ` (axis `axis` of every node's translation in `r: [6K]`) by M⁻¹ r_τ.
    fn solve(&self, r: &[f64], out: &mut [f64], axis: usize) {
        let k = self.k;
        let mut x: Vec<f64> = (0..k).map(|n| r[6 * n + 3 + axis]).collect();
        solve_factored(&self.l, k, &mut x);
        for (n, v) in x.into_iter().enumerate() {
            out[6 * n + 3 + axis] = v;
        }
    }
}

/// Rotations: each node's damped 3×3 diagonal block; translations: [`TranslationFactor`].
struct Preconditioner<'a> {
    rotations: Vec<[f64; 9]>,
    translations: &'a TranslationFactor,
}

impl<'a> Preconditioner<'a> {
    fn new(
        system: &System,
        pattern: &Pattern,
        damping: &[f64],
        translations: &'a TranslationFactor,
    ) -> Preconditioner<'a> {
        let rotations = pattern
            .diagonal
            .iter()
            .enumerate()
            .map(|(row, &index)| {
                let b = &system.blocks[index as usize];
                let mut m: [f64; 9] = std::array::from_fn(|i| b[(i / 3) * 6 + i % 3]);
                for r in 0..3 {
                    m[r * 4] += damping[6 * row + r];
                }
                cholesky(&mut m, 3);
                m
            })
            .collect();
        Preconditioner {
            rotations,
            translations,
        }
    }

    fn apply(&self, r: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; r.len()];
        for (row, l) in self.rotations.iter().enumerate() {
            let mut x = [r[6 * row], r[6 * row + 1], r[6 * row + 2]];
            solve_factored(l, 3, &mut x);
            out[6 * row..6 * row + 3].copy_from_slice(&x);
        }
        for axis in 0..3 {
            self.translations.solve(r, &mut out, axis);
        }
        out
    }
}

/// In-place Cholesky factor L (lower triangle, row-major) of a symmetric `n`×`n` matrix `a`;
/// a pivot that is not positive (a variable nothing determines) is replaced by 1, which
/// leaves the preconditioner the identity there.
fn cholesky(a: &mut [f64], n: usize) {
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            if i == j {
                a[i * n + i] = if s > 1e-300 && s.is_finite() {
                    s.sqrt()
                } else {
                    1.0
                };
            } else {
                a[i * n + j] = s / a[j * n + j];
            }
        }
        for j in i + 1..n {
            a[i * n + j] = 0.0;
        }
    }
}

/// x ← (L Lᵀ)⁻¹ x for the factor `l` of [`cholesky`].
fn solve_factored(l: &[f64], n: usize, x: &mut [f64]) {
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i * n + k] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random dense SPD system of three nodes solves to the direct solution.
    #[test]
    fn conjugate_gradients_solve_a_small_spd_system() {
        let pattern = Pattern::new(3, [(0u32, 1u32), (1, 2), (0, 2)].into_iter());
        let mut system = System::new(&pattern);
        let mut seed = 7u64;
        let mut next = || {
            seed = ddc_core::rng::splitmix64(seed);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..20 {
            let jac: Vec<NodeJacobian> = (0..3)
                .map(|k| NodeJacobian {
                    node: k,
                    p: DMat3::from_cols_array(&std::array::from_fn(|_| next())),
                    q: DMat3::from_cols_array(&std::array::from_fn(|_| next())),
                })
                .collect();
            system.add(&pattern, &jac, DVec3::new(next(), next(), next()));
        }
        let damping = vec![1e-9; 18];
        let identity: Vec<f64> = (0..9).map(|i| if i % 4 == 0 { 1.0 } else { 0.0 }).collect();
        let translations = TranslationFactor::new(identity, 3);
        let (x, _) = system.solve(&pattern, &damping, &translations, 200, 1e-12);
        let mut hx = vec![0.0; 18];
        system.apply(&pattern, &damping, &x, &mut hx);
        for (i, (h, g)) in hx.iter().zip(&system.gradient).enumerate() {
            assert!((h + g).abs() < 1e-8, "row {i}: H x = {h}, −g = {}", -g);
        }
    }

    #[test]
    fn cholesky_solves_a_6x6_system() {
        let mut a = [0.0f64; 36];
        for i in 0..6 {
            for j in 0..6 {
                a[i * 6 + j] = 1.0 / (1.0 + (i as f64 - j as f64).abs());
            }
            a[i * 7] += 2.0;
        }
        let b = [1.0, -2.0, 0.5, 3.0, 0.0, -1.0];
        let mut l = a;
        cholesky(&mut l, 6);
        let mut x = b;
        solve_factored(&l, 6, &mut x);
        for i in 0..6 {
            let r: f64 = (0..6).map(|j| a[i * 6 + j] * x[j]).sum::<f64>() - b[i];
            assert!(r.abs() < 1e-12, "row {i}: residual {r}");
        }
    }
}
