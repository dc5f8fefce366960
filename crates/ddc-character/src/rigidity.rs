//! Material-aware rigidity (paper Sec. 3.1 "Acquisition" and the ARAP loss, Eq. 9
//! (`eq:lossARAP`)): per-vertex
//! rigidity s_i from human-parsing labels, per-node means and per-edge weights u_kl.
//!
//! Label table (the 20 LIP human-parsing classes, 0–19; 20 is accepted as "other"):
//!
//! | labels | classes | s_i |
//! | --- | --- | --- |
//! | 1, 2, 3, 4, 13, 14, 15, 16, 17, 18, 19 | hat, hair, glove, sunglasses, face, arms, legs, shoes | [`RIGID`] |
//! | 5, 8, 9, 10 | upper clothes, socks, pants, jumpsuit (tight garments) | [`TIGHT`] |
//! | 6, 7, 11, 12 | dress, coat, scarf, skirt (loose garments) | [`SOFT`] |
//! | 0, 20 | background (should not occur on a template), other | [`DEFAULT_RIGIDITY`] |
//!
//! Without a segmentation every vertex gets [`DEFAULT_RIGIDITY`]. Larger values make the ARAP
//! term stiffer; only ratios matter against the loss weight.

use crate::error::{check_len, CharacterError, Result};
use crate::graph::EmbeddedGraph;

/// Skin, face, hair, shoes: deform (almost) only with the skeleton.
pub const RIGID: f32 = 1.0;
/// Garments that follow the body closely.
pub const TIGHT: f32 = 0.5;
/// Loose garments (skirts, dresses, coats) that swing.
pub const SOFT: f32 = 0.1;
/// Vertices without a (known) label, and every vertex when there is no segmentation.
pub const DEFAULT_RIGIDITY: f32 = 1.0;
/// Largest label accepted.
pub const MAX_LABEL: u8 = 20;

/// Whether `label` is a loose garment (dress 6, coat 7, scarf 11, skirt 12: the [`SOFT`]
/// class), the garments that swing on their own. The evaluation splits its geometry errors
/// into these vertices (`garment`) and all others (`body`, tight garments included).
pub fn is_loose_garment(label: u8) -> bool {
    matches!(label, 6 | 7 | 11 | 12)
}

/// s for one human-parsing label; `None` above [`MAX_LABEL`].
pub fn label_rigidity(label: u8) -> Option<f32> {
    Some(match label {
        1 | 2 | 3 | 4 | 13..=19 => RIGID,
        5 | 8 | 9 | 10 => TIGHT,
        l if is_loose_garment(l) => SOFT,
        0 | 20 => DEFAULT_RIGIDITY,
        _ => return None,
    })
}

/// Per-vertex rigidity s_i `[N]` from per-vertex labels `[N]`, or the default for all `n`
/// vertices when `labels` is `None`.
pub fn vertex_rigidity(labels: Option<&[u8]>, n: usize) -> Result<Vec<f32>> {
    let Some(labels) = labels else {
        return Ok(vec![DEFAULT_RIGIDITY; n]);
    };
    check_len("segmentation labels", n, labels.len())?;
    labels
        .iter()
        .enumerate()
        .map(|(i, &l)| {
            label_rigidity(l).ok_or(CharacterError::IndexOutOfRange {
                what: "segmentation label of vertex",
                index: i,
                value: l as usize,
                bound: MAX_LABEL as usize + 1,
            })
        })
        .collect()
}

/// Per node, the sum of s_i over its attached vertices (w_ik > 0) and their count.
fn node_sums(graph: &EmbeddedGraph, s: &[f32]) -> Result<Vec<(f32, u32)>> {
    graph.validate()?;
    check_len("vertex rigidity", graph.weights.len(), s.len())?;
    let mut sums = vec![(0.0f32, 0u32); graph.node_count()];
    for (i, &si) in s.iter().enumerate() {
        let (nodes, ws) = graph.weights.row(i);
        for (&k, &w) in nodes.iter().zip(ws) {
            if w > 0.0 {
                let e = &mut sums[k as usize];
                e.0 += si;
                e.1 += 1;
            }
        }
    }
    Ok(sums)
}

/// Per-node rigidity `[K]`: the mean s_i of the vertices attached to the node (w_ik > 0);
/// [`DEFAULT_RIGIDITY`] for a node no vertex is attached to.
pub fn node_rigidity(graph: &EmbeddedGraph, s: &[f32]) -> Result<Vec<f32>> {
    Ok(node_sums(graph, s)?
        .iter()
        .map(|&(sum, c)| {
            if c > 0 {
                sum / c as f32
            } else {
                DEFAULT_RIGIDITY
            }
        })
        .collect())
}

fn pair_weight(sums: &[(f32, u32)], k: usize, l: usize) -> f32 {
    let (s, c) = (sums[k].0 + sums[l].0, sums[k].1 + sums[l].1);
    if c > 0 {
        s / c as f32
    } else {
        DEFAULT_RIGIDITY
    }
}

/// ARAP weights u_kl for `graph.edges` `[E]`: the mean s_i over the vertices attached to node
/// k and to node l (a vertex attached to both counts twice).
pub fn edge_rigidity(graph: &EmbeddedGraph, s: &[f32]) -> Result<Vec<f32>> {
    let sums = node_sums(graph, s)?;
    Ok(graph
        .edges
        .iter()
        .map(|&(k, l)| pair_weight(&sums, k as usize, l as usize))
        .collect())
}

/// The same u_kl laid out like `graph.neighbors` (`[2E]`, one per (k, l ∈ N_n(k))), the
/// order the ARAP sum of Eq. 9 (`eq:lossARAP`) runs in.
pub fn neighbor_rigidity(graph: &EmbeddedGraph, s: &[f32]) -> Result<Vec<f32>> {
    let sums = node_sums(graph, s)?;
    let mut out = Vec::with_capacity(graph.neighbors.indices.len());
    for k in 0..graph.node_count() {
        for &l in graph.neighbors.neighbors(k) {
            out.push(pair_weight(&sums, k, l as usize));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loose_garments_are_the_soft_labels() {
        for l in 0..=u8::MAX {
            let soft = label_rigidity(l) == Some(SOFT);
            assert_eq!(is_loose_garment(l), soft, "label {l}");
        }
        assert!([6, 7, 11, 12].into_iter().all(is_loose_garment));
    }
}
