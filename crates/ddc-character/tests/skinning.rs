//! LBS and DQS: rest pose, rigid motion, one-hot equivalence, twist volume, antipodality.

mod common;

use common::{cylinder, signed_volume, twist_rig};
use ddc_character::kinematics::{
    bind_transforms, global_transforms, resolve_bone_joints, skinning_transforms_into,
};
use ddc_character::skinning::{skin_points, skin_transforms};
use ddc_character::{DualQuat, SkinWeights, Skinning, SkinningPose};
use ddc_core::{Skeleton, Skin};
use ddc_testkit::{assert_vec3s_close, Tol};
use glam::{Affine3A, Quat, Vec3};
use std::f32::consts::FRAC_PI_2;

fn pose_of(skeleton: &Skeleton, skin: &Skin, rest: &[f32], dofs: &[f32]) -> SkinningPose {
    let bj = resolve_bone_joints(skeleton, skin).unwrap();
    let binds = bind_transforms(skeleton, skin, &bj, rest).unwrap();
    let g = global_transforms(skeleton, dofs).unwrap();
    let mut s = vec![Affine3A::IDENTITY; bj.len()];
    skinning_transforms_into(&g, &bj, &binds, &mut s).unwrap();
    SkinningPose::new(&s)
}

#[test]
fn rest_pose_skins_to_the_template_exactly() {
    let mesh = cylinder(0.3, 2.0, 16, 9);
    let (skeleton, skin) = twist_rig(&mesh, 2.0);
    let rest = [0.4, -0.7];
    let w = SkinWeights::from_skin(&skin).unwrap();
    let pose = pose_of(&skeleton, &skin, &rest, &rest);
    for method in [Skinning::Dqs, Skinning::Lbs] {
        let out = skin_points(&w, &pose, method, &mesh.positions).unwrap();
        assert_vec3s_close(
            &format!("{method:?} rest pose"),
            &out,
            &mesh.positions,
            Tol::abs(1e-5),
        );
    }
}

#[test]
fn dqs_reproduces_a_single_bone_rigid_motion() {
    let r = Quat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 2.0);
    let t = Vec3::new(0.5, -2.0, 1.5);
    let m = Affine3A::from_rotation_translation(r, t);
    let pose = SkinningPose::new(&[m]);
    let pts: Vec<Vec3> = (0..50)
        .map(|i| Vec3::new(i as f32 * 0.1, 1.0 - i as f32 * 0.03, 0.2))
        .collect();
    let w = SkinWeights::from_influences(&vec![vec![(0, 1.0)]; pts.len()], 1).unwrap();
    let want: Vec<Vec3> = pts.iter().map(|p| m.transform_point3(*p)).collect();
    let got = skin_points(&w, &pose, Skinning::Dqs, &pts).unwrap();
    assert_vec3s_close("DQS single bone", &got, &want, Tol::abs(1e-5));
    let dq = DualQuat::from_affine(&m);
    assert!(
        dq.to_affine().abs_diff_eq(m, 1e-5),
        "dual quaternion round trip"
    );
}

#[test]
fn dqs_equals_lbs_for_one_hot_weights() {
    let mesh = cylinder(0.3, 2.0, 16, 9);
    let (skeleton, _) = twist_rig(&mesh, 2.0);
    let skin = Skin {
        bones: vec!["root".into(), "upper".into()],
        influences: mesh
            .positions
            .iter()
            .map(|p| vec![(u16::from(p.y > 1.0), 1.0)])
            .collect(),
        ..Default::default()
    };
    let w = SkinWeights::from_skin(&skin).unwrap();
    let pose = pose_of(&skeleton, &skin, &[0.0, 0.0], &[0.8, 2.5]);
    let dqs = skin_points(&w, &pose, Skinning::Dqs, &mesh.positions).unwrap();
    let lbs = skin_points(&w, &pose, Skinning::Lbs, &mesh.positions).unwrap();
    assert_vec3s_close("one-hot DQS vs LBS", &dqs, &lbs, Tol::abs(1e-5));
}

#[test]
fn twist_keeps_volume_with_dqs_and_loses_it_with_lbs() {
    let mesh = cylinder(0.5, 2.0, 48, 41);
    let (skeleton, skin) = twist_rig(&mesh, 2.0);
    let w = SkinWeights::from_skin(&skin).unwrap();
    let pose = pose_of(&skeleton, &skin, &[0.0, 0.0], &[0.0, FRAC_PI_2]);
    let v0 = signed_volume(&mesh.faces, &mesh.positions);
    let dqs = skin_points(&w, &pose, Skinning::Dqs, &mesh.positions).unwrap();
    let lbs = skin_points(&w, &pose, Skinning::Lbs, &mesh.positions).unwrap();
    let (vd, vl) = (
        signed_volume(&mesh.faces, &dqs) / v0,
        signed_volume(&mesh.faces, &lbs) / v0,
    );
    println!("90° twist: rest volume {v0:.5} m³, DQS keeps {vd:.4}, LBS keeps {vl:.4}");
    assert!(
        v0 > 0.0,
        "rest volume {v0} should be positive (outward faces)"
    );
    assert!(vd >= 0.9, "DQS keeps {vd} of the volume (< 0.9)");
    assert!(
        vl < vd - 0.02,
        "LBS keeps {vl}, not clearly less than DQS {vd}"
    );
}

#[test]
fn antipodal_bone_quaternion_gives_the_same_result() {
    let mesh = cylinder(0.3, 2.0, 16, 9);
    let (skeleton, skin) = twist_rig(&mesh, 2.0);
    let w = SkinWeights::from_skin(&skin).unwrap();
    let pose = pose_of(&skeleton, &skin, &[0.0, 0.0], &[0.6, 1.9]);
    let mut flipped = pose.clone();
    flipped.dual_quats[1] = -flipped.dual_quats[1];
    let a = skin_points(&w, &pose, Skinning::Dqs, &mesh.positions).unwrap();
    let b = skin_points(&w, &flipped, Skinning::Dqs, &mesh.positions).unwrap();
    assert_vec3s_close("flipped bone 1", &a, &b, Tol::abs(1e-5));
    // Flipping the reference bone (the first influence) too must not matter either.
    flipped.dual_quats[0] = -flipped.dual_quats[0];
    let c = skin_points(&w, &flipped, Skinning::Dqs, &mesh.positions).unwrap();
    assert_vec3s_close("flipped both bones", &a, &c, Tol::abs(1e-5));
}

#[test]
fn point_transforms_pose_the_points_and_are_rotations_for_dqs() {
    let mesh = cylinder(0.3, 2.0, 16, 9);
    let (skeleton, skin) = twist_rig(&mesh, 2.0);
    let w = SkinWeights::from_skin(&skin).unwrap();
    let pose = pose_of(&skeleton, &skin, &[0.0, 0.0], &[0.6, 1.2]);
    let xf = skin_transforms(&w, &pose, Skinning::Dqs).unwrap();
    let pts = skin_points(&w, &pose, Skinning::Dqs, &mesh.positions).unwrap();
    let via: Vec<Vec3> = xf
        .iter()
        .zip(&mesh.positions)
        .map(|(t, p)| t.transform_point3(*p))
        .collect();
    assert_vec3s_close("R_sk·p + t_sk", &via, &pts, Tol::abs(1e-5));
    for (i, t) in xf.iter().enumerate() {
        let det = t.matrix3.determinant();
        assert!((det - 1.0).abs() < 1e-4, "point {i}: det R_sk = {det}");
    }
}

#[test]
fn bad_weights_are_errors() {
    assert!(SkinWeights::from_influences(&[vec![(3, 1.0)]], 2).is_err());
    assert!(SkinWeights::from_influences(&[vec![(0, f32::NAN)]], 2).is_err());
    assert!(SkinWeights::from_influences(&[vec![]], 2).is_err());
    let w = SkinWeights::from_influences(&[vec![(0, 2.0), (1, 2.0)]], 2).unwrap();
    assert_eq!(w.influences(0).1, &[0.5, 0.5]);
    let pose = SkinningPose::identity(3);
    assert!(skin_points(&w, &pose, Skinning::Dqs, &[Vec3::ZERO]).is_err());
}

#[test]
fn hand_edited_weights_are_rejected_not_indexed() {
    let mut w = SkinWeights::from_influences(&[vec![(0, 1.0)], vec![(1, 1.0)]], 2).unwrap();
    let pose = SkinningPose::identity(2);
    w.bones[1] = 7;
    assert!(skin_points(&w, &pose, Skinning::Lbs, &[Vec3::ZERO; 2]).is_err());
    w.bones[1] = 1;
    w.offsets[1] = 5;
    assert!(skin_points(&w, &pose, Skinning::Dqs, &[Vec3::ZERO; 2]).is_err());
}

#[test]
fn dual_quaternion_algebra() {
    let a =
        Affine3A::from_rotation_translation(Quat::from_rotation_y(0.7), Vec3::new(1.0, 0.0, -2.0));
    let b =
        Affine3A::from_rotation_translation(Quat::from_rotation_x(-1.2), Vec3::new(0.0, 3.0, 0.5));
    let (qa, qb) = (DualQuat::from_affine(&a), DualQuat::from_affine(&b));
    let p = Vec3::new(0.3, -0.4, 2.0);
    let ab = qa.compose(&qb);
    let want = (a * b).transform_point3(p);
    assert!(
        ab.transform_point(p).distance(want) < 1e-5,
        "compose: {:?} vs {want:?}",
        ab.transform_point(p)
    );
    assert!(
        qa.transform_vector(Vec3::X)
            .distance(a.transform_vector3(Vec3::X))
            < 1e-6
    );
    assert!(DualQuat::from_mat4(&qa.to_mat4())
        .to_affine()
        .abs_diff_eq(a, 1e-5));
    // Blending a transform with itself (any weights, either sign) returns it.
    let blended = DualQuat::blend([(qa, 0.3), (-qa, 0.7)]);
    assert!(
        blended.to_affine().abs_diff_eq(a, 1e-5),
        "self blend {blended:?}"
    );
    // Normalising a scaled dual quaternion restores the unit one.
    let n = (qa * 3.0).normalize();
    assert!(n.to_affine().abs_diff_eq(a, 1e-5));
    assert!(
        n.real.dot(n.dual).abs() < 1e-6,
        "real·dual = {}",
        n.real.dot(n.dual)
    );
    assert_eq!(DualQuat::blend([]), DualQuat::IDENTITY);
}
