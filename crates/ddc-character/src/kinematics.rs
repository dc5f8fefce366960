//! Forward kinematics of the Skeletool skeleton model (paper Sec. 3.1, "Skeleton").
//!
//! Transforms are [`glam::Affine3A`] (a 3×3 linear part plus a translation, SIMD-aligned):
//! every joint transform is rigid, so the linear part is a rotation. Conventions:
//! - joint parameters θ `[J]` come from DOF values `[D]` through the skeleton's joint×DOF
//!   weights: θ_j = Σ_d w_jd · dof_d ([`ddc_core::Skeleton::joint_params`]);
//! - local transform L_j = T(offset_j · scale_j) · R(axis_j, θ_j) (revolute) or
//!   T(offset_j · scale_j) · T(axis_j · θ_j) (prismatic);
//! - global transform G_j = G_parent(j) · L_j (joints are listed parents first);
//! - bind transform of a skinning bone b: B_b = G_joint(b)(θ_rest)⁻¹, or the skin's own
//!   `inverse_bind[b]` when it has them (glTF);
//! - skinning transform S_b(θ) = G_joint(b)(θ) · B_b, so the rest pose skins to the template.

use crate::error::{check_len, CharacterError, Result};
use ddc_core::{Joint, JointKind, Skeleton, Skin};
use glam::{Affine3A, Mat4, Quat, Vec3};

/// Checks what forward kinematics relies on: parents before children, DOF→joint indices in
/// range, finite offsets/scales/weights and non-zero finite axes.
pub fn validate_skeleton(skeleton: &Skeleton) -> Result<()> {
    let nj = skeleton.joints.len();
    for (j, joint) in skeleton.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            if p >= j {
                return Err(CharacterError::Invalid {
                    what: "joint",
                    index: j,
                    message: format!("parent {p} is not listed before joint `{}`", joint.name),
                });
            }
        }
        let finite = joint.offset.is_finite() && joint.axis.is_finite() && joint.scale.is_finite();
        if !finite || joint.axis.length_squared() < 1e-20 {
            return Err(CharacterError::Invalid {
                what: "joint",
                index: j,
                message: format!("`{}` has a non-finite value or a zero axis", joint.name),
            });
        }
    }
    for (d, dof) in skeleton.dofs.iter().enumerate() {
        for &(j, w) in &dof.joints {
            if j >= nj {
                return Err(CharacterError::IndexOutOfRange {
                    what: "dof",
                    index: d,
                    value: j,
                    bound: nj,
                });
            }
            if !w.is_finite() {
                return Err(CharacterError::Invalid {
                    what: "dof",
                    index: d,
                    message: format!("`{}` has a non-finite weight", dof.name),
                });
            }
        }
    }
    Ok(())
}

/// Joint parameters θ `[J]` from DOF values `[≤ D]` into `theta` (no allocation).
/// Missing trailing DOF values count as zero; more values than DOFs is an error.
pub fn joint_params_into(skeleton: &Skeleton, dofs: &[f32], theta: &mut [f32]) -> Result<()> {
    check_len("joint parameter buffer", skeleton.joints.len(), theta.len())?;
    if dofs.len() > skeleton.dofs.len() {
        return Err(CharacterError::Length {
            what: "dof vector",
            expected: skeleton.dofs.len(),
            got: dofs.len(),
        });
    }
    theta.fill(0.0);
    for (dof, &v) in skeleton.dofs.iter().zip(dofs) {
        for &(j, w) in &dof.joints {
            let slot = theta.get_mut(j).ok_or(CharacterError::IndexOutOfRange {
                what: "dof joint",
                index: j,
                value: j,
                bound: skeleton.joints.len(),
            })?;
            *slot += w * v;
        }
    }
    Ok(())
}

/// Local transform L_j(θ) of one joint (see the module docs).
pub fn local_transform(joint: &Joint, theta: f32) -> Affine3A {
    let t = Affine3A::from_translation(joint.offset * joint.scale);
    let axis = joint.axis.normalize_or_zero();
    match joint.kind {
        JointKind::Revolute => t * Affine3A::from_quat(Quat::from_axis_angle(axis, theta)),
        JointKind::Prismatic => t * Affine3A::from_translation(axis * theta),
    }
}

/// Global joint transforms `out: [J]` from joint parameters `theta: [J]` (no allocation).
pub fn globals_from_params_into(
    skeleton: &Skeleton,
    theta: &[f32],
    out: &mut [Affine3A],
) -> Result<()> {
    let nj = skeleton.joints.len();
    check_len("joint parameters", nj, theta.len())?;
    check_len("global transform buffer", nj, out.len())?;
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let local = local_transform(joint, theta[j]);
        out[j] = match joint.parent {
            Some(p) if p < j => out[p] * local,
            Some(p) => {
                return Err(CharacterError::Invalid {
                    what: "joint",
                    index: j,
                    message: format!("parent {p} is not listed before it"),
                })
            }
            None => local,
        };
    }
    Ok(())
}

/// Global joint transforms `out: [J]` from DOF values `dofs: [≤ D]`, using `theta: [J]` as
/// scratch (no allocation; the real-time path).
pub fn global_transforms_into(
    skeleton: &Skeleton,
    dofs: &[f32],
    theta: &mut [f32],
    out: &mut [Affine3A],
) -> Result<()> {
    joint_params_into(skeleton, dofs, theta)?;
    globals_from_params_into(skeleton, theta, out)
}

/// Global joint transforms `[J]` for DOF values `dofs: [≤ D]`.
pub fn global_transforms(skeleton: &Skeleton, dofs: &[f32]) -> Result<Vec<Affine3A>> {
    let mut theta = vec![0.0; skeleton.joints.len()];
    let mut out = vec![Affine3A::IDENTITY; skeleton.joints.len()];
    global_transforms_into(skeleton, dofs, &mut theta, &mut out)?;
    Ok(out)
}

/// The joint each skin bone follows: `[B]`. Uses `skin.bone_joints` when the source gave them;
/// otherwise resolves Skeletool bone names: the **last** joint whose name equals the bone name
/// or whose name before an `_` does (bone `Spine4` → joint `Spine4_rx`).
pub fn resolve_bone_joints(skeleton: &Skeleton, skin: &Skin) -> Result<Vec<usize>> {
    let nj = skeleton.joints.len();
    if !skin.bone_joints.is_empty() {
        check_len("skin bone joints", skin.bones.len(), skin.bone_joints.len())?;
        for (b, &j) in skin.bone_joints.iter().enumerate() {
            if j >= nj {
                return Err(CharacterError::IndexOutOfRange {
                    what: "skin bone",
                    index: b,
                    value: j,
                    bound: nj,
                });
            }
        }
        return Ok(skin.bone_joints.clone());
    }
    let matches = |joint: &str, bone: &str| {
        joint == bone
            || joint.split_once('_').is_some_and(|(p, _)| p == bone)
            || joint.rsplit_once('_').is_some_and(|(p, _)| p == bone)
    };
    skin.bones
        .iter()
        .enumerate()
        .map(|(b, bone)| {
            skeleton
                .joints
                .iter()
                .rposition(|j| matches(&j.name, bone))
                .ok_or_else(|| CharacterError::Invalid {
                    what: "skin bone",
                    index: b,
                    message: format!("bone `{bone}` matches no joint"),
                })
        })
        .collect()
}

/// Bind transforms `[B]`: the skin's `inverse_bind` when non-empty, else the inverse of each
/// bone joint's global transform at the rest pose `rest_dofs: [≤ D]`.
pub fn bind_transforms(
    skeleton: &Skeleton,
    skin: &Skin,
    bone_joints: &[usize],
    rest_dofs: &[f32],
) -> Result<Vec<Affine3A>> {
    check_len("bone joints", skin.bones.len(), bone_joints.len())?;
    if !skin.inverse_bind.is_empty() {
        check_len(
            "inverse bind matrices",
            skin.bones.len(),
            skin.inverse_bind.len(),
        )?;
        return skin
            .inverse_bind
            .iter()
            .enumerate()
            .map(|(b, m)| affine_from_mat4(m, b))
            .collect();
    }
    let globals = global_transforms(skeleton, rest_dofs)?;
    bone_joints
        .iter()
        .enumerate()
        .map(|(b, &j)| {
            globals
                .get(j)
                .map(|g| g.inverse())
                .ok_or(CharacterError::IndexOutOfRange {
                    what: "skin bone",
                    index: b,
                    value: j,
                    bound: globals.len(),
                })
        })
        .collect()
}

/// An affine `Mat4` (bottom row 0 0 0 1, finite) as [`Affine3A`].
fn affine_from_mat4(m: &Mat4, index: usize) -> Result<Affine3A> {
    let row = m.row(3);
    let affine = row.abs_diff_eq(glam::Vec4::W, 1e-5) && m.is_finite();
    if !affine {
        return Err(CharacterError::Invalid {
            what: "inverse bind matrix",
            index,
            message: "not a finite affine matrix".into(),
        });
    }
    Ok(Affine3A::from_mat4(*m))
}

/// Per-bone skinning transforms `out: [B]`: S_b = G_joint(b) · B_b (no allocation).
pub fn skinning_transforms_into(
    globals: &[Affine3A],
    bone_joints: &[usize],
    binds: &[Affine3A],
    out: &mut [Affine3A],
) -> Result<()> {
    check_len("bind transforms", bone_joints.len(), binds.len())?;
    check_len("skinning transform buffer", bone_joints.len(), out.len())?;
    for (b, (&j, bind)) in bone_joints.iter().zip(binds).enumerate() {
        let g = globals.get(j).ok_or(CharacterError::IndexOutOfRange {
            what: "skin bone",
            index: b,
            value: j,
            bound: globals.len(),
        })?;
        out[b] = *g * *bind;
    }
    Ok(())
}

/// World positions of the joints (the translation of each global transform): `[J]`.
pub fn joint_positions(globals: &[Affine3A]) -> Vec<Vec3> {
    globals.iter().map(|g| Vec3::from(g.translation)).collect()
}
