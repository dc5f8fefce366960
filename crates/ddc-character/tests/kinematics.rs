//! Forward kinematics against hand-computed values.

mod common;

use common::{dof, joint};
use ddc_character::kinematics::{
    bind_transforms, global_transforms, joint_params_into, resolve_bone_joints,
    skinning_transforms_into, validate_skeleton,
};
use ddc_core::{JointKind, Skeleton, Skin};
use ddc_testkit::{assert_vec3_close, Tol};
use glam::{Affine3A, Vec3};
use std::f32::consts::FRAC_PI_2;

/// Root at (0,1,0) about z, child 1 m along x about z, grandchild 1 m (scale 2) about y.
fn chain() -> Skeleton {
    let mut j2 = joint("c_ry", JointKind::Revolute, Some(1), Vec3::X, Vec3::Y);
    j2.scale = 2.0;
    Skeleton {
        joints: vec![
            joint("a_rz", JointKind::Revolute, None, Vec3::Y, Vec3::Z),
            joint("b_rz", JointKind::Revolute, Some(0), Vec3::X, Vec3::Z * 3.0),
            j2,
        ],
        dofs: vec![
            dof("a", &[(0, 1.0)]),
            dof("b", &[(1, 1.0)]),
            dof("c", &[(2, 1.0)]),
        ],
        ..Default::default()
    }
}

#[test]
fn fk_three_joint_chain_matches_hand_computation() {
    let s = chain();
    validate_skeleton(&s).unwrap();
    let g = global_transforms(&s, &[FRAC_PI_2, FRAC_PI_2, FRAC_PI_2]).unwrap();
    // G0 = T(0,1,0) Rz(90°); G1 at (0,1,0) + Rz90·(1,0,0) = (0,2,0), rotated 180° about z
    // (the non-unit axis (0,0,3) is normalised); G2 at (0,2,0) + Rz180·(2,0,0) = (-2,2,0).
    assert_vec3_close(
        "joint 0",
        g[0].transform_point3(Vec3::ZERO),
        Vec3::Y,
        Tol::abs(1e-5),
    );
    assert_vec3_close(
        "joint 1",
        g[1].transform_point3(Vec3::ZERO),
        Vec3::new(0.0, 2.0, 0.0),
        Tol::abs(1e-5),
    );
    assert_vec3_close(
        "joint 2",
        g[2].transform_point3(Vec3::ZERO),
        Vec3::new(-2.0, 2.0, 0.0),
        Tol::abs(1e-5),
    );
    // A point 1 m along x of joint 2: Ry90·x = -z, then Rz180 keeps -z.
    assert_vec3_close(
        "joint 2 point",
        g[2].transform_point3(Vec3::X),
        Vec3::new(-2.0, 2.0, -1.0),
        Tol::abs(1e-5),
    );
    let rest = global_transforms(&s, &[]).unwrap();
    assert_vec3_close(
        "rest joint 2",
        rest[2].transform_point3(Vec3::ZERO),
        Vec3::new(3.0, 1.0, 0.0),
        Tol::abs(1e-5),
    );
}

#[test]
fn prismatic_joint_and_dof_weights() {
    // A prismatic root along x driven in millimetres (weight 0.001), and one DOF spread over
    // two revolute joints with weights 0.5 and 0.25.
    let s = Skeleton {
        joints: vec![
            joint(
                "root_tx",
                JointKind::Prismatic,
                None,
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::X,
            ),
            joint("j1_rz", JointKind::Revolute, Some(0), Vec3::ZERO, Vec3::Z),
            joint("j2_rz", JointKind::Revolute, Some(1), Vec3::X, Vec3::Z),
        ],
        dofs: vec![
            dof("tx", &[(0, 0.001)]),
            dof("bend", &[(1, 0.5), (2, 0.25)]),
        ],
        ..Default::default()
    };
    let mut theta = [0.0; 3];
    joint_params_into(&s, &[500.0, 2.0 * FRAC_PI_2], &mut theta).unwrap();
    assert!((theta[0] - 0.5).abs() < 1e-6, "theta 0 = {}", theta[0]);
    assert!(
        (theta[1] - FRAC_PI_2 * 1.0).abs() < 1e-6,
        "theta 1 = {}",
        theta[1]
    );
    assert!(
        (theta[2] - FRAC_PI_2 * 0.5).abs() < 1e-6,
        "theta 2 = {}",
        theta[2]
    );
    let g = global_transforms(&s, &[500.0, 2.0 * FRAC_PI_2]).unwrap();
    // Root translated to (0.5, 0, 1); j1 rotates 90° about z; j2 sits 1 m along j1's x = +y.
    assert_vec3_close(
        "prismatic root",
        g[0].transform_point3(Vec3::ZERO),
        Vec3::new(0.5, 0.0, 1.0),
        Tol::abs(1e-5),
    );
    assert_vec3_close(
        "joint 2",
        g[2].transform_point3(Vec3::ZERO),
        Vec3::new(0.5, 1.0, 1.0),
        Tol::abs(1e-5),
    );
    // j2's total rotation is 135° about z: its x axis points to (-√½, √½, 0).
    let h = std::f32::consts::FRAC_1_SQRT_2;
    assert_vec3_close(
        "joint 2 x axis",
        g[2].transform_vector3(Vec3::X),
        Vec3::new(-h, h, 0.0),
        Tol::abs(1e-5),
    );
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let s = chain();
    assert!(global_transforms(&s, &[0.0; 4]).is_err(), "too many dofs");
    let mut bad = chain();
    bad.joints[1].parent = Some(2);
    assert!(validate_skeleton(&bad).is_err());
    assert!(global_transforms(&bad, &[]).is_err());
    let mut bad = chain();
    bad.dofs[0].joints[0].0 = 9;
    assert!(validate_skeleton(&bad).is_err());
    assert!(global_transforms(&bad, &[1.0]).is_err());
    let skin = Skin {
        bones: vec!["nope".into()],
        ..Default::default()
    };
    assert!(resolve_bone_joints(&s, &skin).is_err());
}

#[test]
fn bone_names_resolve_to_the_last_matching_joint_and_bind_inverts_rest() {
    let mut s = chain();
    s.joints[0].name = "b_tx".into();
    let skin = Skin {
        bones: vec!["b".into(), "c".into()],
        ..Default::default()
    };
    let bj = resolve_bone_joints(&s, &skin).unwrap();
    assert_eq!(bj, vec![1, 2]);
    let rest = [0.3, -0.2, 0.1];
    let binds = bind_transforms(&s, &skin, &bj, &rest).unwrap();
    let g = global_transforms(&s, &rest).unwrap();
    let mut sk = vec![Affine3A::IDENTITY; 2];
    skinning_transforms_into(&g, &bj, &binds, &mut sk).unwrap();
    for (b, t) in sk.iter().enumerate() {
        let p = Vec3::new(0.3, -1.0, 2.0);
        assert_vec3_close(
            &format!("bone {b} at rest"),
            t.transform_point3(p),
            p,
            Tol::abs(1e-5),
        );
    }
}
