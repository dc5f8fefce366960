//! Plain-f32 inputs of the stages that do not need a network: the posed-graph features M_eg
//! and the silhouette image of a loaded view.
//!
//! `ddc-motion` computes M_eg with the paper's normalisations; [`posed_graph_features`] is
//! the same layout without them (the caller passes already-normalised DOFs, or raw ones in
//! tests), so a stage can run without that crate.

use super::StageError;
use ddc_character::{Character, PoseBuffers, Skinning};
use ddc_core::glam::{Affine3A, Mat3, Quat, Vec3};
use ddc_learn::losses::SilhouetteImage;
use ddc_render::{GrayImage, Mask};

/// Features per node and frame in M_eg: rotation vector (3) and posed position (3).
pub const EG_FEATURES_PER_FRAME: usize = 6;

/// The rotation vector angle · axis (angle ∈ [0, π]) of a rotation matrix.
fn axis_angle(m: Mat3) -> Vec3 {
    let mut q = Quat::from_mat3(&m).normalize();
    if q.w < 0.0 {
        q = -q; // q and −q are the same rotation; w ≥ 0 keeps the angle in [0, π]
    }
    let s = Vec3::new(q.x, q.y, q.z);
    let sin_half = s.length();
    if sin_half < 1e-7 {
        return 2.0 * s; // near the identity ω ≈ 2 (x, y, z), avoiding 0/0
    }
    s * (2.0 * sin_half.atan2(q.w) / sin_half)
}

/// M_eg `[K, 6(F+1)]` (row-major) of a window of `F+1` DOF vectors `window[f]: [D]`,
/// oldest first: per node and frame the rotation vector of the node's blended skinning
/// rotation and its posed position (`Character::pose_nodes_into`), frame `f` in columns
/// `6f..6f+6`.
pub fn posed_graph_features(
    character: &Character,
    window: &[&[f32]],
    method: Skinning,
) -> Result<Vec<f32>, StageError> {
    let k = character.graph.node_count();
    let width = EG_FEATURES_PER_FRAME * window.len();
    let mut out = vec![0.0; k * width];
    let mut buffers = PoseBuffers::new(character);
    let mut pos = vec![Vec3::ZERO; k];
    let mut xf = vec![Affine3A::IDENTITY; k];
    for (f, dofs) in window.iter().enumerate() {
        character.pose_nodes_into(dofs, method, &mut buffers, &mut pos, &mut xf)?;
        for (node, (p, x)) in pos.iter().zip(&xf).enumerate() {
            let col = node * width + f * EG_FEATURES_PER_FRAME;
            out[col..col + 3].copy_from_slice(&axis_angle(Mat3::from(x.matrix3)).to_array());
            out[col + 3..col + 6].copy_from_slice(&p.to_array());
        }
    }
    Ok(out)
}

/// The [`SilhouetteImage`] of a view from its mask and its cached contour distance `D_c`
/// (as the capture loader returns them), without recomputing the distance transform.
pub fn silhouette_image(mask: &Mask, distance: &GrayImage) -> Result<SilhouetteImage, StageError> {
    if mask.size() != distance.size() || mask.data.len() != distance.data.len() {
        return Err(StageError::Batch(format!(
            "mask {:?} and distance image {:?} differ in size",
            mask.size(),
            distance.size()
        )));
    }
    Ok(SilhouetteImage::from_distance(mask, distance.clone()))
}

/// M_delta `[N, 3(F+1)]` (row-major) of a window of `F+1` DOF vectors, oldest first: the
/// template posed by skinning in each frame, frame `f` in columns `3f..3f+3`.
pub fn posed_mesh_features(
    character: &Character,
    window: &[&[f32]],
    method: Skinning,
) -> Result<Vec<f32>, StageError> {
    let n = character.vertex_count();
    let width = 3 * window.len();
    let mut out = vec![0.0; n * width];
    for (f, dofs) in window.iter().enumerate() {
        let posed = character.pose(dofs, method)?;
        for (i, p) in posed.iter().enumerate() {
            out[i * width + 3 * f..i * width + 3 * f + 3].copy_from_slice(&p.to_array());
        }
    }
    Ok(out)
}
