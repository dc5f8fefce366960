//! The capture loader on a tiny hand-made capture: layout, cameras at training resolution,
//! motion windows, views and distance images, the on-disk distance cache, seeded sampling,
//! the DynaCap-style layout, and the ground-truth isolation.

mod capture_common;

use capture_common::{mask, tempdir, write_capture, H, MANIFEST, W};
use ddc_formats::capture::CaptureLayoutError;
use ddc_render::{dt, Image};
use ddc_train::capture::resample::{resample_mask, resample_rgb, training_size};
use ddc_train::capture::{
    Capture, CaptureError, LoadOptions, MotionSplit, Rng, Split, GROUND_TRUTH_DIR,
};
use std::path::Path;

fn opts(res: Option<u32>) -> LoadOptions {
    LoadOptions {
        resolution: res,
        ..LoadOptions::default()
    }
}

fn no_gt_path(cap: &Capture) {
    let approved = cap.guard().approved();
    assert!(!approved.is_empty());
    for p in approved {
        let s = p.to_string_lossy().to_ascii_lowercase();
        assert!(
            !s.contains("groundtruth"),
            "the loader touched {}",
            p.display()
        );
    }
}

#[test]
fn loads_training_frames_and_cameras_at_training_resolution() {
    let dir = tempdir();
    write_capture(dir.path(), true);
    let cap = Capture::open(dir.path(), &opts(Some(16))).expect("open");
    assert_eq!(cap.resolution(), (16, 12));
    assert_eq!(cap.cameras().len(), 2);
    assert_eq!(
        cap.cameras().iter().map(|c| c.index).collect::<Vec<_>>(),
        [0, 1]
    );
    let c = &cap.cameras()[0];
    assert_eq!((c.camera.width, c.camera.height), (16, 12));
    let (fx, fy, cx, cy, _) = c.camera.focal_center();
    assert_eq!((fx, fy, cx, cy), (15.0, 15.0, 8.0, 6.0));
    // Only the training motion's frames.
    let ids: Vec<i64> = cap.frames().iter().map(|f| f.frame_id).collect();
    assert_eq!(ids, [0, 1, 2]);
    assert_eq!(cap.motions().len(), 1);
    assert_eq!(cap.motions()[0].name, "walk");
    // Windows of 3 frames, the first frame repeated before the start.
    let w0 = cap.window(0).unwrap();
    assert_eq!(w0.frames, [0, 0, 0]);
    let w2 = cap.window(2).unwrap();
    assert_eq!(w2.frames, [0, 1, 2]);
    assert_eq!(w2.dofs, [vec![0.0], vec![0.1], vec![0.2]]);
    assert!(cap.window(3).is_err());
    // A view: downsampled image, mask and its contour distance.
    let v = cap.view(1, 2).unwrap();
    assert_eq!(
        (
            v.image.width,
            v.image.height,
            v.mask.width,
            v.distance.width
        ),
        (16, 12, 16, 16)
    );
    let want_mask = resample_mask(&mask(1, 2), 16, 12);
    assert_eq!(v.mask, want_mask);
    assert_eq!(v.distance, dt::contour_distance(&want_mask));
    let full = capture_common::image(1, 2);
    let want_img = resample_rgb(
        &ddc_render::io::read_rgb(&cap.image_path(1, 2).unwrap()).unwrap(),
        16,
        12,
    );
    assert_eq!(v.image, want_img);
    assert!((v.image.data[0][2] - full.data[0][2]).abs() < 1e-2);
    assert!(matches!(cap.view(2, 0), Err(CaptureError::Invalid(_))));
    // The character, through the guard.
    let ch = cap
        .load_character(&ddc_character::LoadOptions::default())
        .expect("character");
    assert_eq!(ch.vertex_count(), 8);
    no_gt_path(&cap);
}

#[test]
fn native_resolution_and_never_upsampled() {
    let dir = tempdir();
    write_capture(dir.path(), true);
    for res in [None, Some(32), Some(100)] {
        let cap = Capture::open(dir.path(), &opts(res)).unwrap();
        assert_eq!(cap.resolution(), (W, H));
        assert_eq!(cap.cameras()[0].camera, cap.cameras()[0].full);
    }
}

#[test]
fn test_split_only_on_request() {
    let dir = tempdir();
    write_capture(dir.path(), true);
    let o = LoadOptions {
        frames: MotionSplit::Test,
        cameras: Split::Test,
        ..opts(Some(16))
    };
    let cap = Capture::open(dir.path(), &o).unwrap();
    assert_eq!(
        cap.frames().iter().map(|f| f.frame_id).collect::<Vec<_>>(),
        [3, 4]
    );
    assert_eq!(
        cap.cameras().iter().map(|c| c.index).collect::<Vec<_>>(),
        [2]
    );
    let o = LoadOptions {
        frames: MotionSplit::Train,
        cameras: Split::Test,
        ..opts(None)
    };
    let cap = Capture::open(dir.path(), &o).unwrap();
    assert_eq!(cap.frames().len(), 3);
    assert_eq!(cap.cameras()[0].token, "cam2");
}

#[test]
fn ground_truth_is_never_opened() {
    let dir = tempdir();
    write_capture(dir.path(), true);
    let cap =
        Capture::open(dir.path(), &opts(Some(16))).expect("poisoned groundTruth must not matter");
    cap.prepare_distances(&|_, _| {}).unwrap();
    cap.load_character(&ddc_character::LoadOptions::default())
        .unwrap();
    no_gt_path(&cap);
    // Without a manifest, discovery lists the folder but never descends into groundTruth.
    std::fs::remove_file(dir.path().join("capture.toml")).unwrap();
    let cap = Capture::open(dir.path(), &opts(Some(16))).expect("DynaCap-style");
    cap.prepare_distances(&|_, _| {}).unwrap();
    no_gt_path(&cap);
}

#[test]
fn guard_rejects_ground_truth_paths() {
    let dir = tempdir();
    write_capture(dir.path(), true);
    let cap = Capture::open(dir.path(), &opts(None)).unwrap();
    let g = cap.guard();
    let root = dir.path();
    for p in [
        root.join(GROUND_TRUTH_DIR),
        root.join("groundTruth/walk.gtmesh"),
        root.join("images/../groundTruth/walk.gtmesh"),
        root.join("./groundTruth/./images/cam0/image_c_cam0_f_0.png"),
        root.join("GROUNDTRUTH/walk.gtmesh"),
        root.join("groundtruth/not_even_there.txt"),
    ] {
        assert!(
            matches!(g.check(&p), Err(CaptureLayoutError::GroundTruth(_))),
            "{} passed",
            p.display()
        );
        assert!(matches!(
            g.read(&p),
            Err(CaptureLayoutError::GroundTruth(_))
        ));
    }
    assert!(g
        .check(&root.join("images/cam0/image_c_cam0_f_0.png"))
        .is_ok());
    assert!(g.check(&root.join("groundTruthless.txt")).is_ok());
}

fn edit(path: &Path, from: &str, to: &str) {
    let s = std::fs::read_to_string(path).unwrap();
    assert!(s.contains(from), "{from} not in {}", path.display());
    std::fs::write(path, s.replace(from, to)).unwrap();
}

#[test]
fn files_pointing_into_ground_truth_are_refused() {
    // A manifest motion in groundTruth.
    let dir = tempdir();
    write_capture(dir.path(), true);
    edit(
        &dir.path().join("capture.toml"),
        "motions/walk.motion",
        "groundTruth/walk.motion",
    );
    assert!(matches!(
        Capture::open(dir.path(), &opts(None)),
        Err(CaptureError::Layout(CaptureLayoutError::GroundTruth(_)))
    ));
    // The calibration.
    std::fs::write(
        dir.path().join("capture.toml"),
        MANIFEST.replace(
            "\"cameras.calibration\"",
            "\"groundTruth/../groundTruth/cameras.calibration\"",
        ),
    )
    .unwrap();
    assert!(matches!(
        Capture::open(dir.path(), &opts(None)),
        Err(CaptureError::Layout(CaptureLayoutError::GroundTruth(_)))
    ));
    // A character whose mesh lives in groundTruth: refused before the OBJ reader runs.
    std::fs::write(dir.path().join("capture.toml"), MANIFEST).unwrap();
    let cap = Capture::open(dir.path(), &opts(None)).unwrap();
    edit(
        &dir.path().join("character/actor.character"),
        "actor.obj",
        "../groundTruth/actor.obj",
    );
    let r = cap.load_character(&ddc_character::LoadOptions::default());
    assert!(
        matches!(
            r,
            Err(CaptureError::Layout(CaptureLayoutError::GroundTruth(_)))
        ),
        "{r:?}"
    );
    // A graph OBJ there.
    let o = ddc_character::LoadOptions {
        graph_obj: Some(dir.path().join("groundTruth/actor.obj")),
        ..Default::default()
    };
    assert!(matches!(
        cap.load_character(&o),
        Err(CaptureError::Layout(CaptureLayoutError::GroundTruth(_)))
    ));
}

#[cfg(unix)]
#[test]
fn symlinked_camera_folder_into_ground_truth_is_refused() {
    let dir = tempdir();
    write_capture(dir.path(), true);
    let cam0 = dir.path().join("images/cam0");
    std::fs::remove_dir_all(&cam0).unwrap();
    std::os::unix::fs::symlink(dir.path().join("groundTruth/images/cam0"), &cam0).unwrap();
    assert!(matches!(
        Capture::open(dir.path(), &opts(None)),
        Err(CaptureError::Layout(CaptureLayoutError::GroundTruth(_)))
    ));
}

#[test]
fn distance_cache_is_reused_on_the_second_load() {
    let dir = tempdir();
    write_capture(dir.path(), true);
    let cache = tempdir();
    let o = LoadOptions {
        cache_dir: Some(cache.path().to_path_buf()),
        ..opts(Some(16))
    };
    let first = Capture::open(dir.path(), &o).unwrap();
    let s = first.prepare_distances(&|_, _| {}).unwrap();
    assert_eq!((s.computed, s.reused), (6, 0));
    let d_first = first.view(0, 1).unwrap().distance;
    let files = walk(cache.path());
    assert_eq!(files.len(), 6, "{files:?}");
    assert!(
        files
            .iter()
            .all(|f| f.extension().is_some_and(|e| e == "dt")),
        "no temporary files left"
    );
    let second = Capture::open(dir.path(), &o).unwrap();
    let s = second.prepare_distances(&|_, _| {}).unwrap();
    assert_eq!((s.computed, s.reused), (0, 6));
    assert_eq!(second.view(0, 1).unwrap().distance, d_first);
    // A changed mask (new size and time stamp) is recomputed; a corrupt entry too.
    let m = second.mask_path(0, 1).unwrap();
    let empty = Image::new(W, H, false);
    std::thread::sleep(std::time::Duration::from_millis(20));
    ddc_render::io::write_mask_png(&m, &empty).unwrap();
    let third = Capture::open(dir.path(), &o).unwrap();
    let v = third.view(0, 1).unwrap();
    assert!(v.distance.data.iter().all(|d| d.is_infinite()));
    assert_eq!(third.cache_stats().computed, 1);
    std::fs::write(&files[0], b"DDCDT001garbage").unwrap();
    let s = Capture::open(dir.path(), &o)
        .unwrap()
        .prepare_distances(&|_, _| {})
        .unwrap();
    assert_eq!((s.computed, s.reused), (1, 5));
    // The default cache lives inside the capture.
    let c = Capture::open(dir.path(), &opts(Some(16))).unwrap();
    c.view(0, 0).unwrap();
    assert!(dir
        .path()
        .join(".ddc-cache/distance/16x12/cam0/f_0.dt")
        .is_file());
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
}

#[test]
fn dynacap_layout_without_manifest_is_all_training() {
    let dir = tempdir();
    write_capture(dir.path(), false);
    let cap = Capture::open(dir.path(), &opts(None)).unwrap();
    assert!(cap.manifest().is_none());
    assert_eq!(cap.cameras().len(), 3);
    // Both motions, the character's rest pose (character/actor.motion) excluded.
    let mut ids: Vec<i64> = cap.frames().iter().map(|f| f.frame_id).collect();
    ids.sort();
    assert_eq!(ids, [0, 1, 2, 3, 4]);
    assert_eq!(cap.motions().len(), 2);
    let o = LoadOptions {
        frames: MotionSplit::Test,
        ..opts(None)
    };
    let r = Capture::open(dir.path(), &o);
    assert!(
        matches!(&r, Err(e) if e.is_no_such_split()),
        "a DynaCap-style capture has no test split: {r:?}"
    );
    // Two calibrations are ambiguous.
    std::fs::copy(
        dir.path().join("cameras.calibration"),
        dir.path().join("other.calibration"),
    )
    .unwrap();
    assert!(matches!(
        Capture::open(dir.path(), &opts(None)),
        Err(CaptureError::Layout(CaptureLayoutError::Layout { .. }))
    ));
}

#[test]
fn bad_inputs_are_typed_errors() {
    let dir = tempdir();
    write_capture(dir.path(), true);
    // Missing view file.
    std::fs::remove_file(dir.path().join("images/cam1/image_c_cam1_f_2.png")).unwrap();
    assert!(matches!(
        Capture::open(dir.path(), &opts(None)),
        Err(CaptureError::Input(_))
    ));
    let o = LoadOptions {
        verify_files: false,
        ..opts(None)
    };
    let cap = Capture::open(dir.path(), &o).unwrap();
    assert!(matches!(cap.view(1, 2), Err(CaptureError::Input(_))));
    // A corrupt PNG.
    std::fs::write(
        dir.path().join("images/cam0/image_c_cam0_f_0.png"),
        b"not a png",
    )
    .unwrap();
    assert!(matches!(cap.view(0, 0), Err(CaptureError::Input(_))));
    // Manifest: unknown format, frame count disagreeing with the motion file, a camera both
    // train and test, bad TOML.
    for (from, to) in [
        ("ddc-capture-1", "ddc-capture-9"),
        ("frame_count = 3", "frame_count = 4"),
        ("test_cameras = [2]", "test_cameras = [1]"),
        ("train_cameras = [0, 1]", "train_cameras = [0, 7]"),
        ("fps = 25.0", "fps = [[["),
    ] {
        std::fs::write(dir.path().join("capture.toml"), MANIFEST.replace(from, to)).unwrap();
        let r = Capture::open(dir.path(), &o);
        assert!(
            matches!(
                r,
                Err(CaptureError::Layout(
                    CaptureLayoutError::Manifest { .. } | CaptureLayoutError::Layout { .. }
                ))
            ),
            "{to}: {r:?}"
        );
    }
    assert!(Capture::open(&dir.path().join("nowhere"), &o).is_err());
}

#[test]
fn sampling_is_seeded_and_distinct() {
    let dir = tempdir();
    write_capture(dir.path(), false);
    let cap = Capture::open(dir.path(), &opts(None)).unwrap();
    let (mut a, mut b) = (Rng::new(5), Rng::new(5));
    for _ in 0..20 {
        let (x, y) = (
            cap.sample(&mut a, 4, 2).unwrap(),
            cap.sample(&mut b, 4, 2).unwrap(),
        );
        assert_eq!(x, y);
        let mut f = x.frames.clone();
        f.sort();
        f.dedup();
        assert_eq!(f.len(), 4);
        assert_eq!(x.cameras.len(), 2);
        assert!(x.cameras[0] < x.cameras[1] && x.cameras[1] < 3);
    }
    // More cameras than exist: all of them; a batch larger than the frames repeats some.
    let s = cap.sample(&mut a, 7, 40).unwrap();
    assert_eq!(s.cameras, [0, 1, 2]);
    assert_eq!(s.frames.len(), 7);
    assert!(cap.sample(&mut a, 0, 1).is_err());
    assert_ne!(Rng::new(1).next_u64(), Rng::new(2).next_u64());
}

#[test]
fn area_resampling() {
    assert_eq!(training_size(1285, 940, Some(512)), (512, 375));
    assert_eq!(training_size(940, 1285, Some(512)), (375, 512));
    assert_eq!(training_size(64, 64, None), (64, 64));
    let checker = Image::from_fn(4, 4, |x, y| [((x + y) % 2) as f32, 1.0, 0.0]);
    let half = resample_rgb(&checker, 2, 2);
    assert!(half
        .data
        .iter()
        .all(|p| (p[0] - 0.5).abs() < 1e-6 && (p[1] - 1.0).abs() < 1e-6));
    // 3 → 2: fractional footprints keep the mean.
    let ramp = Image::from_fn(3, 1, |x, _| [x as f32, 0.0, 0.0]);
    let r = resample_rgb(&ramp, 2, 1);
    assert!((r.data[0][0] - 1.0 / 3.0).abs() < 1e-6 && (r.data[1][0] - 5.0 / 3.0).abs() < 1e-6);
    let m = Image::from_fn(4, 4, |x, _| x < 2);
    assert_eq!(resample_mask(&m, 2, 2).data, [true, false, true, false]);
}

#[test]
fn windows_reach_into_the_previous_motion_of_a_take() {
    // Both motions training motions: walk (frames 0–2) then spin (3–4), one continuous take.
    let dir = tempdir();
    write_capture(dir.path(), true);
    let path = dir.path().join("capture.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.replace("split = \"test\"", "split = \"train\"")).unwrap();
    let cap = Capture::open(dir.path(), &opts(None)).unwrap();
    let ids: Vec<i64> = cap.frames().iter().map(|f| f.frame_id).collect();
    assert_eq!(ids, [0, 1, 2, 3, 4]);
    assert!(cap.continues(3), "spin's first frame follows walk's last");
    assert_eq!(cap.window(3).unwrap().frames, [1, 2, 3]);
    assert_eq!(cap.window(4).unwrap().frames, [2, 3, 4]);
    let w = cap.window(3).unwrap();
    assert_eq!(w.dofs[0], cap.motions()[0].motion.frames[1]);
    assert_eq!(w.dofs[2], cap.motions()[1].motion.frames[0]);
    // Without a manifest the files are listed by name (spin 3–4, then walk 0–2): walk's first
    // frame does not follow spin's last, so its window is padded.
    let dir = tempdir();
    write_capture(dir.path(), false);
    let cap = Capture::open(dir.path(), &opts(None)).unwrap();
    let ids: Vec<i64> = cap.frames().iter().map(|f| f.frame_id).collect();
    assert_eq!(ids, [3, 4, 0, 1, 2]);
    assert!(!cap.continues(2));
    assert_eq!(cap.window(2).unwrap().frames, [2, 2, 2]);
    assert_eq!(cap.window(4).unwrap().frames, [2, 3, 4]);
}
