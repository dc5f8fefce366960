//! BVH import: the real CMU walk, a hand-written clip whose FK is checked against directly
//! composed BVH matrices, and malformed files.

use ddc_core::{ErrorKind, JointKind, Location, Skeleton};
use ddc_formats::bvh::{parse_bvh, read_bvh, CENTIMETRES, CMU_CGSPEED_M_PER_UNIT};
use glam::{Mat4, Vec3};
use std::path::{Path, PathBuf};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// Minimal FK of the joint model (the crate cannot depend on ddc-character).
fn fk(s: &Skeleton, dofs: &[f32]) -> Vec<Mat4> {
    let theta = s.joint_params(dofs);
    let mut g: Vec<Mat4> = Vec::with_capacity(s.joints.len());
    for (j, joint) in s.joints.iter().enumerate() {
        let local = Mat4::from_translation(joint.offset * joint.scale)
            * match joint.kind {
                JointKind::Revolute => Mat4::from_axis_angle(joint.axis.normalize(), theta[j]),
                JointKind::Prismatic => Mat4::from_translation(joint.axis.normalize() * theta[j]),
            };
        g.push(joint.parent.map_or(Mat4::IDENTITY, |p| g[p]) * local);
    }
    g
}

fn pos(m: &Mat4) -> Vec3 {
    m.w_axis.truncate()
}

#[test]
fn cmu_walk_loads_with_plausible_proportions() {
    let clip = read_bvh(
        data("cmu_mocap_bvh/cmu_12_01_walk.bvh"),
        CMU_CGSPEED_M_PER_UNIT,
    )
    .unwrap();
    let m = &clip.motion;
    println!(
        "cmu_12_01_walk: {} BVH nodes, {} End Sites, {} model joints, {} DOFs, {} frames at {} fps",
        clip.node_names.len(),
        clip.end_sites.len(),
        clip.skeleton.joints.len(),
        clip.skeleton.dofs.len(),
        m.frame_count(),
        m.fps
    );
    assert_eq!(clip.node_names.len(), 31);
    assert_eq!(m.frame_count(), 524);
    assert_eq!(m.fps, 120.0, "fps");
    assert_eq!(clip.skeleton.dofs.len(), 6 + 30 * 3);
    assert_eq!(clip.end_sites.len(), 7);
    assert_eq!(clip.skeleton.joints.len(), 96 + 7);
    assert_eq!(clip.skeleton.joints[0].name, "Hips_Xposition");
    let hips = clip.joint_of_bvh_node[0];
    assert_eq!(clip.skeleton.joints[hips].name, "Hips_Xrotation");
    // First frame: Hips at 16.2134 units = 0.915 m, a plausible hip height.
    let g = fk(&clip.skeleton, &m.frames[0]);
    let hip_h = pos(&g[hips]).y;
    println!("first-frame hip height {hip_h:.3} m");
    assert!(
        (hip_h - 16.2134 * CMU_CGSPEED_M_PER_UNIT).abs() < 1e-4,
        "hip height {hip_h}"
    );
    let head_end = clip
        .end_sites
        .iter()
        .find(|(n, _)| clip.node_names[*n] == "Head")
        .unwrap()
        .1;
    let height = pos(&g[head_end]).y;
    println!("first-frame head-end height {height:.3} m");
    assert!((1.3..2.0).contains(&height), "head end at {height} m");
}

const HAND_WRITTEN: &str = "HIERARCHY\r\nROOT Hips\r\n{\r\n  OFFSET 1 2 3\r\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n  JOINT Chest\r\n  {\r\n    OFFSET 0 10 0\r\n    CHANNELS 3 Xrotation Yrotation Zrotation\r\n    JOINT Arm\r\n    {\r\n      OFFSET 5 2 -1\r\n      CHANNELS 3 Yrotation Zrotation Xrotation\r\n      End Site\r\n      {\r\n        OFFSET 0 -20 4\r\n      }\r\n    }\r\n  }\r\n}\r\nMOTION\r\nFrames: 2\r\nFrame Time: 0.04\r\n0 0 0 0 0 0 0 0 0 0 0 0\r\n10 -5 3 30 -45 60 15 25 -70 80 -35 120\r\n";

/// The BVH definition composed directly: T(offset)·T(positions)·R_c1·R_c2·R_c3 per node.
fn direct_globals(frame: &[f32]) -> [Mat4; 4] {
    let s = CENTIMETRES;
    let r = |axis: Vec3, deg: f32| Mat4::from_axis_angle(axis, deg.to_radians());
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    let hips = Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0) * s)
        * Mat4::from_translation(Vec3::new(frame[0], frame[1], frame[2]) * s)
        * r(z, frame[3])
        * r(x, frame[4])
        * r(y, frame[5]);
    let chest = hips
        * Mat4::from_translation(Vec3::new(0.0, 10.0, 0.0) * s)
        * r(x, frame[6])
        * r(y, frame[7])
        * r(z, frame[8]);
    let arm = chest
        * Mat4::from_translation(Vec3::new(5.0, 2.0, -1.0) * s)
        * r(y, frame[9])
        * r(z, frame[10])
        * r(x, frame[11]);
    let end = arm * Mat4::from_translation(Vec3::new(0.0, -20.0, 4.0) * s);
    [hips, chest, arm, end]
}

#[test]
fn hand_written_zxy_xyz_yzx_fk_matches_direct_composition() {
    let clip = parse_bvh(Path::new("hand.bvh"), HAND_WRITTEN, CENTIMETRES).unwrap();
    assert_eq!(clip.motion.fps, 25.0);
    let names: Vec<&str> = clip
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    println!("joints: {names:?}");
    assert_eq!(names[3], "Hips_Zrotation");
    assert_eq!(
        clip.skeleton.joints[clip.joint_of_bvh_node[1]].name,
        "Chest_Zrotation"
    );
    assert_eq!(
        clip.skeleton.joints[clip.end_sites[0].1].name,
        "ArmEnd_site"
    );
    let raw: Vec<Vec<f32>> = HAND_WRITTEN
        .lines()
        .skip(23)
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    for (f, raw_frame) in raw.iter().enumerate() {
        let g = fk(&clip.skeleton, &clip.motion.frames[f]);
        let want = direct_globals(raw_frame);
        let got = [
            g[clip.joint_of_bvh_node[0]],
            g[clip.joint_of_bvh_node[1]],
            g[clip.joint_of_bvh_node[2]],
            g[clip.end_sites[0].1],
        ];
        for (k, (a, b)) in got.iter().zip(&want).enumerate() {
            let err = (*a - *b)
                .to_cols_array()
                .iter()
                .fold(0.0f32, |m, v| m.max(v.abs()));
            assert!(
                err < 1e-5,
                "frame {f} node {k}: max matrix difference {err}\n{a}\n{b}"
            );
        }
    }
}

fn err_of(text: &str) -> ddc_core::InputError {
    parse_bvh(Path::new("bad.bvh"), text, CENTIMETRES).expect_err("malformed BVH accepted")
}

#[test]
fn malformed_bvh_gives_typed_errors() {
    let motion_at = HAND_WRITTEN.find("MOTION").unwrap();
    let e = err_of(&HAND_WRITTEN[..motion_at]);
    assert_eq!(e.kind, ErrorKind::Truncated, "missing MOTION: {e}");

    let e = err_of(&HAND_WRITTEN.replace(
        "10 -5 3 30 -45 60 15 25 -70 80 -35 120",
        "10 -5 3 30 -45 60 15 25 -70 80 -35",
    ));
    assert_eq!(e.kind, ErrorKind::CountMismatch, "short frame line: {e}");
    assert_eq!(e.location, Location::Line(25), "{e}");

    let e = err_of(&HAND_WRITTEN.replace(
        "Yrotation Zrotation Xrotation",
        "Yrotation Wrotation Xrotation",
    ));
    assert_eq!(e.kind, ErrorKind::UnknownName, "unknown channel: {e}");
    assert_eq!(e.location, Location::Line(13), "{e}");

    let e = err_of(&HAND_WRITTEN.replace("15 25 -70", "15 nan -70"));
    assert_eq!(e.kind, ErrorKind::NonFinite, "NaN: {e}");
    assert_eq!(e.location, Location::Line(25), "{e}");

    let e = err_of(&HAND_WRITTEN.replace("Frames: 2", "Frames: 3"));
    assert_eq!(e.kind, ErrorKind::Truncated, "truncated frames: {e}");

    let e = err_of(&HAND_WRITTEN.replace("CHANNELS 3 Xrotation", "CHANNELS 4 Xrotation"));
    assert_eq!(e.kind, ErrorKind::CountMismatch, "CHANNELS count: {e}");

    let e = err_of(&HAND_WRITTEN.replace("HIERARCHY", "HIERARCHIE"));
    assert_eq!(e.kind, ErrorKind::BadHeader, "header: {e}");

    let e = err_of(&HAND_WRITTEN.replace("Frame Time: 0.04", "Frame Time: 0"));
    assert_eq!(e.kind, ErrorKind::InvalidValue, "frame time: {e}");

    // An absurd declared frame count must not reserve memory for it.
    let e = err_of(&HAND_WRITTEN.replace("Frames: 2", "Frames: 99999999999999"));
    assert_eq!(e.kind, ErrorKind::Truncated, "huge frame count: {e}");

    let mut deep = String::from("HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n");
    for _ in 0..1500 {
        deep.push_str("JOINT J\n{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\n");
    }
    deep.push_str(&"}\n".repeat(1501));
    deep.push_str("MOTION\nFrames: 0\nFrame Time: 0.01\n");
    let e = err_of(&deep);
    assert_eq!(e.kind, ErrorKind::Syntax, "deep nesting: {e}");

    let e = read_bvh(data("cmu_mocap_bvh/no_such.bvh"), 1.0).unwrap_err();
    assert_eq!(e.kind, ErrorKind::MissingFile, "{e}");
}
