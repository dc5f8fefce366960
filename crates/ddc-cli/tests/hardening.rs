//! Malformed command lines and captures against the `ddc` binary: each case builds its
//! files in a fresh folder (the hand-made capture of ddc-train's loader tests: 3 cameras of
//! 32 × 24 pixels, 5 frames), runs `ddc`, and asserts that it failed, that the message names
//! the error kind, the file and the flag or field, and that nothing was written. Cases named
//! `regression_…` were accepted before.

#[path = "../../ddc-train/tests/capture_common/mod.rs"]
mod capture_common;

mod common;
use capture_common::{cameras, write_capture};
use common::ddc;
use ddc_testkit::files::snapshot;
use std::path::{Path, PathBuf};

/// Runs `ddc args` in a folder holding what `setup` made, and asserts that it fails with a
/// message holding every one of `want` and writes nothing under the folder.
#[track_caller]
fn refused(dir: &Path, args: &[&str], want: &[&str]) -> String {
    let before = snapshot(dir);
    let (ok, stdout, stderr) = ddc(args);
    assert!(!ok, "ddc {args:?} succeeded: {stdout}");
    for w in want {
        assert!(stderr.contains(w), "ddc {args:?}: want `{w}` in: {stderr}");
    }
    assert_eq!(snapshot(dir), before, "ddc {args:?} wrote: {stderr}");
    stderr
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A folder with the capture at `capture/`.
fn with_capture() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let cap = dir.path().join("capture");
    write_capture(&cap, true);
    (dir, cap)
}

#[test]
fn regression_eval_every_zero_refused() {
    let (dir, cap) = with_capture();
    let run = dir.path().join("run");
    for bad in ["0", "1000001"] {
        refused(
            dir.path(),
            &["eval", "--run", s(&run), "--data", s(&cap), "--every", bad],
            &[
                "--every",
                &format!("= {bad} is outside the allowed range 1–1000000"),
            ],
        );
    }
    refused(
        dir.path(),
        &["eval", "--run", s(&run), "--data", s(&cap), "--every", "x"],
        &["`--every` = x is not a whole number"],
    );
}

#[test]
fn regression_bvh_scale_zero_or_negative_refused() {
    let dir = tempfile::tempdir().unwrap();
    let bvh = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data/cmu_mocap_bvh/cmu_12_01_walk.bvh");
    for bad in ["0", "-0.01", "NaN"] {
        refused(
            dir.path(),
            &["inspect", s(&bvh), &format!("--bvh-scale={bad}")],
            &["`--bvh-scale`", "is outside the allowed range (0, 1000]"],
        );
    }
}

#[test]
fn regression_pose_out_onto_its_input_refused() {
    let (dir, cap) = with_capture();
    let character = cap.join("character/actor.character");
    let mesh = cap.join("character/actor.obj");
    assert!(mesh.is_file(), "the character's template is actor.obj");
    let motion = cap.join("motions/walk.motion");
    refused(
        dir.path(),
        &[
            "pose",
            s(&character),
            "--motion",
            s(&motion),
            "--out",
            s(&mesh),
        ],
        &[s(&mesh), "field `--out`", "invalid-value", "is the input"],
    );
    // Through a symlink too.
    let link = dir.path().join("posed.obj");
    std::os::unix::fs::symlink(&mesh, &link).unwrap();
    refused(
        dir.path(),
        &[
            "pose",
            s(&character),
            "--motion",
            s(&motion),
            "--out",
            s(&link),
        ],
        &[s(&link), "field `--out`", "is the input"],
    );
}

#[test]
fn regression_train_out_inside_ground_truth_refused() {
    let (dir, cap) = with_capture();
    let out = cap.join("groundTruth/run");
    refused(
        dir.path(),
        &[
            "train",
            "--data",
            s(&cap),
            "--out",
            s(&out),
            "--preset",
            "tiny",
        ],
        &[s(&out), "field `--out`", "invalid-value", "groundTruth/"],
    );
}

#[test]
fn regression_train_out_inside_the_capture_refused() {
    let (dir, cap) = with_capture();
    for out in [cap.clone(), cap.join("runs/a"), cap.join("images/../run")] {
        refused(
            dir.path(),
            &[
                "train",
                "--data",
                s(&cap),
                "--out",
                s(&out),
                "--preset",
                "tiny",
            ],
            &[s(&out), "field `--out`", "inside the capture"],
        );
    }
}

#[test]
fn regression_train_on_duplicate_camera_names_refused_before_any_run_folder() {
    let (dir, cap) = with_capture();
    let mut cams = cameras();
    cams[1].name = "cam0".into();
    let calib = cap.join("cameras.calibration");
    ddc_formats::skeletool::write_calibration(&calib, &cams).unwrap();
    let out = dir.path().join("run");
    refused(
        dir.path(),
        &[
            "train",
            "--data",
            s(&cap),
            "--out",
            s(&out),
            "--preset",
            "tiny",
        ],
        &[s(&calib), "field `name`", "invalid-value", "given twice"],
    );
    assert!(!out.exists(), "a run folder was left behind");
}

#[test]
fn regression_eval_on_a_broken_capture_refused_before_measuring() {
    let (dir, cap) = with_capture();
    let run = dir.path().join("run");
    let config = ddc_train::run::TrainConfig::preset(ddc_train::run::Preset::Tiny);
    ddc_train::run::RunDir::create_fresh(&run, &config).unwrap();
    let missing = cap.join("foregroundSegmentation/cam2/image_c_cam2_f_4.png");
    std::fs::remove_file(&missing).unwrap();
    refused(
        dir.path(),
        &["eval", "--run", s(&run), "--data", s(&cap)],
        &[s(&missing), "field `mask`", "missing-file"],
    );
}

#[test]
fn train_check_only_prints_the_report_and_writes_nothing() {
    let (dir, cap) = with_capture();
    let out = dir.path().join("run");
    let before = snapshot(dir.path());
    let (ok, stdout, stderr) = ddc(&["train", "--data", s(&cap), "--out", s(&out), "--check-only"]);
    assert!(ok, "check-only failed: {stderr}");
    for want in [
        ": ok",
        "3 cameras (2 training, 1 held out), 32×24",
        "15 views",
        "30 files decoded",
    ] {
        assert!(stdout.contains(want), "want `{want}` in: {stdout}");
    }
    assert_eq!(snapshot(dir.path()), before, "--check-only wrote");
}

#[test]
fn train_check_only_decodes_every_image_and_mask() {
    let (dir, cap) = with_capture();
    let image = cap.join("images/cam1/image_c_cam1_f_4.png");
    let bytes = std::fs::read(&image).unwrap();
    std::fs::write(&image, &bytes[..bytes.len() - 20]).unwrap();
    let out = dir.path().join("run");
    refused(
        dir.path(),
        &["train", "--data", s(&cap), "--out", s(&out), "--check-only"],
        &[s(&image), "field `image`", "bad-header"],
    );
}

#[test]
fn regression_failed_start_leaves_no_run_folder() {
    let (dir, cap) = with_capture();
    let out = dir.path().join("run");
    // Stage `light` needs a finished `eg`: the start fails after the capture check.
    let (ok, _, stderr) = ddc(&[
        "train",
        "--data",
        s(&cap),
        "--out",
        s(&out),
        "--preset",
        "tiny",
        "--stage",
        "light",
    ]);
    assert!(!ok, "light without eg succeeded");
    assert!(stderr.contains("stage eg has no checkpoint"), "{stderr}");
    assert!(!out.exists(), "a failed start left {}", out.display());
}

#[test]
fn regression_resume_onto_another_capture_refused() {
    let (dir, cap) = with_capture();
    let other = dir.path().join("other");
    write_capture(&other, true);
    let mut cams = cameras();
    cams[0].extrinsic.w_axis.y += 0.05;
    ddc_formats::skeletool::write_calibration(&other.join("cameras.calibration"), &cams).unwrap();
    let out = dir.path().join("run");
    let config = ddc_train::run::TrainConfig::preset(ddc_train::run::Preset::Tiny);
    let run = ddc_train::run::RunDir::create_fresh(&out, &config).unwrap();
    run.record_capture(&cap).unwrap();
    refused(
        dir.path(),
        &["train", "--data", s(&other), "--out", s(&out), "--resume"],
        &[s(&other), "not the capture run", "was trained on"],
    );
}

/// A config of a few steps per stage at 16 pixels.
const SHORT: &str = "preset = \"tiny\"\nseed = 5\n[egnet]\niterations = 3\n[lighting]\n\
                     iterations = 2\n[deltanet]\niterations = 2\n[data]\nresolution = 16\n";

#[test]
fn regression_retry_without_resume_after_a_failed_start() {
    let (dir, cap) = with_capture();
    let config = dir.path().join("short.toml");
    std::fs::write(&config, SHORT).unwrap();
    // What a start that failed before its first step leaves: a run folder with its config.
    let out = dir.path().join("run");
    let other = ddc_train::run::TrainConfig::preset(ddc_train::run::Preset::Demo);
    ddc_train::run::RunDir::create_fresh(&out, &other).unwrap();
    let args = [
        "train",
        "--data",
        s(&cap),
        "--out",
        s(&out),
        "--config",
        s(&config),
    ];
    // The cube's skeleton has no root translation, so this start fails too, but only after
    // taking the folder over: no "already holds a run".
    let (_, _, stderr) = ddc(&args);
    assert!(!stderr.contains("already holds a run"), "{stderr}");
    let run = ddc_train::run::RunDir::open(&out).unwrap();
    assert_eq!(
        run.config().seed,
        5,
        "the retry's config replaced the failed one"
    );
    assert!(out.join("capture.fingerprint").is_file());
    // Once a checkpoint exists the run has started: a fresh start is refused.
    std::fs::create_dir_all(run.checkpoint_dir("eg").join("step_00000001")).unwrap();
    refused(
        dir.path(),
        &args,
        &[s(&out), "already holds a run; pass --resume"],
    );
}
