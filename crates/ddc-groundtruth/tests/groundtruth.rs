//! The ground-truth files: manifest and mesh round trips, the per-capture reader, and typed
//! errors naming the file and the line or field.

use ddc_groundtruth::{
    read_manifest, read_mesh, write_manifest, write_mesh, CapsuleRecord, ClothRecord, DecodeError,
    GroundTruth, GroundTruthError, GroundTruthLight, GroundTruthManifest, GroundTruthMotion,
    MANIFEST_FILE,
};
use glam::Vec3;
use std::path::Path;

fn motion(name: &str, first: usize, frames: usize) -> GroundTruthMotion {
    GroundTruthMotion {
        name: name.into(),
        split: "train".into(),
        file: format!("groundTruth/{name}.gtmesh"),
        first_frame: first,
        frame_count: frames,
        garment_deviation_mean: 0.01,
        garment_deviation_p95: 0.02,
        stretch_residual_mean: 1e-3,
        stretch_residual_max: 2e-3,
        max_penetration: 0.0,
    }
}

fn manifest(vertices: usize) -> GroundTruthManifest {
    GroundTruthManifest {
        format: "ddc-groundtruth-1".into(),
        vertices,
        garment_vertices: vec![1],
        pinned_vertices: vec![0],
        cloth: ClothRecord {
            gravity: 9.81,
            drag: 0.6,
            stretch_compliance: 1e-8,
            bend_compliance: 2e-5,
            substeps: 10,
            iterations: 4,
            collision_margin: 0.01,
            friction: 0.05,
        },
        capsules: vec![CapsuleRecord {
            bone: 2,
            a: [0.0, 1.0, 0.0],
            b: [0.0, 0.5, 0.0],
            r: 0.1,
        }],
        motions: vec![motion("walk", 0, 2), motion("spin", 2, 1)],
        lighting: vec![GroundTruthLight {
            camera: 0,
            sh: vec![0.5; 27],
            white_balance: [1.0, 0.9, 1.1],
            key_dir: [0.0, 0.0, 1.0],
            specular: 0.1,
            shininess: 20.0,
        }],
    }
}

/// Frames `[F][2]` whose vertex `i` of frame `k` sits at (first + k, i, 0).
fn frames(first: usize, count: usize) -> Vec<Vec<Vec3>> {
    (0..count)
        .map(|k| {
            (0..2)
                .map(|i| Vec3::new((first + k) as f32, i as f32, 0.0))
                .collect()
        })
        .collect()
}

/// A capture folder with the ground truth of two motions.
fn capture(root: &Path) {
    let gt = root.join("groundTruth");
    std::fs::create_dir_all(&gt).unwrap();
    write_manifest(&gt.join(MANIFEST_FILE), &manifest(2)).unwrap();
    write_mesh(&gt.join("walk.gtmesh"), &frames(0, 2), 0).unwrap();
    write_mesh(&gt.join("spin.gtmesh"), &frames(2, 1), 2).unwrap();
}

#[test]
fn manifest_and_meshes_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(MANIFEST_FILE);
    write_manifest(&path, &manifest(2)).unwrap();
    assert_eq!(read_manifest(&path).unwrap(), manifest(2));
    let mesh = dir.path().join("walk.gtmesh");
    write_mesh(&mesh, &frames(4, 3), 4).unwrap();
    let m = read_mesh(&mesh).unwrap();
    assert_eq!((m.first_frame, m.vertices), (4, 2));
    assert_eq!(m.frames, frames(4, 3));
    assert_eq!(
        std::fs::read(&mesh).unwrap(),
        ddc_groundtruth::encode(&frames(4, 3), 4)
    );
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().collect();
    assert_eq!(names.len(), 2, "no temporary files: {names:?}");
}

#[test]
fn ground_truth_of_a_capture_by_motion_and_frame() {
    let dir = tempfile::tempdir().unwrap();
    capture(dir.path());
    let gt = GroundTruth::load(dir.path(), &["spin", "walk", "jump"])
        .unwrap()
        .unwrap();
    assert_eq!(gt.vertices, 2);
    assert_eq!(gt.motion_names().collect::<Vec<_>>(), ["spin", "walk"]);
    assert_eq!(gt.positions("walk", 1), Some(frames(1, 1)[0].as_slice()));
    assert_eq!(gt.positions("spin", 2), Some(frames(2, 1)[0].as_slice()));
    assert_eq!(gt.positions("spin", 3), None, "past the motion's frames");
    assert_eq!(gt.positions("walk", -1), None);
    assert_eq!(gt.positions("jump", 0), None, "not in the manifest");
    // Only the motions asked for are read.
    std::fs::write(dir.path().join("groundTruth/spin.gtmesh"), b"corrupt").unwrap();
    let walk = GroundTruth::load(dir.path(), &["walk"]).unwrap().unwrap();
    assert_eq!(walk.motion_names().collect::<Vec<_>>(), ["walk"]);
}

#[test]
fn a_capture_without_ground_truth_has_none() {
    let dir = tempfile::tempdir().unwrap();
    assert!(GroundTruth::load(dir.path(), &["walk"]).unwrap().is_none());
}

#[test]
fn bad_files_are_typed_errors_naming_file_and_line_or_field() {
    let dir = tempfile::tempdir().unwrap();
    capture(dir.path());
    let mpath = dir.path().join("groundTruth").join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&mpath).unwrap();
    // A missing field: the message names it, the line is known.
    std::fs::write(&mpath, text.replace("vertices = 2\n", "")).unwrap();
    match read_manifest(&mpath) {
        Err(GroundTruthError::Syntax { path, message, .. }) => {
            assert_eq!(path, mpath);
            assert!(message.contains("vertices"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    // Bad TOML on line 3.
    let lines: Vec<&str> = text.lines().collect();
    let broken = format!(
        "{}\n{}\ngarment_vertices = = 1\npinned = 2\n",
        lines[0], lines[1]
    );
    std::fs::write(&mpath, broken).unwrap();
    match read_manifest(&mpath) {
        Err(e @ GroundTruthError::Syntax { line: Some(3), .. }) => {
            assert!(e.to_string().contains("ground_truth.toml:3"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // Another format.
    std::fs::write(
        &mpath,
        text.replace("ddc-groundtruth-1", "ddc-groundtruth-7"),
    )
    .unwrap();
    assert!(matches!(
        read_manifest(&mpath),
        Err(GroundTruthError::Field { ref field, .. }) if field == "format"
    ));
    // A mesh whose vertex count is not the manifest's.
    std::fs::write(&mpath, text.replace("vertices = 2\n", "vertices = 3\n")).unwrap();
    match GroundTruth::load(dir.path(), &["walk"]) {
        Err(GroundTruthError::Vertices {
            path,
            expected: 3,
            got: 2,
        }) => assert!(path.ends_with("walk.gtmesh")),
        other => panic!("{other:?}"),
    }
    // A truncated mesh names the file and the header's counts.
    std::fs::write(&mpath, &text).unwrap();
    let mesh = dir.path().join("groundTruth/walk.gtmesh");
    let bytes = std::fs::read(&mesh).unwrap();
    std::fs::write(&mesh, &bytes[..bytes.len() - 4]).unwrap();
    match GroundTruth::load(dir.path(), &["walk"]) {
        Err(GroundTruthError::Mesh {
            path,
            source:
                DecodeError::Size {
                    frames: 2,
                    vertices: 2,
                    ..
                },
        }) => assert_eq!(path, mesh),
        other => panic!("{other:?}"),
    }
    // A missing mesh.
    std::fs::remove_file(&mesh).unwrap();
    assert!(matches!(
        GroundTruth::load(dir.path(), &["walk"]),
        Err(GroundTruthError::Io { .. })
    ));
}
