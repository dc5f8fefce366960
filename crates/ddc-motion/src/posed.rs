//! Windows from frames posed once. A window of F + 1 frames needs F + 1 skinning passes of
//! the graph and the mesh; consecutive windows share F of their frames, but each sees them
//! through its own geometry normalisation. That normalisation only changes the root DOFs
//! (Sec. 3.2), and every skinned bone hangs below the deepest joint those DOFs drive (the
//! *root joint*): so each joint of a normalised frame is G · (the joint in the raw frame)
//! with the rigid G = root_norm · root_raw⁻¹. Skinning commutes with a rigid G (DQS: blending
//! g·q_b is g times the blend, and the antipodality test is unchanged; LBS is linear), so the
//! posed points and node transforms move by the same G. Each raw frame is therefore posed
//! once ([`PosedFrame`]) and every window that contains it costs one FK pass and a rigid
//! transform per frame. The result equals the direct path up to float rounding (tested).

use crate::error::{check_len, Result};
use crate::features::{encode_node, set_pose, FeatureConfig, FeatureWorkspace};
use crate::features::{DELTA_FEATURES_PER_FRAME, EG_FEATURES_PER_FRAME};
use crate::root::RootDofs;
use crate::window::Window;
use ddc_character::kinematics::global_transforms_into;
use ddc_character::skinning::{skin_points_and_transforms_into, skin_points_into};
use ddc_character::{Character, PoseBuffers};
use glam::{Affine3A, Vec3};

/// One raw frame posed by skinning (no normalisation), with the root joint's transform.
#[derive(Debug, Clone)]
pub struct PosedFrame {
    /// Global transform of the root joint under the raw DOFs.
    root: Affine3A,
    /// Posed vertices `[N]`.
    vertices: Vec<Vec3>,
    /// Posed node positions `[K]`.
    node_positions: Vec<Vec3>,
    /// Posed node transforms (R_sk, t_sk) `[K]`.
    node_transforms: Vec<Affine3A>,
    /// FK and skinning scratch.
    pose: PoseBuffers,
}

impl PosedFrame {
    /// Buffers sized for `character`.
    pub fn new(character: &Character) -> PosedFrame {
        let k = character.graph.node_count();
        PosedFrame {
            root: Affine3A::IDENTITY,
            vertices: vec![Vec3::ZERO; character.vertex_count()],
            node_positions: vec![Vec3::ZERO; k],
            node_transforms: vec![Affine3A::IDENTITY; k],
            pose: PoseBuffers::new(character),
        }
    }
}

fn depth(parents: &[Option<usize>], mut j: usize) -> usize {
    let mut d = 0;
    while let Some(p) = parents[j] {
        j = p;
        d += 1;
    }
    d
}

fn is_ancestor_or_self(parents: &[Option<usize>], a: usize, mut j: usize) -> bool {
    loop {
        if j == a {
            return true;
        }
        match parents[j] {
            Some(p) => j = p,
            None => return false,
        }
    }
}

/// The joint below which the normalisation is one rigid transform: the deepest joint the root
/// translation and heading DOFs drive, when all of those joints lie on its path to the root
/// and every skinned bone hangs below it. `None` where that does not hold (then windows are
/// posed directly).
pub(crate) fn root_joint(character: &Character, root: &RootDofs) -> Option<usize> {
    let skeleton = &character.skeleton;
    let parents: Vec<Option<usize>> = skeleton.joints.iter().map(|j| j.parent).collect();
    let dofs = root.translation.iter().chain([&root.rotation_y]);
    let mut driven = Vec::new();
    for &d in dofs {
        driven.extend(skeleton.dofs.get(d)?.joints.iter().map(|&(j, _)| j));
    }
    if driven.iter().any(|&j| j >= parents.len()) {
        return None;
    }
    let deepest = *driven.iter().max_by_key(|&&j| depth(&parents, j))?;
    let chain = driven
        .iter()
        .all(|&j| is_ancestor_or_self(&parents, j, deepest));
    let below = character
        .bone_joints
        .iter()
        .all(|&b| b < parents.len() && is_ancestor_or_self(&parents, deepest, b));
    (chain && below).then_some(deepest)
}

/// Poses the raw frame `dofs` into `out` (one FK pass, graph and mesh skinning).
pub(crate) fn pose_frame_into(
    character: &Character,
    cfg: &FeatureConfig,
    root_joint: usize,
    dofs: &[f32],
    out: &mut PosedFrame,
) -> Result<()> {
    check_len(
        "posed frame: vertices",
        character.vertex_count(),
        out.vertices.len(),
    )?;
    check_len(
        "posed frame: nodes",
        character.graph.node_count(),
        out.node_positions.len(),
    )?;
    set_pose(character, dofs, &mut out.pose)?;
    out.root = out.pose.globals[root_joint];
    skin_points_and_transforms_into(
        &character.node_skin,
        &out.pose.skinning,
        cfg.skinning,
        &character.graph.positions,
        &mut out.node_positions,
        &mut out.node_transforms,
    )?;
    skin_points_into(
        &character.skin_weights,
        &out.pose.skinning,
        cfg.skinning,
        &character.mesh.positions,
        &mut out.vertices,
    )?;
    Ok(())
}

/// M_eg and M_delta of the normalised window `window` whose frames are `posed` (oldest first,
/// the same raw frames the window was normalised from).
#[allow(clippy::too_many_arguments)]
pub(crate) fn features_from_posed_into(
    character: &Character,
    cfg: &FeatureConfig,
    root_joint: usize,
    window: &Window,
    posed: &[&PosedFrame],
    ws: &mut FeatureWorkspace,
    eg: &mut [f32],
    delta: &mut [f32],
) -> Result<()> {
    check_len(
        "posed frames per window (F + 1)",
        window.frame_count(),
        posed.len(),
    )?;
    let (k, n) = (character.graph.node_count(), character.vertex_count());
    let (eg_w, delta_w) = (
        EG_FEATURES_PER_FRAME * window.frame_count(),
        DELTA_FEATURES_PER_FRAME * window.frame_count(),
    );
    check_len("M_eg buffer", k * eg_w, eg.len())?;
    check_len("M_delta buffer", n * delta_w, delta.len())?;
    for (f, (dofs, p)) in window.frames().zip(posed).enumerate() {
        check_len("posed frame: vertices", n, p.vertices.len())?;
        check_len("posed frame: nodes", k, p.node_positions.len())?;
        let b = &mut ws.pose;
        global_transforms_into(&character.skeleton, dofs, &mut b.theta, &mut b.globals)?;
        let g = b.globals[root_joint] * p.root.inverse();
        let col = f * EG_FEATURES_PER_FRAME;
        let nodes = p.node_positions.iter().zip(&p.node_transforms);
        for (row, (&pos, xf)) in eg.chunks_exact_mut(eg_w).zip(nodes) {
            let (r, t) = encode_node(cfg, g.transform_point3(pos), &(g * *xf));
            row[col..col + 3].copy_from_slice(&r.to_array());
            row[col + 3..col + 6].copy_from_slice(&t.to_array());
        }
        let col = f * DELTA_FEATURES_PER_FRAME;
        for (row, &v) in delta.chunks_exact_mut(delta_w).zip(&p.vertices) {
            row[col..col + 3].copy_from_slice(&g.transform_point3(v).to_array());
        }
    }
    Ok(())
}
