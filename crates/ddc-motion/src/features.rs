//! Network inputs from a normalised window: the posed embedded graph M_eg (paper Sec. 3.3.1)
//! and the posed template M_delta (Sec. 3.5.1), both by dual-quaternion skinning.
//!
//! Layouts (row-major, frames oldest first, f = 0 is t−F and f = F is the current frame t):
//! - M_eg `[K, 6(F+1)]`: row k, column `6f + c`; c = 0..3 the encoded node rotation R_sk,k
//!   ([`RotationEncoding`]), c = 3..6 the node translation ([`NodeTranslation`]). Each node's
//!   features are contiguous, as the SAGC kernels' `x: [B, K, H]` expect, and inside a row
//!   the frames are the outer index ("frame-major"): H = 6(F+1) = 18 for F = 2.
//! - M_delta `[N, 3(F+1)]`: row i, column `3f + c`, the posed vertex i of frame f (metres).
//! - posed windows for the texture path `[(F+1), N]` points, frame-major (one posed mesh per
//!   frame, ready for per-vertex normals and a uv-space raster).
//!
//! One forward-kinematics and skinning-pose update per frame serves both M_eg and M_delta in
//! [`geometry_features_into`]. The `_into` functions allocate nothing; [`FeatureWorkspace`]
//! holds every scratch buffer.

use crate::error::{check_len, Result};
use crate::rotation::{orthonormalise, RotationEncoding};
use crate::window::Window;
use ddc_character::kinematics::{global_transforms_into, skinning_transforms_into};
use ddc_character::skinning::{skin_points_and_transforms_into, skin_points_into};
use ddc_character::{Character, PoseBuffers, Skinning};
use glam::{Affine3A, Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// Features per graph node and frame in M_eg.
pub const EG_FEATURES_PER_FRAME: usize = 6;
/// Features per vertex and frame in M_delta.
pub const DELTA_FEATURES_PER_FRAME: usize = 3;

/// Which 3 numbers stand for a posed node's translation in M_eg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum NodeTranslation {
    /// The posed node position R_sk g_k + t_sk (metres): the same space as M_delta's vertices.
    #[default]
    Position,
    /// The blended skinning translation t_sk alone.
    SkinTranslation,
}

/// How the features are computed; the default is the paper's (DQS) with the choices above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FeatureConfig {
    /// Skinning used to pose graph and mesh (the paper: DQS).
    pub skinning: Skinning,
    /// Rotation encoding in M_eg.
    pub rotation: RotationEncoding,
    /// Translation features in M_eg.
    pub node_translation: NodeTranslation,
}

/// Scratch for the feature functions, sized for one character; reuse it across frames.
#[derive(Debug, Clone)]
pub struct FeatureWorkspace {
    /// FK and skinning-pose buffers.
    pub pose: PoseBuffers,
    /// Posed node positions `[K]`.
    pub node_positions: Vec<Vec3>,
    /// Posed node transforms (R_sk, t_sk) `[K]`.
    pub node_transforms: Vec<Affine3A>,
    /// Posed vertices `[N]`.
    pub vertices: Vec<Vec3>,
}

impl FeatureWorkspace {
    /// Buffers sized for `character`.
    pub fn new(character: &Character) -> FeatureWorkspace {
        let k = character.graph.node_count();
        FeatureWorkspace {
            pose: PoseBuffers::new(character),
            node_positions: vec![Vec3::ZERO; k],
            node_transforms: vec![Affine3A::IDENTITY; k],
            vertices: vec![Vec3::ZERO; character.vertex_count()],
        }
    }

    fn check(&self, c: &Character) -> Result<()> {
        let k = c.graph.node_count();
        check_len("workspace: node positions", k, self.node_positions.len())?;
        check_len("workspace: node transforms", k, self.node_transforms.len())?;
        check_len("workspace: vertices", c.vertex_count(), self.vertices.len())?;
        check_len(
            "workspace: joints",
            c.skeleton.joints.len(),
            self.pose.globals.len(),
        )?;
        check_len(
            "workspace: bones",
            c.bone_joints.len(),
            self.pose.bones.len(),
        )
    }
}

/// Length of M_eg: K · 6(F+1).
pub fn eg_len(character: &Character, frames_before: usize) -> usize {
    character.graph.node_count() * EG_FEATURES_PER_FRAME * (frames_before + 1)
}

/// Length of M_delta: N · 3(F+1).
pub fn delta_len(character: &Character, frames_before: usize) -> usize {
    character.vertex_count() * DELTA_FEATURES_PER_FRAME * (frames_before + 1)
}

/// Updates the per-bone skinning pose of `dofs` (one FK pass).
pub(crate) fn set_pose(character: &Character, dofs: &[f32], b: &mut PoseBuffers) -> Result<()> {
    global_transforms_into(&character.skeleton, dofs, &mut b.theta, &mut b.globals)?;
    skinning_transforms_into(
        &b.globals,
        &character.bone_joints,
        &character.binds,
        &mut b.bones,
    )?;
    b.skinning.set(&b.bones)?;
    Ok(())
}

/// Poses the graph nodes of the current skinning pose into the workspace.
fn pose_nodes(character: &Character, method: Skinning, ws: &mut FeatureWorkspace) -> Result<()> {
    skin_points_and_transforms_into(
        &character.node_skin,
        &ws.pose.skinning,
        method,
        &character.graph.positions,
        &mut ws.node_positions,
        &mut ws.node_transforms,
    )?;
    Ok(())
}

/// Writes frame `f` of M_eg from the posed nodes in the workspace.
fn write_eg_frame(
    cfg: &FeatureConfig,
    ws: &FeatureWorkspace,
    f: usize,
    width: usize,
    out: &mut [f32],
) {
    let col = f * EG_FEATURES_PER_FRAME;
    let nodes = ws.node_positions.iter().zip(&ws.node_transforms);
    for (row, (p, xf)) in out.chunks_exact_mut(width).zip(nodes) {
        let (r, t) = encode_node(cfg, *p, xf);
        row[col..col + 3].copy_from_slice(&r.to_array());
        row[col + 3..col + 6].copy_from_slice(&t.to_array());
    }
}

/// A posed node's 6 M_eg features: the encoded rotation of its transform `xf` and its
/// translation feature (`position` or the skinning translation).
pub(crate) fn encode_node(cfg: &FeatureConfig, position: Vec3, xf: &Affine3A) -> (Vec3, Vec3) {
    let mut m = Mat3::from(xf.matrix3);
    if cfg.skinning == Skinning::Lbs {
        m = orthonormalise(m);
    }
    let t = match cfg.node_translation {
        NodeTranslation::Position => position,
        NodeTranslation::SkinTranslation => Vec3::from(xf.translation),
    };
    (cfg.rotation.encode(m), t)
}

/// Writes frame `f` of M_delta from the posed vertices in the workspace.
fn write_delta_frame(ws: &FeatureWorkspace, f: usize, width: usize, out: &mut [f32]) {
    let col = f * DELTA_FEATURES_PER_FRAME;
    for (row, v) in out.chunks_exact_mut(width).zip(&ws.vertices) {
        row[col..col + 3].copy_from_slice(&v.to_array());
    }
}

fn check_window(character: &Character, window: &Window) -> Result<()> {
    check_len(
        "window dofs vs skeleton",
        character.dof_count(),
        window.dof_count(),
    )
}

/// M_eg `[K, 6(F+1)]` of a normalised `window` into `out` (no allocation; module docs).
pub fn eg_features_into(
    character: &Character,
    window: &Window,
    cfg: &FeatureConfig,
    ws: &mut FeatureWorkspace,
    out: &mut [f32],
) -> Result<()> {
    check_window(character, window)?;
    ws.check(character)?;
    check_len(
        "M_eg buffer",
        eg_len(character, window.frames_before()),
        out.len(),
    )?;
    let width = EG_FEATURES_PER_FRAME * window.frame_count();
    for (f, dofs) in window.frames().enumerate() {
        set_pose(character, dofs, &mut ws.pose)?;
        pose_nodes(character, cfg.skinning, ws)?;
        write_eg_frame(cfg, ws, f, width, out);
    }
    Ok(())
}

/// M_delta `[N, 3(F+1)]` of a normalised `window` into `out` (no allocation; module docs).
pub fn delta_features_into(
    character: &Character,
    window: &Window,
    cfg: &FeatureConfig,
    ws: &mut FeatureWorkspace,
    out: &mut [f32],
) -> Result<()> {
    check_window(character, window)?;
    ws.check(character)?;
    check_len(
        "M_delta buffer",
        delta_len(character, window.frames_before()),
        out.len(),
    )?;
    let width = DELTA_FEATURES_PER_FRAME * window.frame_count();
    for (f, dofs) in window.frames().enumerate() {
        set_pose(character, dofs, &mut ws.pose)?;
        skin_points_into(
            &character.skin_weights,
            &ws.pose.skinning,
            cfg.skinning,
            &character.mesh.positions,
            &mut ws.vertices,
        )?;
        write_delta_frame(ws, f, width, out);
    }
    Ok(())
}

/// M_eg `[K, 6(F+1)]` and M_delta `[N, 3(F+1)]` together, one FK pass per frame (no
/// allocation). The real-time geometry path.
pub fn geometry_features_into(
    character: &Character,
    window: &Window,
    cfg: &FeatureConfig,
    ws: &mut FeatureWorkspace,
    eg: &mut [f32],
    delta: &mut [f32],
) -> Result<()> {
    check_window(character, window)?;
    ws.check(character)?;
    let fb = window.frames_before();
    check_len("M_eg buffer", eg_len(character, fb), eg.len())?;
    check_len("M_delta buffer", delta_len(character, fb), delta.len())?;
    let eg_width = EG_FEATURES_PER_FRAME * window.frame_count();
    let delta_width = DELTA_FEATURES_PER_FRAME * window.frame_count();
    for (f, dofs) in window.frames().enumerate() {
        set_pose(character, dofs, &mut ws.pose)?;
        pose_nodes(character, cfg.skinning, ws)?;
        write_eg_frame(cfg, ws, f, eg_width, eg);
        skin_points_into(
            &character.skin_weights,
            &ws.pose.skinning,
            cfg.skinning,
            &character.mesh.positions,
            &mut ws.vertices,
        )?;
        write_delta_frame(ws, f, delta_width, delta);
    }
    Ok(())
}

/// The template posed by each row of `window`: `out: [(F+1)·N]`, frame-major (frame f's
/// vertices at `f·N..(f+1)·N`). With a texture-normalised window this is the geometry the
/// TexNet normal maps are rendered from (Sec. 3.6). No allocation.
pub fn pose_window_into(
    character: &Character,
    window: &Window,
    skinning: Skinning,
    ws: &mut FeatureWorkspace,
    out: &mut [Vec3],
) -> Result<()> {
    check_window(character, window)?;
    ws.check(character)?;
    let n = character.vertex_count();
    check_len("posed window buffer", n * window.frame_count(), out.len())?;
    for (dofs, dst) in window.frames().zip(out.chunks_exact_mut(n.max(1))) {
        set_pose(character, dofs, &mut ws.pose)?;
        skin_points_into(
            &character.skin_weights,
            &ws.pose.skinning,
            skinning,
            &character.mesh.positions,
            dst,
        )?;
    }
    Ok(())
}

/// M_eg `[K, 6(F+1)]`, allocating.
pub fn eg_features(
    character: &Character,
    window: &Window,
    cfg: &FeatureConfig,
) -> Result<Vec<f32>> {
    let mut ws = FeatureWorkspace::new(character);
    let mut out = vec![0.0; eg_len(character, window.frames_before())];
    eg_features_into(character, window, cfg, &mut ws, &mut out)?;
    Ok(out)
}

/// M_delta `[N, 3(F+1)]`, allocating.
pub fn delta_features(
    character: &Character,
    window: &Window,
    cfg: &FeatureConfig,
) -> Result<Vec<f32>> {
    let mut ws = FeatureWorkspace::new(character);
    let mut out = vec![0.0; delta_len(character, window.frames_before())];
    delta_features_into(character, window, cfg, &mut ws, &mut out)?;
    Ok(out)
}
