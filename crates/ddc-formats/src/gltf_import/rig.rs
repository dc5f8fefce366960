//! The glTF node hierarchy expressed as a Skeletool joint chain (see the module docs of
//! [`super`] for the model).

use super::euler::{self, Order, ORDERS};
use super::{Scene64, Trs64};
use crate::bvh::bone_safe_name;
use ddc_core::{Dof, ErrorKind, InputError, Joint, JointKind, Location, Skeleton};
use glam::{DMat3, DQuat, DVec3, Vec3};
use std::path::Path;

/// Translation deltas below this (metres, world-aligned) are treated as not animated.
const TRANSLATION_TOL_M: f64 = 1e-5;
/// Rotation deltas below this (radians) are treated as not animated.
const ROTATION_TOL_RAD: f64 = 1e-5;
/// Relative tolerance for "uniform" and "not animated" scales.
pub(crate) const SCALE_TOL: f64 = 1e-3;

/// Conversion plan of one converted node.
struct Plan {
    node: usize,
    has_t: bool,
    order: Option<Order>,
    /// Index of the node's first DOF.
    first_dof: usize,
}

/// The converted rig.
pub(crate) struct Rig {
    pub skeleton: Skeleton,
    /// The last model joint of each glTF node that became a chain.
    pub joint_of_node: Vec<Option<usize>>,
    plans: Vec<Plan>,
    /// Rest world rotation and accumulated uniform scale of every node.
    rest_q: Vec<DQuat>,
    rest_k: Vec<f64>,
}

fn scale_is_uniform(s: DVec3) -> bool {
    s.x > 0.0 && ((s.y - s.x).abs().max((s.z - s.x).abs())) <= SCALE_TOL * s.x
}

/// Parent's rest world rotation and scale (identity for roots).
fn parent_frame(scene: &Scene64, q: &[DQuat], k: &[f64], n: usize) -> (DQuat, f64) {
    scene.parents[n].map_or((DQuat::IDENTITY, 1.0), |p| (q[p], k[p]))
}

/// Local rotation of the chain in the world-aligned rest frame: Q_p⁰ · r · r⁰⁻¹ · Q_p⁰⁻¹.
fn chain_rotation(qp: DQuat, r: DQuat, r0: DQuat) -> DMat3 {
    DMat3::from_quat((qp * r * r0.inverse() * qp.inverse()).normalize())
}

/// Builds the joint model for the nodes on the paths to `joints`, given the sampled local TRS
/// of every clip frame (`clips[c][f][node]`), which decide which DOFs exist.
pub(crate) fn build(
    file: &Path,
    scene: &Scene64,
    joints: &[usize],
    clips: &[Vec<Vec<Trs64>>],
) -> Result<Rig, InputError> {
    let n = scene.parents.len();
    let mut on_path = vec![false; n];
    let mut is_joint = vec![false; n];
    for &j in joints {
        is_joint[j] = true;
        let mut cur = Some(j);
        while let Some(c) = cur {
            on_path[c] = true;
            cur = scene.parents[c];
        }
    }
    let frames = || clips.iter().flatten();
    let animated = |node: usize| frames().any(|f| f[node] != scene.rest[node]);
    // Rest world frames, parents first.
    let (mut rest_q, mut rest_k) = (vec![DQuat::IDENTITY; n], vec![1.0; n]);
    let mut collapsed = vec![false; n];
    for &node in &scene.order {
        let (qp, kp) = parent_frame(scene, &rest_q, &rest_k, node);
        let r = &scene.rest[node];
        rest_q[node] = (qp * r.r).normalize();
        rest_k[node] = kp * r.s.x;
        let has_path_child = scene.children[node].iter().any(|&c| on_path[c]);
        if on_path[node] && has_path_child && !scale_is_uniform(r.s) {
            return Err(InputError::new(
                ErrorKind::Unsupported,
                file,
                Location::File,
                format!("node `{}` scale", scene.names[node]),
                format!("non-uniform or negative scale {:?} above other joints", r.s),
            ));
        }
        let parent_collapsed = scene.parents[node].is_none_or(|p| collapsed[p]);
        collapsed[node] = on_path[node] && !is_joint[node] && parent_collapsed && !animated(node);
    }
    let mut skel = Skeleton::default();
    let mut joint_of_node = vec![None; n];
    let mut plans = Vec::new();
    let mut used_names = std::collections::HashSet::new();
    for &node in &scene.order {
        if !on_path[node] || collapsed[node] {
            continue;
        }
        let parent = scene.parents[node];
        let model_parent = parent.and_then(|p| joint_of_node[p]);
        let (qp, kp) = parent_frame(scene, &rest_q, &rest_k, node);
        let r0 = scene.rest[node];
        let t_moves =
            frames().any(|f| (qp * ((f[node].t - r0.t) * kp)).length() > TRANSLATION_TOL_M);
        let r_moves = frames().any(|f| {
            (f[node].r * r0.r.inverse())
                .normalize()
                .angle_between(DQuat::IDENTITY)
                > ROTATION_TOL_RAD
        });
        let has_t = model_parent.is_none() || t_moves;
        // The model root turns about y (the heading) outermost: the geometry normalisation
        // (Sec. 3.2) subtracts the current frame's heading α_y, and its heading-frame
        // translation needs that rotation outermost (`ddc_motion::RootDofs::y_is_outermost`).
        let orders: &[Order] = match model_parent {
            None => &HEADING_FIRST,
            Some(_) => &ORDERS,
        };
        let order =
            (is_joint[node] || r_moves).then(|| best_order(scene, node, qp, frames(), orders));
        // Offset: the rest position relative to the parent's, in the parent's world-aligned
        // rest frame (all model frames are world-aligned at rest).
        let parent_pos = match (parent, model_parent) {
            (Some(p), Some(_)) => scene.rest_pos[p],
            _ => DVec3::ZERO,
        };
        let offset = (scene.rest_pos[node] - parent_pos).as_vec3();
        let mut base = bone_safe_name(&scene.names[node]);
        if !used_names.insert(base.clone()) {
            base = format!("{base}-{node}");
            used_names.insert(base.clone());
        }
        let mut axes: Vec<(JointKind, usize, &str)> = Vec::new();
        if has_t {
            axes.extend([
                (JointKind::Prismatic, 0, "tx"),
                (JointKind::Prismatic, 1, "ty"),
                (JointKind::Prismatic, 2, "tz"),
            ]);
        }
        if let Some(o) = order {
            for a in o {
                axes.push((JointKind::Revolute, a, ["rx", "ry", "rz"][a]));
            }
        }
        let first_dof = skel.dofs.len();
        let mut last = model_parent;
        let mut off = Some(offset);
        for (kind, a, suffix) in &axes {
            let name = format!("{base}_{suffix}");
            skel.joints.push(Joint {
                name: name.clone(),
                kind: *kind,
                parent: last,
                offset: off.take().unwrap_or(Vec3::ZERO),
                axis: Vec3::AXES[*a],
                scale: 1.0,
            });
            let j = skel.joints.len() - 1;
            skel.dofs.push(Dof {
                name,
                limits: None,
                joints: vec![(j, 1.0)],
            });
            last = Some(j);
        }
        if let Some(offset) = off {
            skel.joints.push(Joint {
                name: format!("{base}_fixed"),
                kind: JointKind::Revolute,
                parent: last,
                offset,
                axis: Vec3::X,
                scale: 1.0,
            });
            last = Some(skel.joints.len() - 1);
        }
        joint_of_node[node] = last;
        plans.push(Plan {
            node,
            has_t,
            order,
            first_dof,
        });
    }
    Ok(Rig {
        skeleton: skel,
        joint_of_node,
        plans,
        rest_q,
        rest_k,
    })
}

/// The orders a model root may take: y (up, the heading) outermost.
const HEADING_FIRST: [Order; 2] = [[1, 0, 2], [1, 2, 0]];

/// The Euler order of `orders` keeping the middle angle farthest from gimbal lock over all
/// frames.
fn best_order<'a>(
    scene: &Scene64,
    node: usize,
    qp: DQuat,
    frames: impl Iterator<Item = &'a Vec<Trs64>>,
    orders: &[Order],
) -> Order {
    let mats: Vec<DMat3> = frames
        .map(|f| chain_rotation(qp, f[node].r, scene.rest[node].r))
        .collect();
    let mut best = (orders[0], -1.0);
    for &o in orders {
        let m = mats.iter().map(|m| euler::margin(m, o)).fold(1.0, f64::min);
        if m > best.1 + 1e-3 {
            best = (o, m);
        }
    }
    best.0
}

impl Rig {
    /// DOF values `[frames][dofs]` of a clip given its sampled local TRS `frames[f][node]`.
    /// Angles are continuous across frames (no 2π jumps).
    pub fn dof_frames(&self, scene: &Scene64, frames: &[Vec<Trs64>]) -> Vec<Vec<f32>> {
        let nd = self.skeleton.dofs.len();
        let mut prev: Vec<Option<[f64; 3]>> = vec![None; self.plans.len()];
        let mut out = Vec::with_capacity(frames.len());
        for f in frames {
            let mut row = vec![0.0f32; nd];
            for (pi, plan) in self.plans.iter().enumerate() {
                let node = plan.node;
                let (qp, kp) = parent_frame(scene, &self.rest_q, &self.rest_k, node);
                let r0 = scene.rest[node];
                let mut d = plan.first_dof;
                if plan.has_t {
                    let delta = qp * ((f[node].t - r0.t) * kp);
                    row[d..d + 3].copy_from_slice(&delta.as_vec3().to_array());
                    d += 3;
                }
                if let Some(o) = plan.order {
                    let m = chain_rotation(qp, f[node].r, r0.r);
                    let a = euler::decompose_near(&m, o, prev[pi]);
                    prev[pi] = Some(a);
                    for (k, v) in a.iter().enumerate() {
                        row[d + k] = *v as f32;
                    }
                }
            }
            out.push(row);
        }
        out
    }
}
