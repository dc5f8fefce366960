//! The character of Eq. 1–3 (`eq:character`, `eq:vnr`, `eq:vi`) on burn tensors,
//! differentiable with respect to the embedded graph's Euler angles A, its translations T and
//! the vertex displacements D.
//!
//! * Eq. 2 (`eq:vnr`, canonical pose):
//!   `y_i = d_i + Σ_k w_ik (R(a_k)(v̂_i − g_k) + g_k + t_k)`;
//! * Eq. 3 (`eq:vi`, posing): `v_i = R_sk,i y_i + t_sk,i + z`, with the per-vertex skinning
//!   transforms blended in plain f32 by `ddc_character` (the pose is input data, not learned;
//!   see [`PoseTransforms`]).
//!
//! The sparse weights w_ik (CSR in [`ddc_character::VertexWeights`]) are laid out padded:
//! every vertex gets `M` slots, `M` the largest number of nodes any vertex has; unused slots
//! point at node 0 with weight 0. With the embedded graph's few nodes per vertex (typically
//! 4–8, nearly uniform) the padding costs little, and the whole of Eq. 2 (`eq:vnr`) becomes
//! one `select` of node rows, a broadcast product and a `sum_dim` — no scatter in the forward
//! pass. The constant parts (`v̂_i − g_k` per slot, `Σ_k w_ik g_k` per vertex) are folded once
//! here.
//!
//! [`TensorCharacter::forward`] equals `ddc_character::Character::pose_deformed` (tested
//! to 1e-5) and its gradients match central differences (tests/model.rs).

mod pose;

pub use pose::PoseTransforms;

use crate::losses::euler_matrices;
use crate::rows;
use burn::tensor::{Device, Int, Tensor, TensorData};
use ddc_character::{Character, CharacterError};

/// Errors of the tensor character: shapes that disagree, a character that is invalid.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ModelError {
    /// A tensor or slice of the wrong shape.
    #[error("{what}: expected shape {expected:?}, got {got:?}")]
    Shape {
        /// The input.
        what: &'static str,
        /// The shape it must have.
        expected: Vec<usize>,
        /// The shape it has.
        got: Vec<usize>,
    },
    /// The plain-f32 character rejected its input (graph, DOFs, skinning).
    #[error(transparent)]
    Character(#[from] CharacterError),
}

/// Checks a tensor's shape, naming it in the error.
pub(crate) fn check_dims<const D: usize>(
    what: &'static str,
    expected: [usize; D],
    got: [usize; D],
) -> Result<(), ModelError> {
    if expected == got {
        Ok(())
    } else {
        Err(ModelError::Shape {
            what,
            expected: expected.to_vec(),
            got: got.to_vec(),
        })
    }
}

/// The deformation constants of one character on a device (Eq. 2, `eq:vnr`), see the module docs.
#[derive(Debug, Clone)]
pub struct TensorCharacter {
    n: usize,
    k: usize,
    m: usize,
    /// Node of each slot, vertex-major: `[N · M]`.
    slot_node: Tensor<1, Int>,
    /// w_ik of each slot: `[1, N · M, 1]`.
    slot_weight: Tensor<3>,
    /// `v̂_i − g_k` of each slot as a row vector: `[1, N · M, 1, 3]`.
    slot_offset: Tensor<4>,
    /// `Σ_k w_ik g_k`: `[1, N, 3]`.
    anchor: Tensor<3>,
}

impl TensorCharacter {
    /// The constants of `character`'s template and embedded graph on `device`.
    pub fn new(character: &Character, device: &Device) -> Result<TensorCharacter, ModelError> {
        let graph = &character.graph;
        graph.validate()?;
        let template = &character.mesh.positions;
        let (n, k) = (template.len(), graph.node_count());
        if graph.weights.len() != n {
            return Err(ModelError::Shape {
                what: "graph vertex weights",
                expected: vec![n],
                got: vec![graph.weights.len()],
            });
        }
        let m = (0..n)
            .map(|i| graph.weights.row(i).0.len())
            .max()
            .unwrap_or(0)
            .max(1);
        let mut node = vec![0i64; n * m];
        let mut weight = vec![0f32; n * m];
        let mut offset = vec![0f32; n * m * 3];
        let mut anchor = vec![0f32; n * 3];
        for (i, &v) in template.iter().enumerate() {
            let (nodes, ws) = graph.weights.row(i);
            let mut a = ddc_core::glam::Vec3::ZERO;
            for (s, (&kk, &w)) in nodes.iter().zip(ws).enumerate() {
                let g = graph.positions[kk as usize];
                let slot = i * m + s;
                node[slot] = kk as i64;
                weight[slot] = w;
                offset[3 * slot..3 * slot + 3].copy_from_slice(&(v - g).to_array());
                a += w * g;
            }
            anchor[3 * i..3 * i + 3].copy_from_slice(&a.to_array());
        }
        Ok(TensorCharacter {
            n,
            k,
            m,
            slot_node: Tensor::from_data(TensorData::new(node, [n * m]), device),
            slot_weight: Tensor::from_data(TensorData::new(weight, [1, n * m, 1]), device),
            slot_offset: Tensor::from_data(TensorData::new(offset, [1, n * m, 1, 3]), device),
            anchor: Tensor::from_data(TensorData::new(anchor, [1, n, 3]), device),
        })
    }

    /// Number of template vertices N.
    pub fn vertex_count(&self) -> usize {
        self.n
    }

    /// Number of graph nodes K.
    pub fn node_count(&self) -> usize {
        self.k
    }

    /// Slots per vertex M (the largest number of nodes influencing one vertex, at least 1).
    pub fn slots_per_vertex(&self) -> usize {
        self.m
    }

    /// Eq. 2 (`eq:vnr`): the deformed canonical vertices y `[B, N, 3]` from Euler angles
    /// `a: [B, K, 3]` (R = Rz·Ry·Rx, [`euler_matrices`]), node translations `t: [B, K, 3]` and
    /// optional displacements `d: [B, N, 3]` (`None` = 0).
    pub fn deform(
        &self,
        a: Tensor<3>,
        t: Tensor<3>,
        d: Option<Tensor<3>>,
    ) -> Result<Tensor<3>, ModelError> {
        let [b, _, _] = a.dims();
        check_dims("node rotations A", [b, self.k, 3], a.dims())?;
        check_dims("node translations T", [b, self.k, 3], t.dims())?;
        if let Some(d) = &d {
            check_dims("vertex displacements D", [b, self.n, 3], d.dims())?;
        }
        let (n, m) = (self.n, self.m);
        // Rotate per node first (K ≪ N·M), then gather the matrices to the slots.
        let rot = rows::select(euler_matrices(a), 1, self.slot_node.clone()); // [B, NM, 3, 3]
                                                                              // Row r of R times the row vector (v̂ − g): Σ_c R[r, c] (v̂ − g)[c].
        let rotated = (rot * self.slot_offset.clone())
            .sum_dim(3)
            .reshape([b, n * m, 3]);
        let moved = rotated + rows::select(t, 1, self.slot_node.clone());
        let blended = (moved * self.slot_weight.clone())
            .reshape([b, n, m, 3])
            .sum_dim(2)
            .reshape([b, n, 3]);
        let y = blended + self.anchor.clone();
        Ok(match d {
            Some(d) => y + d,
            None => y,
        })
    }

    /// Eq. 3 (`eq:vi`): poses canonical vertices `y: [B, N, 3]` with per-vertex skinning
    /// transforms (rotation `[B, N, 3, 3]`, translation `[B, N, 3]` including z): `[B, N, 3]`.
    pub fn pose(&self, y: Tensor<3>, pose: &PoseTransforms) -> Result<Tensor<3>, ModelError> {
        let [b, n, _] = y.dims();
        check_dims("canonical vertices y", [b, self.n, 3], y.dims())?;
        check_dims("skinning rotations", [b, n, 3, 3], pose.rotation.dims())?;
        check_dims("skinning translations", [b, n, 3], pose.translation.dims())?;
        let rotated = (pose.rotation.clone() * y.reshape([b, n, 1, 3]))
            .sum_dim(3)
            .reshape([b, n, 3]);
        Ok(rotated + pose.translation.clone())
    }

    /// Eq. 1 (`eq:character`): the deformed and posed vertices v `[B, N, 3]` (Eq. 2, `eq:vnr`,
    /// then Eq. 3, `eq:vi`).
    pub fn forward(
        &self,
        a: Tensor<3>,
        t: Tensor<3>,
        d: Option<Tensor<3>>,
        pose: &PoseTransforms,
    ) -> Result<Tensor<3>, ModelError> {
        let y = self.deform(a, t, d)?;
        self.pose(y, pose)
    }
}
