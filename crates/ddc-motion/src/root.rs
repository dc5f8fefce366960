//! Which DOFs are the global translation z and the global rotation α (paper Sec. 3.2).
//!
//! Skeletool skeletons (and the BVH/glTF imports, and the studio rig) put the global transform
//! on a **root chain**: joint 0 and the joints that follow it at the same place (zero offset,
//! each the only child of the previous one), e.g. `Root_tx, Root_ty, Root_tz` (prismatic) then
//! `Root_ry, Root_rz, Root_rx` (revolute; one common 107-DOF layout has rotation y, z, x at
//! DOFs 3–5). [`RootDofs::detect`] reads that chain:
//! - translation: the DOFs of the chain's prismatic joints along ±x, ±y, ±z, which must come
//!   before the chain's first revolute joint (so they translate in world axes);
//! - rotations: the DOFs of the chain's revolute joints, in chain order;
//! - rotation y (the heading α_y): the DOF of the first chain revolute joint with axis ±y.
//!
//! When a skeleton does not follow that pattern, build [`RootDofs`] by hand.
//!
//! The paper normalises α_y by subtracting DOF values. That removes the global heading exactly
//! when the y joint is the **outermost** rotation of the root (applied first from the world
//! side: R = R_y · R_rest…, as in the y, z, x layout); then a global y rotation of the whole
//! motion only adds a constant to that one DOF. With another order (e.g. BVH roots with
//! `Zrotation Xrotation Yrotation`) the subtraction is still what the paper does on the DOF,
//! but it is not a heading normalisation; [`RootDofs::y_is_outermost`] tells which case holds.

use crate::error::{MotionError, Result};
use ddc_core::{JointKind, Skeleton};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// An axis counts as ±x/±y/±z when its unit vector is this close (|cos| ≥ 1 − tol).
const AXIS_TOL: f32 = 1e-4;
/// A chain joint must sit at its parent: |offset · scale| below this (metres).
const OFFSET_TOL_M: f32 = 1e-6;

/// The global DOFs of a skeleton: translation z (world x, y, z) and rotation α.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RootDofs {
    /// DOF indices moving the root along world x, y and z (z of the paper).
    pub translation: [usize; 3],
    /// DOF index of the rotation about world y (α_y, the heading).
    pub rotation_y: usize,
    /// Every root rotation DOF (α of the paper) in chain order, `rotation_y` included.
    pub rotations: Vec<usize>,
}

/// The root chain: joint 0 and the joints that follow it at the same place (see the module
/// docs), as joint indices in chain order. Empty for a skeleton without joints.
pub fn root_chain(skeleton: &Skeleton) -> Vec<usize> {
    let joints = &skeleton.joints;
    let mut chain = Vec::new();
    if joints.first().is_none_or(|j| j.parent.is_some()) {
        return chain;
    }
    let mut at = 0usize;
    chain.push(at);
    loop {
        let mut children = joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.parent == Some(at));
        let (Some((c, child)), None) = (children.next(), children.next()) else {
            return chain;
        };
        if (child.offset * child.scale).length() > OFFSET_TOL_M {
            return chain;
        }
        chain.push(c);
        at = c;
    }
}

/// Which world axis (0 = x, 1 = y, 2 = z) a unit-ish `axis` is parallel to.
fn world_axis(axis: Vec3) -> Option<usize> {
    let a = axis.normalize_or_zero();
    (0..3).find(|&i| a[i].abs() >= 1.0 - AXIS_TOL)
}

/// The DOFs driving joint `j`.
fn dofs_of_joint(skeleton: &Skeleton, j: usize) -> impl Iterator<Item = usize> + '_ {
    skeleton
        .dofs
        .iter()
        .enumerate()
        .filter(move |(_, d)| d.joints.iter().any(|&(jj, _)| jj == j))
        .map(|(d, _)| d)
}

impl RootDofs {
    /// Detects the root DOFs from the skeleton's root chain (see the module docs).
    pub fn detect(skeleton: &Skeleton) -> Result<RootDofs> {
        let chain = root_chain(skeleton);
        if chain.is_empty() {
            return Err(MotionError::Root("skeleton has no root joint 0".into()));
        }
        let mut translation: [Option<usize>; 3] = [None; 3];
        let mut rotations = Vec::new();
        let mut rotation_y = None;
        let mut seen_revolute = false;
        for &j in &chain {
            let joint = &skeleton.joints[j];
            let mut drivers = dofs_of_joint(skeleton, j);
            let (dof, extra) = (drivers.next(), drivers.next());
            let Some(d) = dof else { continue };
            if extra.is_some() {
                return Err(MotionError::Root(format!(
                    "root joint `{}` is driven by several dofs",
                    joint.name
                )));
            }
            match joint.kind {
                JointKind::Prismatic => {
                    if seen_revolute {
                        return Err(MotionError::Root(format!(
                            "prismatic root joint `{}` comes after a root rotation",
                            joint.name
                        )));
                    }
                    let a = world_axis(joint.axis).ok_or_else(|| {
                        MotionError::Root(format!(
                            "prismatic root joint `{}` is not along x, y or z",
                            joint.name
                        ))
                    })?;
                    if translation[a].replace(d).is_some() {
                        return Err(MotionError::Root(format!(
                            "two root translations along axis {a}"
                        )));
                    }
                }
                JointKind::Revolute => {
                    seen_revolute = true;
                    if !rotations.contains(&d) {
                        rotations.push(d);
                    }
                    if rotation_y.is_none() && world_axis(joint.axis) == Some(1) {
                        rotation_y = Some(d);
                    }
                }
            }
        }
        let name = ["x", "y", "z"];
        let mut t = [0usize; 3];
        for (a, slot) in translation.iter().enumerate() {
            t[a] = slot.ok_or_else(|| {
                MotionError::Root(format!("no root translation dof along {}", name[a]))
            })?;
        }
        let rotation_y = rotation_y.ok_or_else(|| {
            MotionError::Root("no root rotation about y on the root chain".into())
        })?;
        let root = RootDofs {
            translation: t,
            rotation_y,
            rotations,
        };
        root.validate(skeleton)?;
        Ok(root)
    }

    /// Checks the indices against the skeleton: in range and the four global DOFs distinct.
    pub fn validate(&self, skeleton: &Skeleton) -> Result<()> {
        let d = skeleton.dofs.len();
        let global = self.global_dofs();
        for &i in global.iter().chain(&self.rotations) {
            if i >= d {
                return Err(MotionError::IndexOutOfRange {
                    what: "root dof",
                    index: i,
                    bound: d,
                });
            }
        }
        for (a, x) in global.iter().enumerate() {
            if global[..a].contains(x) {
                return Err(MotionError::Root(format!("dof {x} is listed twice")));
            }
        }
        Ok(())
    }

    /// The four DOFs the geometry normalisation changes: translation x, y, z and rotation y.
    pub fn global_dofs(&self) -> [usize; 4] {
        let [x, y, z] = self.translation;
        [x, y, z, self.rotation_y]
    }

    /// The joint `rotation_y` drives when it drives exactly one revolute joint with axis ±y:
    /// `(joint, weight)`.
    pub fn heading_joint(&self, skeleton: &Skeleton) -> Option<(usize, f32)> {
        let dof = skeleton.dofs.get(self.rotation_y)?;
        let [(j, w)] = dof.joints[..] else {
            return None;
        };
        let joint = skeleton.joints.get(j)?;
        let ok = joint.kind == JointKind::Revolute && world_axis(joint.axis) == Some(1);
        ok.then_some((j, w))
    }

    /// True when subtracting the `rotation_y` DOF removes a global heading exactly: it drives
    /// one revolute ±y joint, and every ancestor of that joint is prismatic or driven by no
    /// DOF (so its axis is the world y axis and no rotation is applied before it).
    pub fn y_is_outermost(&self, skeleton: &Skeleton) -> bool {
        let Some((j, _)) = self.heading_joint(skeleton) else {
            return false;
        };
        let mut p = skeleton.joints[j].parent;
        while let Some(a) = p {
            let Some(joint) = skeleton.joints.get(a) else {
                return false;
            };
            let rotates =
                joint.kind == JointKind::Revolute && dofs_of_joint(skeleton, a).next().is_some();
            if rotates {
                return false;
            }
            p = joint.parent;
        }
        true
    }
}
