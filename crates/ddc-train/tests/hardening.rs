//! Malformed captures and run folders: each case writes the hand-made capture of
//! `capture_common`, breaks one thing, runs the whole-capture check (or the run-folder call),
//! and asserts the error kind, the file and field it names, and that nothing was written.
//! Cases named `regression_…` were accepted before (the loader only looked at what one stage
//! loads, so a broken held-out camera or test motion surfaced hours into a run, or never).

mod capture_common;

use capture_common::{cameras, tempdir, write_capture, TempDir, H, MANIFEST, W};
use ddc_core::ErrorKind;
use ddc_formats::capture::CaptureLayoutError;
use ddc_formats::skeletool::{write_calibration, write_motion};
use ddc_render::Image;
use ddc_testkit::files::snapshot;
use ddc_train::capture::{check_capture, CaptureError, CheckOptions};
use ddc_train::run::{
    newest_intact_checkpoint, seal_checkpoint, verify_checkpoint, Preset, RunDir, TrainConfig,
    TrainError,
};
use std::path::{Path, PathBuf};

/// The capture with `edit` applied, checked (decoding when `decode`): the error, and the
/// folder. Asserts that the check wrote nothing.
#[track_caller]
fn broken(decode: bool, edit: impl FnOnce(&Path)) -> (CaptureError, TempDir) {
    let dir = tempdir();
    write_capture(dir.path(), true);
    edit(dir.path());
    let before = snapshot(dir.path());
    let options = CheckOptions {
        decode,
        ..CheckOptions::default()
    };
    let e = check_capture(dir.path(), &options).expect_err("a broken capture passed the check");
    println!("{e}");
    assert_eq!(
        snapshot(dir.path()),
        before,
        "the check wrote into the capture"
    );
    (e, dir)
}

/// Asserts an input error of `kind` naming `root/file` and `field`.
#[track_caller]
fn want(e: &CaptureError, root: &Path, kind: ErrorKind, file: &str, field: &str) {
    match e {
        CaptureError::Input(i) => {
            assert!(
                i.kind == kind && i.file == root.join(file) && i.field == field,
                "want {kind:?} in {file} field `{field}`, got: {i}"
            );
            assert!(!i.message.is_empty(), "{i}");
        }
        other => panic!("want {kind:?} in {file} field `{field}`, got: {other}"),
    }
}

/// Asserts a manifest error naming `capture.toml` and `field`.
#[track_caller]
fn want_manifest(e: &CaptureError, root: &Path, field: &str) {
    match e {
        CaptureError::Layout(CaptureLayoutError::Manifest { path, message }) => {
            assert_eq!(path, &root.join("capture.toml"), "{e}");
            assert!(
                message.contains(&format!("`{field}`")),
                "want `{field}`: {e}"
            );
        }
        other => panic!("want a manifest error in `{field}`, got: {other}"),
    }
}

fn view(dir: &str, c: usize, f: i64) -> String {
    format!("{dir}/cam{c}/image_c_cam{c}_f_{f}.png")
}

#[test]
fn a_sound_capture_passes_and_the_report_counts_it() {
    let dir = tempdir();
    write_capture(dir.path(), true);
    let before = snapshot(dir.path());
    let r = check_capture(dir.path(), &CheckOptions::default()).expect("sound capture");
    assert_eq!(
        (
            r.cameras,
            r.split_cameras,
            r.size,
            r.dofs,
            r.motions,
            r.frames,
            r.views
        ),
        (3, (2, 1), (W, H), 1, 2, 5, 15)
    );
    assert_eq!(r.decoded, 0);
    let decoded = CheckOptions {
        decode: true,
        ..CheckOptions::default()
    };
    assert_eq!(check_capture(dir.path(), &decoded).unwrap().decoded, 30);
    assert!(r.lines()[0].ends_with(": ok"), "{:?}", r.lines());
    assert_eq!(
        snapshot(dir.path()),
        before,
        "the check wrote into the capture"
    );
}

#[test]
fn regression_duplicate_camera_names_refused() {
    let (e, d) = broken(false, |root| {
        let mut cams = cameras();
        cams[2].name = "cam0".into();
        write_calibration(&root.join("cameras.calibration"), &cams).unwrap();
    });
    want(
        &e,
        d.path(),
        ErrorKind::InvalidValue,
        "cameras.calibration",
        "name",
    );
}

#[test]
fn regression_wrong_dof_count_refused() {
    let (e, d) = broken(false, |root| {
        let m = ddc_core::Motion {
            fps: 25.0,
            frame_ids: vec![3, 4],
            frames: vec![vec![0.0, 1.0]; 2],
            dof_names: Vec::new(),
        };
        write_motion(&root.join("motions/spin.motion"), &m).unwrap();
    });
    want(
        &e,
        d.path(),
        ErrorKind::CountMismatch,
        "motions/spin.motion",
        "dofs",
    );
}

#[test]
fn regression_image_size_disagreeing_with_the_calibration_refused() {
    let (e, d) = broken(false, |root| {
        let small = Image::from_fn(W / 2, H, |_, _| [0.5f32; 3]);
        ddc_render::io::write_rgb_png(&root.join(view("images", 2, 4)), &small).unwrap();
    });
    want(
        &e,
        d.path(),
        ErrorKind::InvalidValue,
        &view("images", 2, 4),
        "size",
    );
}

#[test]
fn regression_mask_size_mismatch_refused() {
    let (e, d) = broken(false, |root| {
        let m = Image::from_fn(W, H - 4, |x, _| x > 4);
        ddc_render::io::write_mask_png(&root.join(view("foregroundSegmentation", 1, 3)), &m)
            .unwrap();
    });
    want(
        &e,
        d.path(),
        ErrorKind::InvalidValue,
        &view("foregroundSegmentation", 1, 3),
        "size",
    );
}

#[test]
fn regression_all_empty_masks_refused() {
    let (e, d) = broken(false, |root| {
        let empty = Image::from_fn(W, H, |_, _| false);
        for f in 0..5 {
            let p = root.join(view("foregroundSegmentation", 2, f));
            ddc_render::io::write_mask_png(&p, &empty).unwrap();
        }
    });
    want(
        &e,
        d.path(),
        ErrorKind::InvalidValue,
        "foregroundSegmentation/cam2",
        "mask",
    );
}

/// A view of a *test* motion on a held-out camera: training never opens it.
#[test]
fn regression_missing_frame_of_a_held_out_view_refused() {
    let (e, d) = broken(false, |root| {
        std::fs::remove_file(root.join(view("images", 2, 3))).unwrap();
    });
    want(
        &e,
        d.path(),
        ErrorKind::MissingFile,
        &view("images", 2, 3),
        "image",
    );
}

#[test]
fn regression_missing_mask_folder_of_a_camera_refused() {
    let (e, d) = broken(false, |root| {
        std::fs::remove_dir_all(root.join("foregroundSegmentation/cam2")).unwrap();
    });
    want(
        &e,
        d.path(),
        ErrorKind::MissingFile,
        "foregroundSegmentation/cam2",
        "camera",
    );
}

#[test]
fn regression_missing_frame_range_refused() {
    // The manifest promises frames 3..6 of `spin`; its file holds 3..5.
    let (e, d) = broken(false, |root| {
        let text = MANIFEST.replace("frames = 5", "frames = 6").replace(
            "first_frame = 3\nframe_count = 2",
            "first_frame = 3\nframe_count = 3",
        );
        std::fs::write(root.join("capture.toml"), text).unwrap();
    });
    want_manifest(&e, d.path(), "motions[1].frame_count");
}

#[test]
fn regression_camera_listed_beyond_the_calibration_refused() {
    let (e, d) = broken(false, |root| {
        let text = MANIFEST.replace("test_cameras = [2]", "test_cameras = [2, 7]");
        std::fs::write(root.join("capture.toml"), text).unwrap();
    });
    want_manifest(&e, d.path(), "test_cameras");
}

#[test]
fn regression_camera_size_disagreeing_with_the_manifest_refused() {
    let (e, d) = broken(false, |root| {
        let mut cams = cameras();
        cams[1].width = 64;
        write_calibration(&root.join("cameras.calibration"), &cams).unwrap();
    });
    want(
        &e,
        d.path(),
        ErrorKind::InvalidValue,
        "cameras.calibration",
        "size",
    );
}

#[test]
fn corrupt_image_body_passes_headers_and_fails_the_full_decode() {
    let edit = |root: &Path| {
        let p = root.join(view("images", 1, 2));
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 20]).unwrap();
    };
    let dir = tempdir();
    write_capture(dir.path(), true);
    edit(dir.path());
    check_capture(dir.path(), &CheckOptions::default()).expect("headers are sound");
    let (e, d) = broken(true, edit);
    want(
        &e,
        d.path(),
        ErrorKind::BadHeader,
        &view("images", 1, 2),
        "image",
    );
}

#[test]
fn regression_character_naming_ground_truth_refused_by_the_check() {
    let (e, d) = broken(false, |root| {
        let p = root.join("character/actor.character");
        let text = std::fs::read_to_string(&p).unwrap();
        let text = text.replace("actor.skin", "../groundTruth/actor.skin");
        std::fs::write(&p, text).unwrap();
    });
    assert!(e.is_ground_truth(), "{e}");
    drop(d);
}

#[test]
fn regression_character_naming_a_file_outside_the_capture_refused_unless_allowed() {
    let outside = tempdir();
    let edit = |root: &Path| {
        let p = root.join("character/actor.character");
        std::fs::copy(
            root.join("character/actor.skin"),
            outside.path().join("actor.skin"),
        )
        .unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let skin = outside.path().join("actor.skin");
        let text = text.replace("actor.skin", &skin.display().to_string());
        std::fs::write(&p, text).unwrap();
    };
    let (e, d) = broken(false, edit);
    match &e {
        CaptureError::Layout(CaptureLayoutError::OutsideCapture { path, named_by }) => {
            assert!(path.ends_with("actor.skin"), "{e}");
            assert_eq!(named_by, &d.path().join("character/actor.character"), "{e}");
        }
        other => panic!("want OutsideCapture, got {other}"),
    }
    let allow = CheckOptions {
        allow_outside_capture: true,
        ..CheckOptions::default()
    };
    check_capture(d.path(), &allow).expect("allowed outside");
}

// ---- Run folders ----------------------------------------------------------------------------

fn tiny() -> TrainConfig {
    TrainConfig::preset(Preset::Tiny)
}

#[test]
fn regression_failed_start_can_be_retried_without_resume() {
    let dir = tempdir();
    let root = dir.path().join("run");
    RunDir::create_fresh(&root, &tiny()).unwrap();
    // The first start failed before a checkpoint: a retry, even with another config, works.
    let mut other = tiny();
    other.seed = 9;
    let run = RunDir::create_fresh(&root, &other).expect("retry of a failed start");
    assert_eq!(RunDir::open(&root).unwrap().config().seed, 9);
    assert!(!run.is_started().unwrap());
    // Once a checkpoint exists the run has started: a fresh start is refused.
    std::fs::create_dir_all(run.checkpoint_dir("eg").join("step_00000001")).unwrap();
    let before = snapshot(dir.path());
    match RunDir::create_fresh(&root, &tiny()) {
        Err(TrainError::RunExists(p)) => assert_eq!(p, root),
        other => panic!("want RunExists, got {other:?}"),
    }
    assert_eq!(snapshot(dir.path()), before, "a refused start wrote");
}

#[test]
fn regression_resume_onto_another_capture_refused() {
    let (a, b) = (tempdir(), tempdir());
    write_capture(a.path(), true);
    write_capture(b.path(), true);
    let mut cams = cameras();
    cams[0].extrinsic.w_axis.x += 0.1;
    write_calibration(&b.path().join("cameras.calibration"), &cams).unwrap();
    let dir = tempdir();
    let run = RunDir::create_fresh(&dir.path().join("run"), &tiny()).unwrap();
    run.record_capture(a.path()).unwrap();
    run.check_capture(a.path()).expect("the run's own capture");
    let before = snapshot(dir.path());
    match run.check_capture(b.path()) {
        Err(TrainError::CaptureMismatch {
            capture,
            expected,
            found,
            ..
        }) => {
            assert_eq!(capture, b.path());
            assert_ne!(expected, found);
        }
        other => panic!("want CaptureMismatch, got {other:?}"),
    }
    assert_eq!(snapshot(dir.path()), before, "a refused resume wrote");
    // A copy of the run's capture elsewhere is the same capture.
    let c = tempdir();
    write_capture(c.path(), true);
    run.check_capture(c.path())
        .expect("same manifest and calibration");
}

#[test]
fn regression_stale_temporary_files_of_a_killed_run_are_removed() {
    let dir = tempdir();
    let run = RunDir::create_fresh(&dir.path().join("run"), &tiny()).unwrap();
    let dead = 4_294_967_000u32; // above any pid_max
    let me = std::process::id();
    let ck = run.checkpoint_dir("eg");
    let stale = [
        ck.join(format!(".tmp_step_00000010_{dead}")),
        run.root().join(format!(".metrics.jsonl.{dead}.0.tmp")),
        run.root().join(format!("plots/.eg.png.{dead}.3.tmp")),
    ];
    let live = [
        ck.join(format!(".tmp_step_00000012_{me}")),
        run.root().join(format!(".config.toml.{me}.0.tmp")),
        ck.join("step_00000008"),
    ];
    std::fs::create_dir_all(&stale[0]).unwrap();
    std::fs::write(stale[0].join("egnet.bpk"), b"half").unwrap();
    std::fs::create_dir_all(run.root().join("plots")).unwrap();
    std::fs::write(&stale[1], b"half").unwrap();
    std::fs::write(&stale[2], b"half").unwrap();
    std::fs::create_dir_all(&live[0]).unwrap();
    std::fs::write(&live[1], b"mine").unwrap();
    std::fs::create_dir_all(&live[2]).unwrap();
    let mut removed = run.clean_stale().unwrap();
    removed.sort();
    let mut want: Vec<PathBuf> = stale.to_vec();
    want.sort();
    assert_eq!(removed, want);
    for p in &stale {
        assert!(!p.exists(), "{} left", p.display());
    }
    for p in &live {
        assert!(p.exists(), "{} removed", p.display());
    }
}

/// Two checkpoints of a fake stage, both sealed: `(stage folder, [older, newer])`.
fn two_checkpoints(root: &Path) -> (PathBuf, [PathBuf; 2]) {
    let stage = root.join("checkpoints/eg");
    let dirs = [stage.join("step_00000002"), stage.join("step_00000004")];
    for (i, d) in dirs.iter().enumerate() {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("egnet.bpk"), vec![i as u8 + 1; 1000 + i]).unwrap();
        std::fs::write(d.join("egnet-steps.txt"), format!("{}", 2 * i + 2)).unwrap();
        seal_checkpoint(d).unwrap();
        verify_checkpoint(d).expect("fresh seal");
    }
    (stage, dirs)
}

#[test]
fn regression_corrupt_newest_checkpoint_falls_back_to_the_newest_intact_one() {
    type Damage = fn(&Path);
    let damages: [(&str, Damage); 4] = [
        ("one byte flipped", |d| {
            let p = d.join("egnet.bpk");
            let mut b = std::fs::read(&p).unwrap();
            b[500] ^= 0x40;
            std::fs::write(&p, b).unwrap();
        }),
        ("truncated", |d| {
            let p = d.join("egnet.bpk");
            let b = std::fs::read(&p).unwrap();
            std::fs::write(&p, &b[..b.len() / 2]).unwrap();
        }),
        ("file deleted", |d| {
            std::fs::remove_file(d.join("egnet-steps.txt")).unwrap();
        }),
        ("seal garbled", |d| {
            std::fs::write(d.join("checkpoint.sum"), "garbage").unwrap();
        }),
    ];
    for (what, damage) in damages {
        let dir = tempdir();
        let (stage, [older, newer]) = two_checkpoints(dir.path());
        assert_eq!(
            newest_intact_checkpoint(&stage).unwrap(),
            Some((4, newer.clone()))
        );
        damage(&newer);
        assert!(verify_checkpoint(&newer).is_err(), "{what}: not detected");
        assert_eq!(
            newest_intact_checkpoint(&stage).unwrap(),
            Some((2, older)),
            "{what}"
        );
    }
}

#[test]
fn checkpoints_without_a_seal_count_as_intact() {
    let dir = tempdir();
    let (stage, [_, newer]) = two_checkpoints(dir.path());
    std::fs::remove_file(newer.join("checkpoint.sum")).unwrap();
    assert_eq!(newest_intact_checkpoint(&stage).unwrap(), Some((4, newer)));
}
