//! The deformation function C (paper Eq. 1–3: `eq:character`, `eq:vnr`, `eq:vi`) on plain f32.
//!
//! - Eq. 2 (`eq:vnr`, canonical pose): y_i = d_i + Σ_k w_ik (R(a_k)(v̂_i − g_k) + g_k + t_k),
//!   with the embedded graph's weights w_ik, rest node positions g_k, Euler angles a_k `[K]`,
//!   node translations t_k `[K]` and per-vertex displacements d_i `[N]`.
//! - Eq. 3 (`eq:vi`, posing): v_i = z + R_sk,i(θ, α) y_i + t_sk,i(θ, α), where (R_sk, t_sk) is
//!   the skinning transform blended at vertex i from its skin weights (DQS by default, LBS on
//!   request; see [`crate::skinning`]). The paper writes Eq. 3 (`eq:vi`) as a sum over the nodes
//!   N_vn(i) with w_ik; since Σ_k w_ik = 1 and we evaluate the skinning at the vertex itself,
//!   this is the usual per-vertex skinning of the deformed canonical surface. z is an extra
//!   global translation; Skeletool skeletons already carry the root translation as DOFs, so
//!   callers pass z = 0 unless they separate it.

use crate::error::{check_len, Result};
use crate::graph::EmbeddedGraph;
use glam::{Mat3, Vec3};
use rayon::prelude::*;

/// Below this many vertices per rayon task, splitting costs more than it saves.
const MIN_POINTS_PER_TASK: usize = 256;

/// R(a) = Rz(a.z) · Ry(a.y) · Rx(a.x) for Euler angles `a = (x, y, z)` in radians (the order
/// the public port of the paper uses): x is applied first.
pub fn euler_to_matrix(a: Vec3) -> Mat3 {
    Mat3::from_rotation_z(a.z) * Mat3::from_rotation_y(a.y) * Mat3::from_rotation_x(a.x)
}

/// The embedded-graph parameters and displacements of one frame.
#[derive(Debug, Clone, Copy)]
pub struct Deformation<'a> {
    /// A: Euler angles a_k per node, `[K]`.
    pub rotations: &'a [Vec3],
    /// T: translations t_k per node, `[K]`, metres.
    pub translations: &'a [Vec3],
    /// D: displacements d_i per vertex, `[N]`, metres; empty means all zero.
    pub displacements: &'a [Vec3],
}

/// Eq. 2 (`eq:vnr`) into `out: [N]`, using `rotations: [K]` as scratch for R(a_k) (no allocation,
/// parallel over vertices). `template: [N]` are the rest positions v̂_i.
pub fn embedded_deformation_into(
    template: &[Vec3],
    graph: &EmbeddedGraph,
    deformation: &Deformation<'_>,
    rotations: &mut [Mat3],
    out: &mut [Vec3],
) -> Result<()> {
    graph.validate()?;
    let k = graph.node_count();
    check_len("template vertices", graph.weights.len(), template.len())?;
    check_len("node rotations A", k, deformation.rotations.len())?;
    check_len("node translations T", k, deformation.translations.len())?;
    if !deformation.displacements.is_empty() {
        check_len(
            "vertex displacements D",
            template.len(),
            deformation.displacements.len(),
        )?;
    }
    check_len("rotation scratch", k, rotations.len())?;
    check_len("deformed vertex buffer", template.len(), out.len())?;
    for (r, a) in rotations.iter_mut().zip(deformation.rotations) {
        *r = euler_to_matrix(*a);
    }
    let rotations = &*rotations;
    let w = &graph.weights;
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_POINTS_PER_TASK)
        .for_each(|(i, y)| {
            let v = template[i];
            let (nodes, ws) = w.row(i);
            let mut acc = deformation
                .displacements
                .get(i)
                .copied()
                .unwrap_or(Vec3::ZERO);
            for (&k, &wk) in nodes.iter().zip(ws) {
                let k = k as usize;
                let g = graph.positions[k];
                acc += wk * (rotations[k] * (v - g) + g + deformation.translations[k]);
            }
            *y = acc;
        });
    Ok(())
}

/// Eq. 2 (`eq:vnr`): the deformed canonical vertices y `[N]` of `template: [N]`.
pub fn embedded_deformation(
    template: &[Vec3],
    graph: &EmbeddedGraph,
    deformation: &Deformation<'_>,
) -> Result<Vec<Vec3>> {
    let mut rotations = vec![Mat3::IDENTITY; graph.node_count()];
    let mut out = vec![Vec3::ZERO; template.len()];
    embedded_deformation_into(template, graph, deformation, &mut rotations, &mut out)?;
    Ok(out)
}
