//! The capture layout: `capture.toml` round trip and validation, the path guard's refusals,
//! DynaCap-style discovery and the view file names.

use ddc_formats::capture::{
    parse_manifest, read_manifest, view_extension, view_file_name, view_path, write_manifest,
    CaptureLayoutError, CaptureManifest, Layout, ManifestMotion, MotionSplit, PathGuard,
    GROUND_TRUTH_DIR, MANIFEST_FILE,
};
use std::path::Path;

fn manifest() -> CaptureManifest {
    let motion = |name: &str, split: &str, first: usize, kind: Option<&str>| ManifestMotion {
        name: name.into(),
        split: split.into(),
        file: format!("motions/{name}.motion"),
        first_frame: first,
        frame_count: 3,
        kind: kind.map(str::to_string),
        speed: kind.map(|_| 1.25),
    };
    CaptureManifest {
        format: "ddc-capture-1".into(),
        preset: "tiny".into(),
        seed: 3,
        fps: 25.0,
        character: "character/actor.character".into(),
        calibration: "cameras.calibration".into(),
        images: "images".into(),
        masks: "foregroundSegmentation".into(),
        image_width: 32,
        image_height: 24,
        frames: 6,
        train_cameras: vec![0, 1],
        test_cameras: vec![2],
        motions: vec![
            motion("walk", "train", 0, Some("jumping_jacks")),
            motion("spin", "test", 3, None),
        ],
    }
}

fn write(path: &Path, text: &str) {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn manifest_round_trips_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(MANIFEST_FILE);
    let m = manifest();
    write_manifest(&path, &m).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes, m.to_toml_string().unwrap().as_bytes());
    let text = String::from_utf8(bytes).unwrap();
    assert!(text.contains("kind = \"jumping_jacks\""), "{text}");
    assert_eq!(
        text.matches("kind =").count(),
        1,
        "absent kinds are not written: {text}"
    );
    let guard = PathGuard::new(dir.path()).unwrap();
    assert_eq!(read_manifest(&path, &guard).unwrap(), m);
    // Hand-written manifests may leave out the informational keys and add their own.
    let short = text
        .replace("preset = \"tiny\"\n", "")
        .replace("seed = 3\n", "")
        .replace("fps = 25.0\n", "fps = 25.0\nnotes = \"mine\"\n");
    let back = parse_manifest(&short, &path).unwrap();
    assert_eq!((back.preset.as_str(), back.seed), ("", 0));
    assert_eq!(back.motions, m.motions);
    // No temporary file is left beside it.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn bad_manifests_are_typed_errors_naming_the_file() {
    let path = Path::new("/captures/x/capture.toml");
    let text = manifest().to_toml_string().unwrap();
    for (from, to, says) in [
        ("ddc-capture-1", "ddc-capture-9", "format"),
        ("split = \"test\"", "split = \"eval\"", "split"),
        ("test_cameras = [2]", "test_cameras = [1]", "both"),
        (
            "train_cameras = [0, 1]",
            "train_cameras = []",
            "no training cameras",
        ),
        ("fps = 25.0", "fps = [[[", "line"),
        ("image_width = 32\n", "", "image_width"),
    ] {
        assert!(text.contains(from), "{from}");
        match parse_manifest(&text.replace(from, to), path) {
            Err(CaptureLayoutError::Manifest { path: p, message }) => {
                assert_eq!(p, path);
                assert!(message.contains(says), "{to}: {message}");
            }
            other => panic!("{to}: {other:?}"),
        }
    }
}

#[test]
fn guard_refuses_ground_truth_and_logs_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    write(&root.join("groundTruth/walk.gtmesh"), "POISON");
    write(&root.join("images/cam0/image_c_cam0_f_0.png"), "png");
    let g = PathGuard::new(root).unwrap();
    for p in [
        root.join(GROUND_TRUTH_DIR),
        root.join("groundTruth/walk.gtmesh"),
        root.join("images/../groundTruth/walk.gtmesh"),
        root.join("./groundTruth/./x"),
        root.join("GROUNDTRUTH/walk.gtmesh"),
        root.join("groundtruth/not_even_there.txt"),
    ] {
        let r = g.check(&p);
        assert!(
            matches!(r, Err(CaptureLayoutError::GroundTruth(_))),
            "{} passed: {r:?}",
            p.display()
        );
        assert!(matches!(
            g.read(&p),
            Err(CaptureLayoutError::GroundTruth(_))
        ));
    }
    assert_eq!(g.approved_count(), 0);
    let ok = root.join("images/cam0/image_c_cam0_f_0.png");
    assert_eq!(g.read_text(&ok).unwrap(), "png");
    assert!(g.check(&root.join("groundTruthless.txt")).is_ok());
    assert_eq!(g.approved_count(), 2);
    assert_eq!(g.approved()[0], ok);
    assert!(matches!(
        g.read(&root.join("missing.txt")),
        Err(CaptureLayoutError::Input(_))
    ));
}

#[cfg(unix)]
#[test]
fn guard_follows_symlinks_into_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    write(
        &root.join("groundTruth/cam0/image_c_cam0_f_0.png"),
        "POISON",
    );
    std::fs::create_dir_all(root.join("images")).unwrap();
    std::os::unix::fs::symlink(root.join("groundTruth/cam0"), root.join("images/cam0")).unwrap();
    let g = PathGuard::new(root).unwrap();
    let r = g.check(&root.join("images/cam0/image_c_cam0_f_0.png"));
    assert!(
        matches!(r, Err(CaptureLayoutError::GroundTruth(_))),
        "{r:?}"
    );
}

/// A DynaCap-style folder: a character naming its rest pose, a calibration, two motions, and
/// a `groundTruth/` holding files discovery must never list.
fn dynacap(root: &Path) {
    write(
        &root.join("character/actor.character"),
        "skeletool character\nskeleton\nactor.skeleton\nmesh\nactor.obj\npose\nactor.motion\n",
    );
    write(&root.join("character/actor.motion"), "rest pose");
    write(&root.join("cameras.calibration"), "calibration");
    write(&root.join("motions/b.motion"), "b");
    write(&root.join("a.motion"), "a");
    write(&root.join("groundTruth/extra.calibration"), "POISON");
    write(&root.join("groundTruth/extra.motion"), "POISON");
    write(&root.join("images/extra.calibration"), "not listed either");
}

#[test]
fn dynacap_discovery_lists_the_training_files() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    dynacap(root);
    let g = PathGuard::new(root).unwrap();
    let l = Layout::discover(root, &g).unwrap();
    assert!(l.manifest.is_none());
    assert_eq!(l.character, root.join("character/actor.character"));
    assert_eq!(l.calibration, root.join("cameras.calibration"));
    assert_eq!(
        (l.images.clone(), l.masks.clone()),
        (root.join("images"), root.join("foregroundSegmentation"))
    );
    let want = vec![
        (root.join("a.motion"), MotionSplit::Train),
        (root.join("motions/b.motion"), MotionSplit::Train),
    ];
    assert_eq!(l.motions, want, "the rest pose is not a training motion");
    assert!(g
        .approved()
        .iter()
        .all(|p| !p.to_string_lossy().contains("groundTruth")));
    // Two calibrations are ambiguous; none is missing.
    write(&root.join("other.calibration"), "calibration");
    let r = Layout::discover(root, &g);
    assert!(
        matches!(r, Err(CaptureLayoutError::Layout { ref message, .. }) if message.contains("2 .calibration")),
        "{r:?}"
    );
    std::fs::remove_file(root.join("other.calibration")).unwrap();
    std::fs::remove_file(root.join("cameras.calibration")).unwrap();
    let r = Layout::discover(root, &g);
    assert!(matches!(r, Err(CaptureLayoutError::Layout { .. })), "{r:?}");
    // A character pointing into groundTruth is refused.
    write(&root.join("cameras.calibration"), "calibration");
    write(
        &root.join("character/actor.character"),
        "skeletool character\nmesh\n../groundTruth/actor.obj\n",
    );
    let r = Layout::discover(root, &g);
    assert!(
        matches!(r, Err(CaptureLayoutError::GroundTruth(_))),
        "{r:?}"
    );
}

#[test]
fn a_manifest_decides_the_layout() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    dynacap(root);
    write_manifest(&root.join(MANIFEST_FILE), &manifest()).unwrap();
    let g = PathGuard::new(root).unwrap();
    let l = Layout::discover(root, &g).unwrap();
    assert_eq!(l.manifest, Some(manifest()));
    let want = vec![
        (root.join("motions/walk.motion"), MotionSplit::Train),
        (root.join("motions/spin.motion"), MotionSplit::Test),
    ];
    assert_eq!(l.motions, want);
}

#[test]
fn view_names_tokens_and_extensions() {
    assert_eq!(view_file_name("cam3", 17, "png"), "image_c_cam3_f_17.png");
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let images = root.join("images");
    assert_eq!(
        view_path(&images, "2", 5, "jpg"),
        images.join("2/image_c_2_f_5.jpg")
    );
    write(&view_path(&images, "2", 5, "jpg"), "jpeg");
    std::fs::create_dir_all(root.join("foregroundSegmentation/2")).unwrap();
    assert_eq!(view_extension(&images, "2", 5, "image").unwrap(), "jpg");
    let r = view_extension(&images, "2", 6, "image");
    assert!(
        matches!(r, Err(CaptureLayoutError::Layout { ref message, .. }) if message.contains("image")),
        "{r:?}"
    );
    dynacap(root);
    let g = PathGuard::new(root).unwrap();
    let l = Layout::discover(root, &g).unwrap();
    // The camera's folder by name, else by index.
    assert_eq!(l.camera_token("front", 2, &g).unwrap(), "2");
    std::fs::create_dir_all(images.join("front")).unwrap();
    assert_eq!(l.camera_token("front", 2, &g).unwrap(), "front");
    assert!(matches!(
        l.camera_token("back", 7, &g),
        Err(CaptureLayoutError::Layout { .. })
    ));
}

#[test]
fn motion_splits_by_name_including_unseen_kind() {
    for s in MotionSplit::ALL {
        assert_eq!(MotionSplit::from_name(s.name()), Some(s), "{s:?}");
    }
    assert_eq!(MotionSplit::from_name("eval"), None);
    assert!(!MotionSplit::Train.is_held_out());
    assert!(MotionSplit::Test.is_held_out() && MotionSplit::UnseenKind.is_held_out());
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    dynacap(root);
    let mut m = manifest();
    m.motions[1].split = "unseen-kind".into();
    write_manifest(&root.join(MANIFEST_FILE), &m).unwrap();
    let l = Layout::discover(root, &PathGuard::new(root).unwrap()).unwrap();
    assert_eq!(
        l.motions,
        vec![
            (root.join("motions/walk.motion"), MotionSplit::Train),
            (root.join("motions/spin.motion"), MotionSplit::UnseenKind),
        ]
    );
}
