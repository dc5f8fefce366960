//! End-to-end tests of the `ddc` binary on the real third-party assets.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn asset(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data")
        .join(rel)
}

fn ddc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ddc"))
        .args(args)
        .output()
        .expect("run ddc");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn inspect_json(path: &str, extra: &[&str]) -> Value {
    let mut args = vec!["inspect", path, "--json"];
    args.extend_from_slice(extra);
    let (ok, stdout, stderr) = ddc(&args);
    assert!(ok, "ddc inspect {path} failed: {stderr}");
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}"))
}

const KEYS: [&str; 10] = [
    "kind", "vertices", "faces", "joints", "dofs", "frames", "fps", "cameras", "bbox_min",
    "bbox_max",
];

#[test]
fn inspect_json_has_every_key_for_gltf_and_bvh() {
    let glb = asset("greenman/greenman.glb");
    let v = inspect_json(glb.to_str().unwrap(), &[]);
    for k in KEYS {
        assert!(v.get(k).is_some(), "key {k} missing in {v}");
    }
    assert_eq!(v["kind"], "gltf");
    assert_eq!(v["cameras"], Value::Null);
    assert!(v["vertices"].as_u64().unwrap() > 0);

    let bvh = asset("cmu_mocap_bvh/cmu_12_01_walk.bvh");
    let v = inspect_json(bvh.to_str().unwrap(), &["--bvh-scale", "0.05644"]);
    assert_eq!(v["kind"], "bvh");
    assert_eq!(v["joints"], 31);
    assert_eq!(v["frames"], 524);
    assert_eq!(v["fps"].as_f64().unwrap().round(), 120.0);
    assert_eq!(v["vertices"], Value::Null);
}

#[test]
fn pose_writes_a_mesh_that_inspect_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let glb = asset("rigged_figure/RiggedFigure.glb");
    let glb = glb.to_str().unwrap();
    let expected = inspect_json(glb, &[])["vertices"].as_u64().unwrap();
    for (out, skinning) in [("posed.ply", "dqs"), ("posed.obj", "lbs")] {
        let out = dir.path().join(out);
        let out = out.to_str().unwrap();
        let (ok, _, stderr) = ddc(&[
            "pose",
            glb,
            "--motion",
            &format!("{glb}#0"),
            "--frame",
            "5",
            "--skinning",
            skinning,
            "--out",
            out,
        ]);
        assert!(ok, "ddc pose failed: {stderr}");
        let v = inspect_json(out, &[]);
        assert_eq!(v["vertices"].as_u64().unwrap(), expected, "{out}");
    }
}

#[test]
fn bad_input_fails_with_the_file_named_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 nan\n").unwrap();
    let (ok, _, stderr) = ddc(&["inspect", bad.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        stderr.contains("bad.bvh"),
        "error does not name the file: {stderr}"
    );

    let out = dir.path().join("never.ply");
    let glb = asset("greenman/greenman.glb");
    let (ok, _, stderr) = ddc(&[
        "pose",
        glb.to_str().unwrap(),
        "--motion",
        glb.to_str().unwrap(),
        "--frame",
        "100000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(stderr.contains("out of range"), "{stderr}");
    assert!(!out.exists(), "a failed pose left {}", out.display());
}

#[test]
fn synth_tiny_writes_a_capture_the_readers_load() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("capture");
    let out_s = out.to_str().unwrap();
    let (ok, stdout, stderr) = ddc(&["synth", "--preset", "tiny", "--seed", "3", "--out", out_s]);
    assert!(ok, "ddc synth failed: {stderr}");
    assert!(stdout.contains("garment deviation"), "{stdout}");
    let c = inspect_json(out.join("character/actor.character").to_str().unwrap(), &[]);
    assert!(c["vertices"].as_u64().unwrap() <= 400, "{c}");
    assert!(c["dofs"].as_u64().unwrap() >= 50, "{c}");
    let cal = inspect_json(out.join("cameras.calibration").to_str().unwrap(), &[]);
    assert_eq!(cal["cameras"], 5);
    // A non-empty folder is refused without --overwrite.
    let (ok, _, stderr) = ddc(&["synth", "--preset", "tiny", "--out", out_s]);
    assert!(!ok && stderr.contains("not empty"), "{stderr}");

    // Two renders of the capture compare as identical to themselves.
    let img = out.join("images/0/image_c_0_f_0.png");
    let img = img.to_str().unwrap();
    let (ok, stdout, stderr) = ddc(&["compare", img, img, "--json"]);
    assert!(ok, "{stderr}");
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["ssim"].as_f64().unwrap(), 1.0, "{v}");
    assert_eq!(v["mse"].as_f64().unwrap(), 0.0, "{v}");
}
