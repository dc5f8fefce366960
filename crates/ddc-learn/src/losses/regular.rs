//! Spatial regularisers: ARAP on the embedded graph (Eq. 9, `eq:lossARAP`) and the
//! rigidity-weighted Laplacian on the displacements (Eq. 17, `eq:lossLaplace`).

use super::{floats, ints, shape, LossError};
use crate::rows;
use burn::tensor::{Device, Int, Tensor};
use ddc_core::glam::Vec3;

/// The Laplacian loss `Σ_i s_i ‖ |N_i| δ_i − Σ_{j ∈ N_i} δ_j ‖²` with `δ = v_fi − v_co`:
/// the mesh Laplacian before and after adding the displacements must agree locally.
#[derive(Debug, Clone)]
pub struct Laplacian {
    n: usize,
    src: Tensor<1, Int>,
    dst: Tensor<1, Int>,
    degree: Tensor<3>,
    rigidity: Tensor<3>,
}

impl Laplacian {
    /// From the one-ring `adjacency: [N][deg]` (e.g. [`ddc_core::Mesh::adjacency`]) and the
    /// per-vertex rigidity `s: [N]`.
    pub fn new(
        adjacency: &[Vec<u32>],
        rigidity: &[f32],
        device: &Device,
    ) -> Result<Laplacian, LossError> {
        let n = adjacency.len();
        if rigidity.len() != n {
            return Err(shape("vertex rigidity", n, rigidity.len()));
        }
        let (mut src, mut dst) = (Vec::new(), Vec::new());
        for (i, ring) in adjacency.iter().enumerate() {
            for &j in ring {
                if j as usize >= n {
                    return Err(LossError::Index {
                        what: "neighbour",
                        index: j as usize,
                        len: n,
                    });
                }
                src.push(i as u32);
                dst.push(j);
            }
        }
        let deg: Vec<f32> = adjacency.iter().map(|r| r.len() as f32).collect();
        Ok(Laplacian {
            n,
            src: ints(&src, device),
            dst: ints(&dst, device),
            degree: floats(deg, [1, n, 1], device),
            rigidity: floats(rigidity.to_vec(), [1, n, 1], device),
        })
    }

    /// The loss of `fine`, `coarse: [B, N, 3]` (both posed; gradients reach both), a
    /// scalar `[1]`.
    pub fn loss(&self, fine: Tensor<3>, coarse: Tensor<3>) -> Result<Tensor<1>, LossError> {
        let [b, n, c] = fine.dims();
        if n != self.n || c != 3 || coarse.dims() != [b, n, c] {
            return Err(LossError::Shape {
                what: "Laplacian vertices",
                expected: vec![b, self.n, 3],
                got: coarse.dims().to_vec(),
            });
        }
        let delta = fine - coarse;
        // Σ_j δ_j as a scatter-add of the neighbour rows onto their centre vertex.
        let sum = rows::select_add(
            Tensor::zeros([b, n, 3], &delta.device()),
            1,
            self.src.clone(),
            rows::select(delta.clone(), 1, self.dst.clone()),
        );
        let r = delta * self.degree.clone() - sum;
        Ok((r.square().sum_dim(2) * self.rigidity.clone()).sum())
    }
}

/// The ARAP loss `Σ_k Σ_{l ∈ N_n(k)} u_kl ‖d_kl‖₁` with
/// `d_kl = R(a_k)(g_l − g_k) + t_k + g_k − (g_l + t_l)` and `R(a) = Rz(a_z) Ry(a_y) Rx(a_x)`
/// ([`ddc_character::euler_to_matrix`]).
#[derive(Debug, Clone)]
pub struct Arap {
    k: usize,
    node_k: Tensor<1, Int>,
    node_l: Tensor<1, Int>,
    /// `g_l − g_k` per directed pair: `[1, P, 3]`.
    diff: Tensor<3>,
    /// `u_kl` per directed pair: `[1, P, 1]`.
    weight: Tensor<3>,
}

impl Arap {
    /// From rest node positions `g: [K]`, the neighbourhoods N_n(k) in CSR form
    /// (`offsets: [K + 1]`, `indices`, as `ddc_character`'s `Adjacency`) and one weight `u_kl`
    /// per directed pair in the same order (`ddc_character::rigidity::neighbor_rigidity`).
    pub fn new(
        nodes: &[Vec3],
        offsets: &[u32],
        indices: &[u32],
        weights: &[f32],
        device: &Device,
    ) -> Result<Arap, LossError> {
        let k = nodes.len();
        if offsets.len() != k + 1 {
            return Err(shape("ARAP offsets", k + 1, offsets.len()));
        }
        if weights.len() != indices.len() {
            return Err(shape("ARAP weights", indices.len(), weights.len()));
        }
        let (mut nk, mut nl, mut diff) = (Vec::new(), Vec::new(), Vec::new());
        for a in 0..k {
            let (s, e) = (offsets[a] as usize, offsets[a + 1] as usize);
            if s > e || e > indices.len() {
                return Err(shape("ARAP offsets end", indices.len(), e));
            }
            for &l in &indices[s..e] {
                if l as usize >= k {
                    return Err(LossError::Index {
                        what: "graph neighbour",
                        index: l as usize,
                        len: k,
                    });
                }
                nk.push(a as u32);
                nl.push(l);
                diff.extend((nodes[l as usize] - nodes[a]).to_array());
            }
        }
        let p = nk.len();
        Ok(Arap {
            k,
            node_k: ints(&nk, device),
            node_l: ints(&nl, device),
            diff: floats(diff, [1, p, 3], device),
            weight: floats(weights.to_vec(), [1, p, 1], device),
        })
    }

    /// The loss of Euler angles `a: [B, K, 3]` and translations `t: [B, K, 3]`, a scalar `[1]`.
    pub fn loss(&self, a: Tensor<3>, t: Tensor<3>) -> Result<Tensor<1>, LossError> {
        let [b, k, c] = a.dims();
        if k != self.k || c != 3 || t.dims() != [b, k, c] {
            return Err(LossError::Shape {
                what: "ARAP parameters",
                expected: vec![b, self.k, 3],
                got: t.dims().to_vec(),
            });
        }
        let p = self.diff.dims()[1];
        let rot = euler_matrices(rows::select(a, 1, self.node_k.clone())); // [B, P, 3, 3]
        let g = self.diff.clone().reshape([1, p, 1, 3]);
        // Row vector (g_l − g_k)ᵀ times Rᵀ gives (R (g_l − g_k))ᵀ: sum over the last axis.
        let rg = (rot * g).sum_dim(3).reshape([b, p, 3]);
        let tk = rows::select(t.clone(), 1, self.node_k.clone());
        let tl = rows::select(t, 1, self.node_l.clone());
        let d = rg - self.diff.clone() + tk - tl;
        Ok((d.abs().sum_dim(2) * self.weight.clone()).sum())
    }
}

/// `R(a) = Rz(a_z) Ry(a_y) Rx(a_x)` for `a: [B, P, 3]`: `[B, P, 3, 3]`, row-major (`[.., r, c]`).
pub fn euler_matrices(a: Tensor<3>) -> Tensor<4> {
    let [b, p, _] = a.dims();
    let comp = |i: usize| a.clone().slice([0..b, 0..p, i..i + 1]);
    let (ax, ay, az) = (comp(0), comp(1), comp(2));
    let (cx, sx) = (ax.clone().cos(), ax.sin());
    let (cy, sy) = (ay.clone().cos(), ay.sin());
    let (cz, sz) = (az.clone().cos(), az.sin());
    let entries = vec![
        cz.clone() * cy.clone(),
        cz.clone() * sy.clone() * sx.clone() - sz.clone() * cx.clone(),
        cz.clone() * sy.clone() * cx.clone() + sz.clone() * sx.clone(),
        sz.clone() * cy.clone(),
        sz.clone() * sy.clone() * sx.clone() + cz.clone() * cx.clone(),
        sz * sy.clone() * cx.clone() - cz * sx.clone(),
        sy.neg(),
        cy.clone() * sx,
        cy * cx,
    ];
    Tensor::cat(entries, 2).reshape([b, p, 3, 3])
}
