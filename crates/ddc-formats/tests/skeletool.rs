//! Round trips and unit conversions of the Skeletool formats, on files the tests write.

use ddc_core::glam::{Mat3, Mat4, Vec2, Vec3};
use ddc_core::{Camera, JointKind, Mesh, Motion, Skeleton, Skin};
use ddc_formats::skeletool::*;
use ddc_testkit::{assert_close, assert_slices_close, Tol};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn put(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A 107-DOF skeleton in the layout of the real templates: translation (weight 1000),
/// rotation y z x (Root_ry weight 3), a spine twist spread over five joints, 86 one-joint
/// DOFs, 14 scale DOFs on prismatic joints.
fn skeleton_107() -> String {
    let mut j = Vec::new();
    let mut d = Vec::new();
    let axes = [("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1")];
    let mut parent = "none".to_string();
    for (a, ax) in axes {
        j.push(format!("Root_t{a} prismatic {parent} 0 0 0 {ax} 1"));
        d.push(format!("root_t{a} 1\n  nolimits\n  Root_t{a} 1000"));
        parent = format!("Root_t{a}");
    }
    for (a, ax, w) in [
        ("y", "0 1 0", "3"),
        ("z", "0 0 1", "1"),
        ("x", "1 0 0", "1"),
    ] {
        j.push(format!("Root_r{a} revolute {parent} 0 0 0 {ax} 1"));
        d.push(format!(
            "root_r{a} 1\n  limits -3.1416 3.1416\n  Root_r{a} {w}"
        ));
        parent = format!("Root_r{a}");
    }
    for k in 0..5 {
        j.push(format!(
            "spine_{k}_ry revolute {parent} 0 {} -2.5 0 1 0 1",
            100 + k
        ));
        parent = format!("spine_{k}_ry");
    }
    d.push("spine_twist 5\n  limits -0.5 0.5\n  spine_0_ry 0\n  spine_1_ry .1\n  spine_2_ry .6\n  spine_3_ry .2\n  spine_4_ry .1".into());
    for k in 0..86 {
        let p = if k == 0 {
            parent.clone()
        } else {
            format!("g_{}_rx", k - 1)
        };
        j.push(format!("g_{k}_rx revolute {p} 1.5 -20 {k} 1 0 0 1"));
        d.push(format!("g_{k} 1\n  nolimits\n  g_{k}_rx 1"));
    }
    for k in 0..14 {
        j.push(format!("s_{k}_scale prismatic g_{k}_rx 0 0 0 0 1 0 1"));
        d.push(format!("scale_{k} 1\n  limits -10 10\n  s_{k}_scale 10"));
    }
    let mut s = format!("Skeletool Skeleton Definition V1.0\njoints: {}\n", j.len());
    for l in &j {
        let _ = writeln!(s, "{l}");
    }
    s.push_str("markers: 3\nm_head g_0_rx point 10 20 30 15 1 0 0.5\n");
    s.push_str("m_or g_1_rx oriented 1 2 3 2 0 0 0 12\nm_short Root_rx point 5 5 5\n");
    s.push_str("scaling joints: 1\nLeftArmScale 2\n  g_2_rx\n  g_3_rx\n");
    let _ = writeln!(s, "dofs: {}", d.len());
    for l in &d {
        let _ = writeln!(s, "{l}");
    }
    s.push_str("textureEntries: 1\n0 0.1 0.2 0.3\n");
    s
}

fn assert_skeletons_close(a: &Skeleton, b: &Skeleton) {
    assert_eq!(a.joints.len(), b.joints.len(), "joint count");
    for (i, (x, y)) in a.joints.iter().zip(&b.joints).enumerate() {
        assert_eq!(
            (&x.name, x.kind, x.parent),
            (&y.name, y.kind, y.parent),
            "joint {i}"
        );
        assert_slices_close(
            &format!("joint {i} offset"),
            &x.offset.to_array(),
            &y.offset.to_array(),
            Tol::new(1e-6, 1e-6),
        );
        assert_slices_close(
            &format!("joint {i} axis"),
            &x.axis.to_array(),
            &y.axis.to_array(),
            Tol::new(1e-6, 1e-6),
        );
        assert_close(
            &format!("joint {i} scale"),
            x.scale,
            y.scale,
            Tol::new(1e-6, 1e-6),
        );
    }
    assert_eq!(a.markers.len(), b.markers.len(), "marker count");
    for (i, (x, y)) in a.markers.iter().zip(&b.markers).enumerate() {
        assert_eq!(
            (&x.name, x.joint, x.orientation),
            (&y.name, y.joint, y.orientation),
            "marker {i}"
        );
        assert_slices_close(
            &format!("marker {i} offset"),
            &x.offset.to_array(),
            &y.offset.to_array(),
            Tol::new(1e-6, 1e-6),
        );
        assert_close(
            &format!("marker {i} size"),
            x.size,
            y.size,
            Tol::new(1e-6, 1e-6),
        );
        assert_slices_close(
            &format!("marker {i} color"),
            &x.color.to_array(),
            &y.color.to_array(),
            Tol::new(1e-6, 1e-6),
        );
    }
    assert_eq!(a.scaling_joints, b.scaling_joints);
    assert_eq!(a.dofs.len(), b.dofs.len(), "dof count");
    for (i, (x, y)) in a.dofs.iter().zip(&b.dofs).enumerate() {
        assert_eq!(
            (&x.name, x.limits, x.joints.len()),
            (&y.name, y.limits, y.joints.len()),
            "dof {i}"
        );
        for (k, (p, q)) in x.joints.iter().zip(&y.joints).enumerate() {
            assert_eq!(p.0, q.0, "dof {i} joint {k}");
            assert_close(
                &format!("dof {i} weight {k}"),
                p.1,
                q.1,
                Tol::new(1e-6, 1e-6),
            );
        }
    }
}

#[test]
fn skeleton_107_dofs_units_and_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let p = put(dir.path(), "a.skeleton", &skeleton_107());
    let sk = read_skeleton(&p).unwrap();
    assert_eq!((sk.joints.len(), sk.dofs.len()), (111, 107));
    // Prismatic weight 1000 (metres in the motion → mm in the file) becomes 1.0.
    assert_eq!(sk.dofs[0].joints, vec![(0, 1.0)]);
    assert_eq!(sk.dofs[3].joints, vec![(3, 3.0)], "Root_ry weight 3 kept");
    let twist: Vec<f32> = sk.dofs[6].joints.iter().map(|j| j.1).collect();
    assert_eq!(twist, vec![0.0, 0.1, 0.6, 0.2, 0.1]);
    assert_eq!(sk.dofs[6].limits, Some((-0.5, 0.5)));
    assert_eq!(
        sk.dofs[100].joints[0].1, 0.01,
        "scale DOF weight 10 mm → 0.01 m"
    );
    // Offsets mm → m.
    assert_slices_close(
        "spine_2 offset",
        &sk.joints[8].offset.to_array(),
        &Vec3::new(0.0, 0.102, -0.0025).to_array(),
        Tol::new(1e-7, 1e-7),
    );
    assert_eq!(sk.joints[8].kind, JointKind::Revolute);
    assert_eq!(sk.joints[8].parent, Some(7));
    let m = &sk.markers[0];
    assert_slices_close(
        "marker offset",
        &m.offset.to_array(),
        &Vec3::new(0.01, 0.02, 0.03).to_array(),
        Tol::new(1e-7, 1e-7),
    );
    assert_close("marker size", m.size, 0.015, Tol::new(1e-7, 1e-7));
    assert_eq!(m.color, Vec3::new(1.0, 0.0, 0.5));
    assert_eq!(
        sk.markers[1].orientation,
        Some([1.0, 0.0, 0.0, 0.0]),
        "quaternion normalised"
    );
    assert_eq!(sk.scaling_joints[0].joints, vec![13, 14]);
    // θ for a motion value of 1.5 m on root_tx is 1.5 m; spine twist 0.5 rad spreads.
    let mut values = vec![0.0; 107];
    values[0] = 1.5;
    values[6] = 0.5;
    let theta = sk.joint_params(&values);
    assert_close("Root_tx θ", theta[0], 1.5, Tol::new(1e-7, 1e-7));
    assert_close("spine_2 θ", theta[8], 0.3, Tol::new(1e-7, 1e-7));

    let q = dir.path().join("b.skeleton");
    write_skeleton(&q, &sk).unwrap();
    let back = read_skeleton(&q).unwrap();
    assert_skeletons_close(&sk, &back);
    assert!(
        std::fs::read_to_string(&q)
            .unwrap()
            .contains("Root_tx 1000\n"),
        "weights written back in mm"
    );
}

#[test]
fn skeleton_crlf_reads_like_lf() {
    let dir = tempfile::tempdir().unwrap();
    let lf = read_skeleton(&put(dir.path(), "lf.skeleton", &skeleton_107())).unwrap();
    let crlf = read_skeleton(&put(
        dir.path(),
        "crlf.skeleton",
        &skeleton_107().replace('\n', "\r\n"),
    ))
    .unwrap();
    assert_eq!(lf, crlf);
}

#[test]
fn prismatic_axis_length_moves_into_weight() {
    let dir = tempfile::tempdir().unwrap();
    let text = "Skeletool Skeleton Definition V1.0\njoints: 2\nt prismatic none 0 0 0 0 0 2 1\n\
                r revolute t 0 0 0 0 3 0 1\nmarkers: 0\nscaling joints: 0\ndofs: 2\n\
                dt 1\nnolimits\nt 1000\ndr 1\nnolimits\nr 0.5\n";
    let sk = read_skeleton(&put(dir.path(), "a.skeleton", text)).unwrap();
    assert_eq!(sk.joints[0].axis, Vec3::Z);
    assert_eq!(sk.joints[1].axis, Vec3::Y);
    assert_eq!(
        sk.dofs[0].joints,
        vec![(0, 2.0)],
        "|axis| 2 folded into the weight"
    );
    assert_eq!(
        sk.dofs[1].joints,
        vec![(1, 0.5)],
        "revolute axes are just normalised"
    );
}

#[test]
fn motion_round_trip_crlf_and_gaps() {
    let dir = tempfile::tempdir().unwrap();
    let text =
        "Skeletool Motion File V1.0\r\n0 0.5 -1.25 3\r\n1 0.1 0.2 0.3\r\n\r\n5 1e-3 0 -0\r\n";
    let m = read_motion(&put(dir.path(), "a.motion", text)).unwrap();
    assert_eq!(m.frame_ids, vec![0, 1, 5]);
    assert_eq!(m.frames[0], vec![0.5, -1.25, 3.0]);
    assert_eq!((m.fps, m.dof_count()), (SKELETOOL_FPS, 3));
    let q = dir.path().join("b.motion");
    write_motion(&q, &m).unwrap();
    assert_eq!(read_motion(&q).unwrap(), m);
}

#[test]
fn motion_windows_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let w = MotionWindows {
        fps: SKELETOOL_FPS,
        row_ids: vec![[0, 1, 2], [1, 2, 3], [2, 3, 4]],
        windows: (0..3)
            .map(|t| [0, 1, 2].map(|k| vec![t as f32, k as f32 * 0.25, -0.125]))
            .collect(),
    };
    let p = dir.path().join("n.motion");
    write_motion_windows(&p, &w).unwrap();
    let back = read_motion_windows(&p).unwrap();
    assert_eq!(back, w);
    assert_eq!(back.frame_ids(), vec![2, 3, 4]);
    assert_eq!((back.window_count(), back.dof_count()), (3, 3));
    // Rows labelled all with t are fine too.
    let text = "Skeletool Motion File V1.0\n7 1 2\n7 3 4\n7 5 6\n";
    let same = read_motion_windows(&put(dir.path(), "s.motion", text)).unwrap();
    assert_eq!(
        same.windows[0],
        [vec![1.0, 2.0], vec![3.0, 4.0], vec![5.0, 6.0]]
    );
}

#[test]
fn skin_round_trip_and_bone_rule() {
    let dir = tempfile::tempdir().unwrap();
    let text = "Skeletool character skinning file V1.0\r\nbones:\r\nSpine4 Head Spine40\r\nvertex weights:\r\n\
                0 0 1\r\n1 1 0.25 0 0.75\r\n2 2 0.5 1 0.5\r\n";
    let skin = read_skin(&put(dir.path(), "a.skin", text)).unwrap();
    assert_eq!(skin.bones, vec!["Spine4", "Head", "Spine40"]);
    assert_eq!(
        skin.influences[1],
        vec![(1, 0.25), (0, 0.75)],
        "file order kept (sign reference first)"
    );
    let q = dir.path().join("b.skin");
    write_skin(&q, &skin).unwrap();
    assert_eq!(read_skin(&q).unwrap(), skin);

    let sk_text = "Skeletool Skeleton Definition V1.0\njoints: 5\n\
                   Spine4_rz revolute none 0 0 0 0 0 1 1\nSpine4_rx revolute Spine4_rz 0 0 0 1 0 0 1\n\
                   Spine40_rx revolute Spine4_rx 0 0 0 1 0 0 1\nHead revolute Spine40_rx 0 0 0 1 0 0 1\n\
                   Spine4x_ry revolute Head 0 0 0 0 1 0 1\nmarkers: 0\nscaling joints: 0\ndofs: 0\n";
    let sk = read_skeleton(&put(dir.path(), "a.skeleton", sk_text)).unwrap();
    // Spine4 → the last `Spine4_*` (not Spine40_rx nor Spine4x_ry); Head has no `_`.
    assert_eq!(resolve_bones(&skin, &sk).unwrap(), vec![1, 3, 2]);
    let bad = Skin {
        bones: vec!["Neck".into()],
        ..Skin::default()
    };
    assert_eq!(
        resolve_bones(&bad, &sk).unwrap_err().kind,
        ddc_core::ErrorKind::UnknownName
    );
}

const CALIB: &str = "Skeletool Camera Calibration File V1.0\n\
name        0\n  sensor      14.1864 10.3776\n  size        1285 940\n  animated    0\n\
  intrinsic   766.3206 0 635.1871 0 0 765.7619 448.8466 0 0 0 1 0 0 0 0 1 \n\
  extrinsic   -0.453446 -0.3859819 -0.8033708 703.8229 0.6526945 -0.7576083 -0.004404724 150.761 -0.6069403 -0.5263531 0.5954627 4868.044 0 0 0 1 \n\
  radial      0\nname 1\n  size 640 480\n  intrinsic 500 0 320 0 0 500 240 0 0 0 1 0 0 0 0 1\n\
  extrinsic 1 0 0 0 0 1 0 0 0 0 1 3000 0 0 0 1\n";

#[test]
fn calibration_units_and_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let cams = read_calibration(&put(dir.path(), "a.calibration", CALIB)).unwrap();
    assert_eq!(cams.len(), 2);
    let c = &cams[0];
    assert_eq!(
        (c.name.as_str(), c.width, c.height, c.sensor),
        ("0", 1285, 940, [14.1864, 10.3776])
    );
    assert_eq!(
        c.focal_center(),
        (766.3206, 765.7619, 635.1871, 448.8466, 0.0)
    );
    // Row-major extrinsic: row 0 is (R00 R01 R02 tx); translation mm → m.
    assert_close("R00", c.extrinsic.x_axis.x, -0.453446, Tol::new(1e-7, 1e-7));
    assert_close(
        "R01",
        c.extrinsic.y_axis.x,
        -0.3859819,
        Tol::new(1e-7, 1e-7),
    );
    assert_close("R10", c.extrinsic.x_axis.y, 0.6526945, Tol::new(1e-7, 1e-7));
    assert_slices_close(
        "t",
        &c.extrinsic.w_axis.truncate().to_array(),
        &Vec3::new(0.7038229, 0.150761, 4.868044).to_array(),
        Tol::new(1e-6, 1e-6),
    );
    // Camera 1 sits 3 m behind the origin along -z; the origin projects to the principal point.
    let p = cams[1].project(Vec3::ZERO);
    assert_slices_close(
        "projection",
        &p.to_array(),
        &Vec3::new(320.0, 240.0, 3.0).to_array(),
        Tol::new(1e-6, 1e-6),
    );
    assert_slices_close(
        "centre",
        &cams[1].center().to_array(),
        &Vec3::new(0.0, 0.0, -3.0).to_array(),
        Tol::new(1e-6, 1e-6),
    );
    let q = dir.path().join("b.calibration");
    write_calibration(&q, &cams).unwrap();
    let back = read_calibration(&q).unwrap();
    for (a, b) in cams.iter().zip(&back) {
        assert_eq!(
            (&a.name, a.width, a.height, a.sensor, a.intrinsic),
            (&b.name, b.width, b.height, b.sensor, b.intrinsic)
        );
        for (k, (x, y)) in a
            .extrinsic
            .to_cols_array()
            .iter()
            .zip(b.extrinsic.to_cols_array())
            .enumerate()
        {
            assert_close(
                &format!("extrinsic element {k}"),
                *x,
                y,
                Tol::new(1e-6, 1e-6),
            );
        }
    }
    let crlf = read_calibration(&put(
        dir.path(),
        "c.calibration",
        &CALIB.replace('\n', "\r\n"),
    ))
    .unwrap();
    assert_eq!(crlf, cams);
}

#[test]
fn segmentation_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let labels: Vec<u8> = (0..50).map(|i| (i % 21) as u8).collect();
    let p = dir.path().join("segmentation.txt");
    write_segmentation(&p, &labels).unwrap();
    assert_eq!(read_segmentation(&p).unwrap(), labels);
    let crlf = put(dir.path(), "s.txt", "0\r\n20\r\n3\r\n");
    assert_eq!(read_segmentation(&crlf).unwrap(), vec![0, 20, 3]);
}

fn small_character(dir: &Path) -> CharacterFiles {
    let sk_text = "Skeletool Skeleton Definition V1.0\njoints: 3\n\
                   Root_tx prismatic none 0 0 0 1 0 0 1\nSpine_rx revolute Root_tx 0 500 0 1 0 0 1\n\
                   Head_ry revolute Spine_rx 0 300 0 0 1 0 1\nmarkers: 0\nscaling joints: 0\ndofs: 2\n\
                   tx 1\n nolimits\n Root_tx 1000\nry 1\n limits -1 1\n Head_ry 1\n";
    let skeleton = ddc_formats::skeletool::parse_skeleton(Path::new("mem"), sk_text).unwrap();
    let mesh = Mesh {
        positions: vec![
            Vec3::new(0.0, 0.5, 0.0),
            Vec3::new(0.1, 0.9, 0.0),
            Vec3::new(0.0, 0.9, 0.1),
            Vec3::new(0.25, 1.0, -0.125),
        ],
        faces: vec![[0, 1, 2], [0, 2, 3]],
        colors: vec![Vec3::new(1.0, 0.5, 0.25); 4],
        uvs: vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.5, 1.0),
        ],
        face_uvs: vec![[0, 1, 2], [2, 1, 0]],
        texture_path: Some(dir.join("tex.png")),
        ..Mesh::default()
    };
    let skin = Skin {
        bones: vec!["Spine".into(), "Head".into()],
        influences: vec![
            vec![(0, 1.0)],
            vec![(1, 0.5), (0, 0.5)],
            vec![(1, 1.0)],
            vec![(1, 1.0)],
        ],
        ..Skin::default()
    };
    let pose = Motion {
        fps: SKELETOOL_FPS,
        frame_ids: vec![0],
        frames: vec![vec![0.25, -0.5]],
        dof_names: vec![],
    };
    CharacterFiles {
        skeleton,
        mesh,
        skin,
        pose: Some(pose),
        segmentation: Some(vec![0, 2, 13, 20]),
        ..Default::default()
    }
}

#[test]
fn character_round_trip_in_millimetres() {
    let dir = tempfile::tempdir().unwrap();
    let c = small_character(dir.path());
    write_character(dir.path(), "actor", &c).unwrap();
    for f in [
        "actor.character",
        "actor.skeleton",
        "actor.obj",
        "actor.obj.mtl",
        "actor.skin",
        "actor.motion",
        "segmentation.txt",
    ] {
        assert!(dir.path().join(f).is_file(), "{f} written");
    }
    let obj = std::fs::read_to_string(dir.path().join("actor.obj")).unwrap();
    assert!(
        obj.contains("v 250 1000 -125 "),
        "OBJ in millimetres:\n{obj}"
    );
    let back = read_character(&dir.path().join("actor.character")).unwrap();
    assert_skeletons_close(&back.skeleton, &c.skeleton);
    for (i, (a, b)) in back
        .mesh
        .positions
        .iter()
        .zip(&c.mesh.positions)
        .enumerate()
    {
        assert_slices_close(
            &format!("vertex {i}"),
            &a.to_array(),
            &b.to_array(),
            Tol::new(1e-6, 1e-6),
        );
    }
    assert_eq!(
        (&back.mesh.faces, &back.mesh.colors),
        (&c.mesh.faces, &c.mesh.colors)
    );
    assert_eq!(
        (&back.mesh.uvs, &back.mesh.face_uvs),
        (&c.mesh.uvs, &c.mesh.face_uvs)
    );
    assert_eq!(back.mesh.texture_path, c.mesh.texture_path);
    assert_eq!(back.skin.influences, c.skin.influences);
    assert_eq!(back.skin.bone_joints, vec![1, 2], "bones resolved on read");
    assert_eq!(back.pose, c.pose);
    assert_eq!(back.segmentation, c.segmentation);
    assert_eq!(back.paths.pose, Some(dir.path().join("actor.motion")));
}

#[test]
fn character_with_crlf_subfolders_and_no_pose() {
    let dir = tempfile::tempdir().unwrap();
    let c = small_character(dir.path());
    let sub = dir.path().join("parts");
    write_character(
        &sub,
        "x",
        &CharacterFiles {
            pose: None,
            segmentation: None,
            ..c.clone()
        },
    )
    .unwrap();
    let text = "skeletool character file v0.3\r\nskeleton\r\n  parts/x.skeleton\r\nmesh\r\n  parts\\x.obj\r\n\
                skin\r\n  ./parts/x.skin\r\n";
    let back = read_character(&put(dir.path(), "y.character", text)).unwrap();
    assert_eq!((back.pose, back.segmentation), (None, None));
    assert_eq!(back.paths.version, "skeletool character file v0.3");
    assert_eq!(back.mesh.faces, c.mesh.faces);
}

#[test]
fn writers_reject_inconsistent_data() {
    let dir = tempfile::tempdir().unwrap();
    let kind = ddc_core::ErrorKind::InvalidValue;
    let m = Motion {
        frames: vec![vec![1.0], vec![1.0, 2.0]],
        ..Motion::default()
    };
    assert_eq!(
        write_motion(&dir.path().join("m"), &m).unwrap_err().kind,
        kind
    );
    let s = Skin {
        bones: vec!["a".into()],
        influences: vec![vec![(3, 1.0)]],
        ..Skin::default()
    };
    assert_eq!(
        write_skin(&dir.path().join("s"), &s).unwrap_err().kind,
        kind
    );
    assert_eq!(
        write_segmentation(&dir.path().join("g"), &[21])
            .unwrap_err()
            .kind,
        kind
    );
    let mut sk = small_character(dir.path()).skeleton;
    sk.joints[0].parent = Some(2);
    assert_eq!(
        write_skeleton(&dir.path().join("k"), &sk).unwrap_err().kind,
        kind
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing half-written"
    );
    let cam = Camera {
        name: "c".into(),
        sensor: [1.0, 1.0],
        width: 2,
        height: 2,
        intrinsic: Mat3::IDENTITY,
        extrinsic: Mat4::IDENTITY,
    };
    write_calibration(&dir.path().join("c.calibration"), &[cam]).unwrap();
}
