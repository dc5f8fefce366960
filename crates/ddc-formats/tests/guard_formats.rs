//! The ground-truth guard for every format a capture's character may use: each case builds
//! a capture whose character (Skeletool `.character` with its OBJ and MTL, or glTF / GLB)
//! names a file under `groundTruth/` or outside the capture, runs
//! [`guard_character`], and asserts the refusal (its kind, the path and the file naming it),
//! and that nothing was written. Symlinks and `..` are resolved before the comparison.

use ddc_formats::capture::{guard_character, CaptureLayoutError, PathGuard};
use ddc_testkit::files::snapshot;
use std::path::Path;

fn write(root: &Path, files: &[(&str, &[u8])]) {
    for (name, bytes) in files {
        let p = root.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

/// The `.character` text naming `mesh` (and fixed skeleton / skin files beside it).
fn character(mesh: &str) -> String {
    format!(
        "Skeletool character file v1.0\nskeleton\nactor.skeleton\nmesh\n{mesh}\nskin\nactor.skin\n"
    )
}

/// A capture with `files`, guarded (outside paths allowed when `allow`); the character is
/// `character` (relative). Returns the error and the capture folder (kept alive).
#[track_caller]
fn refused(
    files: &[(&str, &[u8])],
    character: &str,
    allow: bool,
) -> (CaptureLayoutError, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("capture");
    std::fs::create_dir_all(root.join("groundTruth")).unwrap();
    write(&root, files);
    let before = snapshot(dir.path());
    let guard = PathGuard::new(&root).unwrap().allowing_outside(allow);
    let e = guard_character(&root.join(character), &guard).expect_err("a bad reference passed");
    println!("{e}");
    assert_eq!(snapshot(dir.path()), before, "the guard wrote something");
    (e, dir)
}

#[track_caller]
fn assert_ground_truth(e: &CaptureLayoutError, ends_with: &str) {
    match e {
        CaptureLayoutError::GroundTruth(p) => assert!(
            p.to_string_lossy().replace('\\', "/").ends_with(ends_with),
            "refused {}, expected …{ends_with}",
            p.display()
        ),
        other => panic!("want GroundTruth(…{ends_with}), got {other}"),
    }
}

#[track_caller]
fn assert_outside(e: &CaptureLayoutError, ends_with: &str, named_by: &str) {
    match e {
        CaptureLayoutError::OutsideCapture { path, named_by: by } => {
            assert!(
                path.to_string_lossy().ends_with(ends_with),
                "refused {}, expected …{ends_with}",
                path.display()
            );
            assert!(
                by.to_string_lossy().ends_with(named_by),
                "named by {}, expected …{named_by}",
                by.display()
            );
        }
        other => panic!("want OutsideCapture(…{ends_with}), got {other}"),
    }
}

#[test]
fn regression_character_skin_under_ground_truth_refused() {
    let text = "Skeletool character file v1.0\nskeleton\nactor.skeleton\nmesh\nactor.obj\n\
                skin\n../groundTruth/actor.skin\n";
    let (e, _d) = refused(
        &[("character/actor.character", text.as_bytes())],
        "character/actor.character",
        false,
    );
    assert_ground_truth(&e, "groundTruth/actor.skin");
}

#[test]
fn regression_obj_material_under_ground_truth_refused() {
    let obj = b"mtllib ../groundTruth/actor.mtl\nv 0 0 0\n";
    let (e, _d) = refused(
        &[
            (
                "character/actor.character",
                character("actor.obj").as_bytes(),
            ),
            ("character/actor.obj", obj),
        ],
        "character/actor.character",
        false,
    );
    assert_ground_truth(&e, "groundTruth/actor.mtl");
}

/// Before, only `map_Kd` was checked: a normal or specular map under `groundTruth/` passed.
#[test]
fn regression_mtl_texture_other_than_map_kd_under_ground_truth_refused() {
    for (stmt, file) in [
        ("map_Ks", "spec.png"),
        ("norm", "normal.png"),
        ("bump -bm 0.5", "bump.png"),
    ] {
        let mtl = format!("newmtl m\nmap_Kd tex.png\n{stmt} ../groundTruth/{file}\n");
        let (e, _d) = refused(
            &[
                (
                    "character/actor.character",
                    character("actor.obj").as_bytes(),
                ),
                ("character/actor.obj", b"mtllib actor.mtl\nv 0 0 0\n"),
                ("character/actor.mtl", mtl.as_bytes()),
            ],
            "character/actor.character",
            false,
        );
        assert_ground_truth(&e, &format!("groundTruth/{file}"));
    }
}

/// A glTF character at the capture's root may name `groundTruth/…` without leaving its own
/// folder, which is all the glTF importer checks.
#[test]
fn regression_gltf_buffer_under_ground_truth_refused() {
    let json =
        r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"groundTruth/mesh.bin","byteLength":4}]}"#;
    let (e, _d) = refused(
        &[
            ("actor.gltf", json.as_bytes()),
            ("groundTruth/mesh.bin", b"abcd"),
        ],
        "actor.gltf",
        false,
    );
    assert_ground_truth(&e, "groundTruth/mesh.bin");
}

#[test]
fn regression_gltf_image_under_ground_truth_refused_percent_encoded_and_any_case() {
    let json = r#"{"asset":{"version":"2.0"},"images":[{"uri":"data:image/png;base64,AAAA"},{"uri":"GroundTruth/skin%20map.png"}]}"#;
    let (e, _d) = refused(&[("actor.gltf", json.as_bytes())], "actor.gltf", false);
    assert_ground_truth(&e, "GroundTruth/skin map.png");
}

#[test]
fn regression_glb_external_image_under_ground_truth_refused() {
    let mut json =
        br#"{"asset":{"version":"2.0"},"images":[{"uri":"groundTruth/tex.png"}]}"#.to_vec();
    while !json.len().is_multiple_of(4) {
        json.push(b' '); // GLB chunks are 4-byte aligned
    }
    let mut glb = Vec::new();
    let total = 12 + 8 + json.len();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&(total as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    let (e, _d) = refused(&[("actor.glb", &glb)], "actor.glb", false);
    assert_ground_truth(&e, "groundTruth/tex.png");
}

#[test]
fn regression_character_mesh_outside_the_capture_refused_unless_allowed() {
    let text = character("../../elsewhere/actor.obj");
    let files: &[(&str, &[u8])] = &[("character/actor.character", text.as_bytes())];
    let (e, _d) = refused(files, "character/actor.character", false);
    assert_outside(&e, "elsewhere/actor.obj", "actor.character");
    // With the explicit permission the same character passes the guard.
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("capture");
    write(&root, files);
    let guard = PathGuard::new(&root).unwrap().allowing_outside(true);
    guard_character(&root.join("character/actor.character"), &guard).expect("allowed outside");
}

#[test]
fn regression_gltf_buffer_symlinked_out_of_the_capture_refused() {
    let dir = tempfile::tempdir().unwrap();
    let outside = dir.path().join("outside.bin");
    std::fs::write(&outside, b"abcd").unwrap();
    let root = dir.path().join("capture");
    std::fs::create_dir_all(&root).unwrap();
    std::os::unix::fs::symlink(&outside, root.join("mesh.bin")).unwrap();
    let json = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"mesh.bin","byteLength":4}]}"#;
    std::fs::write(root.join("actor.gltf"), json).unwrap();
    let before = snapshot(dir.path());
    let guard = PathGuard::new(&root).unwrap();
    let e = guard_character(&root.join("actor.gltf"), &guard).expect_err("symlink out passed");
    assert_outside(&e, "mesh.bin", "actor.gltf");
    assert_eq!(snapshot(dir.path()), before);
}

#[test]
fn regression_mtl_texture_symlinked_into_ground_truth_refused() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("capture");
    write(
        &root,
        &[
            (
                "character/actor.character",
                character("actor.obj").as_bytes(),
            ),
            ("character/actor.obj", b"mtllib actor.mtl\nv 0 0 0\n"),
            ("character/actor.mtl", b"newmtl m\nmap_Kd tex.png\n"),
            ("groundTruth/answer.png", b"PNG"),
        ],
    );
    std::os::unix::fs::symlink(
        root.join("groundTruth/answer.png"),
        root.join("character/tex.png"),
    )
    .unwrap();
    let guard = PathGuard::new(&root).unwrap();
    let e = guard_character(&root.join("character/actor.character"), &guard)
        .expect_err("symlinked texture passed");
    assert_ground_truth(&e, "character/tex.png");
}

#[test]
fn a_character_inside_the_capture_passes_and_is_logged() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("capture");
    let json = r#"{"asset":{"version":"2.0"},"buffers":[{"uri":"mesh.bin","byteLength":4}],"images":[{"uri":"tex/skin.png"}]}"#;
    write(
        &root,
        &[("actor.gltf", json.as_bytes()), ("mesh.bin", b"abcd")],
    );
    let guard = PathGuard::new(&root).unwrap();
    guard_character(&root.join("actor.gltf"), &guard).expect("inside the capture");
    let log = guard.approved();
    for want in ["mesh.bin", "tex/skin.png"] {
        assert!(
            log.iter().any(|p| p.ends_with(want)),
            "{want} not checked: {log:?}"
        );
    }
}
