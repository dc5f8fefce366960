//! The joint-map file (`ddc animate --map FILE.toml`): what it lays over the built-in maps,
//! typed errors naming the file, and a mutation-fuzz target over well-formed maps (no panic,
//! every refusal a `MapFile` or `Input` error naming the file; `DDC_FUZZ_EXECS` sets the
//! executions, as for the format readers).

#[path = "../../ddc-formats/tests/support/fuzz.rs"]
mod fuzz;

use ddc_character::retarget::map::{JointMap, CMU, STUDIO};
use ddc_character::retarget::RetargetError;

fn cmu_to_studio() -> JointMap {
    JointMap::between(&CMU, &STUDIO)
}

#[test]
fn joint_map_file_overrides_and_marks_joints_not_driven() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("map.toml");
    std::fs::write(
        &path,
        "[joints]\n\"mixamorig:LeftUpLeg\" = \"left_hip\"\nHead = \"\"\n",
    )
    .unwrap();
    let mut map = cmu_to_studio();
    map.override_with_file(&path).unwrap();
    assert_eq!(
        map.target_of("LeftUpLeg"),
        Some("left_hip"),
        "namespace stripped"
    );
    assert_eq!(map.target_of("Head"), Some(""), "known, drives nothing");
}

#[test]
fn bad_joint_map_files_are_typed_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [
        ("syntax.toml", "[joints\n"),
        ("unknown.toml", "[joints]\na = \"b\"\n[extra]\n"),
        ("number.toml", "[joints]\na = 3\n"),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        match cmu_to_studio().override_with_file(&path) {
            Err(RetargetError::MapFile { file, .. }) => assert!(file.ends_with(name), "{file}"),
            other => panic!("{name}: want MapFile, got {other:?}"),
        }
    }
    let missing = dir.path().join("missing.toml");
    let e = cmu_to_studio().override_with_file(&missing).unwrap_err();
    assert!(
        matches!(e, RetargetError::Input(_)) && e.to_string().contains("missing.toml"),
        "{e}"
    );
}

#[test]
fn fuzz_joint_map() {
    let d = fuzz::scratch("joint_map");
    let path = d.path().join("t.toml");
    let corpus = vec![
        b"[joints]\n\"LeftUpLeg\" = \"left_hip\"\nHead = \"\"\n".to_vec(),
        b"[joints]\n\"mixamorig:Hips\" = \"root\"\n\"RightArm\" = \"right_shoulder\"\n".to_vec(),
    ];
    let t = |bytes: &[u8]| {
        std::fs::write(&path, bytes).map_err(|e| e.to_string())?;
        match cmu_to_studio().override_with_file(&path) {
            Ok(()) => Ok(true),
            Err(RetargetError::MapFile { file, .. }) if file.ends_with("t.toml") => Ok(false),
            Err(RetargetError::Input(e)) if e.file == path => Ok(false),
            Err(e) => Err(format!("unexpected error: {e}")),
        }
    };
    fuzz::check("joint_map", &corpus, true, 20_000, &t);
}
