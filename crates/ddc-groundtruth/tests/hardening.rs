//! Malformed ground-truth files: each case asserts the error variant and the file and field
//! it names, and that the folder is unchanged; then both readers are fuzzed (the mutator and
//! checks of `ddc-formats/tests/support/fuzz.rs`).

#[path = "../../ddc-formats/tests/support/fuzz.rs"]
mod fuzz;

use ddc_groundtruth::{
    encode, read_manifest, read_mesh, write_manifest, write_mesh, CapsuleRecord, ClothRecord,
    DecodeError, GroundTruth, GroundTruthError, GroundTruthLight, GroundTruthManifest,
    GroundTruthMotion, MANIFEST_FILE,
};
use glam::Vec3;
use std::path::{Path, PathBuf};

fn manifest() -> GroundTruthManifest {
    let motion = |name: &str, first: usize, frames: usize| GroundTruthMotion {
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
    };
    let light = |camera: usize| GroundTruthLight {
        camera,
        sh: vec![0.5; 27],
        white_balance: [1.0, 0.9, 1.1],
        key_dir: [0.0, 0.0, 1.0],
        specular: 0.1,
        shininess: 20.0,
    };
    GroundTruthManifest {
        format: "ddc-groundtruth-1".into(),
        vertices: 2,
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
        lighting: vec![light(0), light(1)],
    }
}

fn frames(first: usize, count: usize) -> Vec<Vec<Vec3>> {
    (0..count)
        .map(|k| {
            (0..2)
                .map(|i| Vec3::new((first + k) as f32, i as f32, 0.0))
                .collect()
        })
        .collect()
}

fn snapshot(dir: &Path) -> Vec<(PathBuf, u64)> {
    let mut v: Vec<(PathBuf, u64)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| (e.path(), e.metadata().map(|m| m.len()).unwrap_or(0)))
        .collect();
    v.sort();
    v
}

/// `manifest()` changed by `edit`, written and read back: the error must name `field`.
#[track_caller]
fn field_case(edit: impl FnOnce(&mut GroundTruthManifest), field: &str) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(MANIFEST_FILE);
    let mut m = manifest();
    edit(&mut m);
    // Written as text: the writer does not validate (the studio only writes valid ones).
    std::fs::write(&p, toml::to_string(&m).unwrap()).unwrap();
    let before = snapshot(dir.path());
    match read_manifest(&p) {
        Err(GroundTruthError::Field {
            path,
            field: f,
            message,
        }) => {
            println!("{}: field `{f}`: {message}", path.display());
            assert_eq!((path, f.as_str()), (p.clone(), field), "{message}");
        }
        other => panic!("want a field error naming `{field}`, got {other:?}"),
    }
    assert_eq!(snapshot(dir.path()), before);
}

#[test]
fn manifest_without_vertices() {
    field_case(|m| m.vertices = 0, "vertices");
}

#[test]
fn manifest_garment_or_pinned_vertex_out_of_range() {
    field_case(|m| m.garment_vertices = vec![1, 2], "garment_vertices[1]");
    field_case(|m| m.pinned_vertices = vec![u32::MAX], "pinned_vertices[0]");
}

#[test]
fn manifest_lighting_rows() {
    field_case(
        |m| m.lighting[0].sh.pop().map(drop).unwrap_or(()),
        "lighting[0].sh",
    );
    field_case(|m| m.lighting[1].camera = 0, "lighting[1].camera");
    field_case(|m| m.lighting[1].specular = f32::NAN, "lighting[1]");
}

#[test]
fn manifest_motion_split_and_frames() {
    field_case(
        |m| m.motions[1].split = "validation".into(),
        "motions[1].split",
    );
    field_case(|m| m.motions[0].file = String::new(), "motions[0].file");
}

#[test]
fn manifest_cloth_and_capsules_finite() {
    field_case(|m| m.cloth.drag = f32::INFINITY, "cloth");
    field_case(|m| m.capsules[0].r = f32::NAN, "capsules[0]");
}

/// A capture whose ground truth holds the two motions of `manifest()`.
fn capture(root: &Path) {
    let gt = root.join("groundTruth");
    std::fs::create_dir_all(&gt).unwrap();
    write_manifest(&gt.join(MANIFEST_FILE), &manifest()).unwrap();
    write_mesh(&gt.join("walk.gtmesh"), &frames(0, 2), 0).unwrap();
    write_mesh(&gt.join("spin.gtmesh"), &frames(2, 1), 2).unwrap();
}

#[test]
fn mesh_frames_not_the_manifests() {
    let dir = tempfile::tempdir().unwrap();
    capture(dir.path());
    let mesh = dir.path().join("groundTruth/walk.gtmesh");
    write_mesh(&mesh, &frames(5, 2), 5).unwrap();
    match GroundTruth::load(dir.path(), &["walk"]) {
        Err(GroundTruthError::Frames {
            path,
            expected_first: 0,
            expected_count: 2,
            got_first: 5,
            got_count: 2,
        }) => assert_eq!(path, mesh),
        other => panic!("{other:?}"),
    }
    write_mesh(&mesh, &frames(0, 3), 0).unwrap();
    assert!(matches!(
        GroundTruth::load(dir.path(), &["walk"]),
        Err(GroundTruthError::Frames { got_count: 3, .. })
    ));
}

/// Before the fix `read_mesh` and `read_manifest` read a `/dev/zero` until memory ran out.
#[test]
fn regression_ground_truth_files_that_are_devices() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("walk.gtmesh");
    std::os::unix::fs::symlink("/dev/zero", &mesh).unwrap();
    let t = std::time::Instant::now();
    match read_mesh(&mesh) {
        Err(GroundTruthError::Io { path, message }) => {
            assert_eq!(path, mesh);
            assert!(message.contains("not a regular file"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    let m = dir.path().join(MANIFEST_FILE);
    std::os::unix::fs::symlink("/dev/zero", &m).unwrap();
    assert!(matches!(read_manifest(&m), Err(GroundTruthError::Io { path, .. }) if path == m));
    assert!(t.elapsed().as_secs_f64() < 1.0, "took {:?}", t.elapsed());
}

/// `GroundTruth::load` checked the manifest with `is_file`: a device there was taken for "no
/// ground truth" and the evaluation silently left the geometry errors out.
#[test]
fn regression_ground_truth_manifest_device_is_not_taken_for_absent() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("groundTruth")).unwrap();
    let m = dir.path().join("groundTruth").join(MANIFEST_FILE);
    std::os::unix::fs::symlink("/dev/zero", &m).unwrap();
    assert!(matches!(
        GroundTruth::load(dir.path(), &["walk"]),
        Err(GroundTruthError::Io { path, .. }) if path == m
    ));
}

/// Before the fix a failed write said the path twice (the writer's error text, path
/// included, inside an error naming the path).
#[test]
fn regression_write_errors_name_the_file_once() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("no/such/folder/walk.gtmesh");
    let e = write_mesh(&p, &frames(0, 1), 0).unwrap_err();
    let text = e.to_string();
    let name = p.display().to_string();
    assert_eq!(text.matches(&name).count(), 1, "{text}");
    assert!(matches!(e, GroundTruthError::Write { ref path, .. } if *path == p));
    let m = dir.path().join("no/such/ground_truth.toml");
    let text = write_manifest(&m, &manifest()).unwrap_err().to_string();
    assert_eq!(text.matches(&m.display().to_string()).count(), 1, "{text}");
}

#[test]
fn fuzz_gtmesh() {
    let corpus = vec![
        encode(&frames(0, 2), 0),
        encode(&frames(40, 5), 40),
        encode(&[], 3),
    ];
    let d = fuzz::scratch("gtmesh");
    let p = d.path().join("t.gtmesh");
    let t = |bytes: &[u8]| {
        std::fs::write(&p, bytes).map_err(|e| e.to_string())?;
        match read_mesh(&p) {
            Ok(m) => {
                let want = m.frames.len() * m.vertices;
                let got: usize = m.frames.iter().map(Vec::len).sum();
                if got != want {
                    return Err(format!("{got} positions for {want}"));
                }
                Ok(true)
            }
            Err(GroundTruthError::Mesh { path, source }) if path == p => {
                let _ = source == DecodeError::Magic;
                Ok(false)
            }
            Err(e) => Err(format!("unexpected error: {e}")),
        }
    };
    fuzz::check("gtmesh", &corpus, false, 20_000, &t);
}

#[test]
fn fuzz_ground_truth_manifest() {
    let corpus = vec![toml::to_string(&manifest()).unwrap().into_bytes()];
    let d = fuzz::scratch("gtmanifest");
    let p = d.path().join(MANIFEST_FILE);
    let t =
        |bytes: &[u8]| {
            std::fs::write(&p, bytes).map_err(|e| e.to_string())?;
            match read_manifest(&p) {
                Ok(_) => Ok(true),
                Err(
                    GroundTruthError::Syntax { path, .. } | GroundTruthError::Field { path, .. },
                ) if path == p => Ok(false),
                Err(GroundTruthError::Io { path, .. }) if path == p => Ok(false),
                Err(e) => Err(format!("unexpected error: {e}")),
            }
        };
    fuzz::check("ground_truth_manifest", &corpus, true, 20_000, &t);
}
