//! End-to-end tests of the `ddc` binary on the real third-party assets.

mod common;
use common::ddc;
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn asset(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data")
        .join(rel)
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
    assert!(c["vertices"].as_u64().unwrap() <= 1200, "{c}");
    assert!(c["dofs"].as_u64().unwrap() >= 50, "{c}");
    let cal = inspect_json(out.join("cameras.calibration").to_str().unwrap(), &[]);
    assert_eq!(cal["cameras"], 10);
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

#[test]
fn train_all_stages_then_eval_json_has_delta_rows_and_vertex_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cap = dir.path().join("capture");
    let run = dir.path().join("run");
    let (cap_s, run_s) = (cap.to_str().unwrap(), run.to_str().unwrap());
    let (ok, _, stderr) = ddc(&["synth", "--preset", "tiny", "--seed", "4", "--out", cap_s]);
    assert!(ok, "ddc synth failed: {stderr}");
    let config = dir.path().join("short.toml");
    std::fs::write(
        &config,
        "preset = \"tiny\"\n[egnet]\niterations = 6\n[lighting]\niterations = 5\n\
         [deltanet]\niterations = 5\n[deltanet.weights]\nchroma = 0.0\n[texnet]\niterations = 3\n",
    )
    .unwrap();
    let train = |stage: &str, extra: &[&str]| {
        let mut args = vec!["train", "--data", cap_s, "--out", run_s, "--stage", stage];
        args.extend_from_slice(extra);
        ddc(&args)
    };
    // Light needs a finished eg stage.
    let (ok, _, stderr) = train("light", &["--config", config.to_str().unwrap()]);
    assert!(!ok && stderr.contains("eg"), "{stderr}");
    assert!(!run.exists(), "the failed start left its run folder");
    let (ok, _, stderr) = train("all", &["--config", config.to_str().unwrap()]);
    assert!(ok, "ddc train --stage all failed: {stderr}");
    for stage in ["eg", "light", "delta", "tex"] {
        assert!(stderr.contains(&format!("{stage}: ")), "{stderr}");
        assert!(run.join("plots").join(format!("{stage}.png")).is_file());
    }
    // The run's config keeps the TOML's chroma weight; a finished stage runs no steps again.
    let toml = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(toml.contains("chroma = 0.0"), "{toml}");
    let (ok, _, stderr) = train("delta", &[]);
    assert!(ok && stderr.contains("delta: 0 steps run"), "{stderr}");

    let (ok, stdout, stderr) = ddc(&[
        "eval", "--run", run_s, "--data", cap_s, "--every", "6", "--json",
    ]);
    assert!(ok, "ddc eval failed: {stderr}");
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    for method in [
        "truth",
        "skinning",
        "eg",
        "eg+delta",
        "static",
        "static+light",
        "dynamic",
    ] {
        let of: Vec<&Value> = rows.iter().filter(|r| r["method"] == method).collect();
        assert_eq!(of.len(), 4, "{method}: one row per split in {v}");
        for r in of {
            for key in ["amviou", "mse", "ssim", "vertex_err_mm"] {
                assert!(r.get(key).is_some(), "{key} missing in {r}");
            }
            let has_geometry = !["static", "static+light", "dynamic"].contains(&method);
            let has_errors = has_geometry && method != "truth";
            assert_eq!(r["amviou"].is_number(), has_geometry, "{r}");
            assert_eq!(r["vertex_err_mm"]["mean"].is_number(), has_errors, "{r}");
            assert_eq!(r["mse"].is_number(), method != "skinning", "{r}");
        }
    }
    assert!(
        rows.iter()
            .all(|r| r["method"] != "graph-fit" && r["method"] != "window-oracle"),
        "the diagnostics only with --oracle: {v}"
    );

    // --oracle adds graph-fit and window-oracle rows with every key, and the oracle's summary.
    let (ok, stdout, stderr) = ddc(&[
        "eval",
        "--run",
        run_s,
        "--data",
        cap_s,
        "--every",
        "6",
        "--json",
        "--oracle",
        "--oracle-steps",
        "10",
    ]);
    assert!(ok, "ddc eval --oracle failed: {stderr}");
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    check_eval_rows_shape(rows);
    for method in ["graph-fit", "window-oracle"] {
        let of: Vec<&Value> = rows.iter().filter(|r| r["method"] == method).collect();
        assert_eq!(of.len(), 4, "{method}: one row per split in {v}");
        for r in of {
            assert!(r["amviou"].is_number() && r["mse"].is_number(), "{r}");
        }
    }
    let o = &v["oracle"];
    assert_eq!(o["steps"], 10, "{o}");
    assert!(o["train_seconds"].as_f64().unwrap() > 0.0, "{o}");
    assert!(o["test_window_rms_mm"].as_f64().unwrap() > 0.0, "{o}");
    assert!(o["fold_max_abs"].as_f64().unwrap() < 1e-4, "{o}");
    assert!(run.join("eval/window-oracle/egnet.safetensors").is_file());
    assert!(stderr.contains("oracle: "), "{stderr}");
}

/// Checks the documented shape of every row of `ddc eval --json`: the keys, `psnr` null,
/// `gap_ratio` 0 at `truth` and 1 at `skinning`, and the geometry errors
/// `{mean, p95, garment: {mean, p95}, body: {mean, p95}}` on the posed methods (the studio
/// character has a segmentation), null on `truth` and `static`.
fn check_eval_rows_shape(rows: &[Value]) {
    const KEYS: [&str; 12] = [
        "method",
        "split",
        "amviou",
        "gap_ratio",
        "mse",
        "mse_inner",
        "ssim",
        "psnr",
        "vertex_err_mm",
        "p2s_mm",
        "accel_err_mm",
        "views",
    ];
    for r in rows {
        let o = r.as_object().unwrap();
        for k in KEYS {
            assert!(o.contains_key(k), "{k} missing in {r}");
        }
        assert_eq!(o.len(), KEYS.len(), "{r}");
        assert!(r["views"].as_u64().unwrap() > 0, "{r}");
        let method = r["method"].as_str().unwrap();
        let texture_row = ["static", "static+light", "dynamic"].contains(&method);
        // Every row but skinning's has texture metrics; PSNR follows the MSE.
        if method == "skinning" {
            assert!(r["mse"].is_null() && r["psnr"].is_null(), "{r}");
        } else {
            let (mse, psnr) = (r["mse"].as_f64().unwrap(), r["psnr"].as_f64().unwrap());
            let want = 10.0 * (255.0f64 * 255.0 / mse).log10();
            assert!(mse > 0.0 && psnr.is_finite() && psnr > 0.0, "{r}");
            assert!(r["mse_inner"].as_f64().is_some_and(|m| m >= 0.0), "{r}");
            // The mean of per-view PSNRs is at least the PSNR of the mean MSE (Jensen).
            assert!(psnr >= want - 1e-9, "psnr {psnr} < {want}: {r}");
        }
        match method {
            "truth" => assert_eq!(r["gap_ratio"].as_f64(), Some(0.0), "{r}"),
            "skinning" => assert_eq!(r["gap_ratio"].as_f64(), Some(1.0), "{r}"),
            _ if texture_row => assert!(r["gap_ratio"].is_null() && r["amviou"].is_null(), "{r}"),
            _ => assert!(r["gap_ratio"].is_number(), "{r}"),
        }
        for key in ["vertex_err_mm", "p2s_mm", "accel_err_mm"] {
            let e = &r[key];
            if method == "truth" || texture_row {
                assert!(e.is_null(), "{key}: {r}");
                continue;
            }
            assert_eq!(e.as_object().map(|o| o.len()), Some(4), "{key}: {r}");
            for part in [e, &e["garment"], &e["body"]] {
                let (mean, p95) = (part["mean"].as_f64(), part["p95"].as_f64());
                assert!(
                    mean.is_some_and(|m| m >= 0.0) && p95 >= mean,
                    "{key}: {part} in {r}"
                );
            }
            for part in ["garment", "body"] {
                assert_eq!(e[part].as_object().unwrap().len(), 2, "{key}.{part}: {r}");
            }
        }
    }
}

/// Rows of `ddc eval --json`-style output as (method, split) → row.
fn eval_row<'a>(rows: &'a [Value], method: &str, split: &str) -> &'a Value {
    rows.iter()
        .find(|r| r["method"] == method && r["split"] == split)
        .unwrap_or_else(|| panic!("no {method} row for {split}"))
}

#[test]
fn demo_tiny_runs_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let t0 = std::time::Instant::now();
    let (ok, stdout, stderr) = ddc(&[
        "demo",
        "--preset",
        "tiny",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "ddc demo failed: {stderr}");
    println!(
        "ddc demo --preset tiny: {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    for stage in ["eg", "light", "delta", "tex"] {
        assert!(
            stderr.contains(&format!("== training stage {stage}")),
            "{stderr}"
        );
        assert!(out.join("run/checkpoints").join(stage).is_dir());
    }
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    check_eval_rows_shape(rows);
    // The ground-truth meshes through the same cameras are the AMVIoU ceiling on every split.
    for split in [
        "train-motion/train-camera",
        "train-motion/test-camera",
        "test-motion/train-camera",
        "test-motion/test-camera",
    ] {
        let truth = eval_row(rows, "truth", split)["amviou"].as_f64().unwrap();
        for method in ["skinning", "eg", "eg+delta"] {
            let a = eval_row(rows, method, split)["amviou"].as_f64().unwrap();
            assert!(truth >= a, "{split}: truth {truth} below {method} {a}");
        }
        println!("{split}: truth {truth:.2}");
    }
    for split in ["test-motion/train-camera", "test-motion/test-camera"] {
        let skin = eval_row(rows, "skinning", split)["amviou"]
            .as_f64()
            .unwrap();
        let eg = eval_row(rows, "eg", split)["amviou"].as_f64().unwrap();
        let delta = eval_row(rows, "eg+delta", split)["amviou"]
            .as_f64()
            .unwrap();
        println!("{split}: skinning {skin:.2} eg {eg:.2} eg+delta {delta:.2}");
        // Trained EGNet beats skinning on motions it never saw, from both camera splits (on
        // the test walk and run the tiny skirt leaves skinning by 4 cm mean, 13 cm p95: up
        // to ~3 px at 64²).
        // Measured at seed 1 over five runs (the threaded CPU reductions vary run to run):
        // skinning 95.50 / 95.46 %, eg 95.93–96.21 / 95.93–96.21 %, eg+delta 95.99–96.23 /
        // 95.97–96.18 % (train / held-out cameras), so eg's margin was 0.43–0.75 points;
        // seeds 2–5 gained 0.4–0.7 on the training cameras and 0.2–0.65 on the held-out
        // ones. DeltaNet's 50 steps changed eg's AMVIoU by -0.1 to +0.2 points.
        assert!(eg > skin + 0.2, "{split}: eg {eg} vs skinning {skin}");
        assert!(delta > eg - 0.2, "{split}: eg+delta {delta} vs eg {eg}");
    }
    // `ddc pose --run` poses the trained character (EGNet + DeltaNet, through the runtime)
    // on a capture motion; the mesh differs from the skinned template of the same frame.
    let motion = out.join("capture/motions/walk_slow.motion");
    let motion = if motion.is_file() {
        motion
    } else {
        std::fs::read_dir(out.join("capture/motions"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|x| x == "motion"))
            .expect("a motion in the capture")
    };
    let (trained, skinned) = (
        dir.path().join("trained.obj"),
        dir.path().join("skinned.obj"),
    );
    let (ok, _, stderr) = ddc(&[
        "pose",
        "--run",
        out.join("run").to_str().unwrap(),
        "--motion",
        motion.to_str().unwrap(),
        "--frame",
        "10",
        "--out",
        trained.to_str().unwrap(),
    ]);
    assert!(ok, "ddc pose --run failed: {stderr}");
    assert!(stderr.contains("EGNet + DeltaNet"), "{stderr}");
    let character = out.join("capture/character/actor.character");
    let (ok, _, stderr) = ddc(&[
        "pose",
        character.to_str().unwrap(),
        "--motion",
        motion.to_str().unwrap(),
        "--frame",
        "10",
        "--out",
        skinned.to_str().unwrap(),
    ]);
    assert!(ok, "ddc pose (skinning) failed: {stderr}");
    let a = std::fs::read_to_string(&trained).unwrap();
    let b = std::fs::read_to_string(&skinned).unwrap();
    let vertex_lines = |s: &str| s.lines().filter(|l| l.starts_with("v ")).count();
    assert_eq!(vertex_lines(&a), vertex_lines(&b), "vertex counts differ");
    assert_ne!(a, b, "the trained pose equals the skinned template");
}

/// A report written into a pipe whose reader has gone (`ddc inspect F | head -0`) ends the
/// process quietly, as Unix tools do; it used to panic with "failed printing to stdout".
#[cfg(unix)]
#[test]
fn regression_a_closed_stdout_pipe_is_not_a_panic() {
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data/greenman/greenman.glb");
    let out = Command::new(env!("CARGO_BIN_EXE_ddc"))
        .args(["inspect", file.to_str().unwrap()])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .expect("run ddc");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "ddc panicked: {stderr}");
    println!("status with a closed stdout: {:?}", out.status);
}
