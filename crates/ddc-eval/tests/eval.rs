//! The evaluation of a run trained on a tiny studio capture (stages eg → light → delta → tex): one
//! row per method and split, texture metrics where a method has them, the ground truth's own
//! row, and vertex, point-to-surface and acceleration errors against the studio's ground truth
//! (with a garment / body split) that depend only on the motion split.

use ddc_eval::{evaluate, Method};
use ddc_train::pipeline::{trainer, StageProgress, STAGES};
use ddc_train::run::{Preset, RunDir, TrainConfig};

fn config() -> TrainConfig {
    let mut c = TrainConfig::preset(Preset::Tiny);
    c.seed = 5;
    c.egnet.iterations = 4;
    c.lighting.iterations = 6;
    c.deltanet.iterations = 6;
    c.texnet.iterations = 3;
    c
}

#[test]
fn evaluation_rows_against_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("capture");
    ddc_studio::synth(ddc_studio::Preset::Tiny, 2, &data, false, &|_| {}).unwrap();
    let run = RunDir::create(&dir.path().join("run"), &config()).unwrap();
    for stage in STAGES {
        let (train, _) = trainer(stage, run.config()).unwrap();
        train(&data, &run, &mut |_: &StageProgress| {}).unwrap();
    }

    let rows = evaluate(&data, &run, 4).unwrap();
    for method in Method::ALL {
        let of: Vec<_> = rows.iter().filter(|r| r.method == method).collect();
        if matches!(method, Method::GraphFit | Method::WindowOracle) {
            // Only with an oracle (`evaluate_with`, tests/oracle.rs).
            assert!(of.is_empty(), "{method:?}: {of:?}");
            continue;
        }
        assert_eq!(of.len(), 4, "{method:?}: one row per split");
        for r in of {
            let errors = [r.vertex_err_mm, r.p2s_mm, r.accel_err_mm];
            assert_eq!(r.psnr.is_some(), r.mse.is_some(), "{r:?}");
            assert_eq!(r.mse_inner.is_some(), r.mse.is_some(), "{r:?}");
            match method {
                Method::Static | Method::StaticLight | Method::Dynamic => {
                    assert!(r.amviou.is_none() && r.gap_ratio.is_none(), "{r:?}");
                    assert!(errors.iter().all(Option::is_none), "{r:?}");
                    assert!(r.mse.is_some() && r.ssim.is_some(), "{r:?}");
                }
                Method::Truth => {
                    let a = r.amviou.unwrap();
                    assert!(a > 50.0 && a <= 100.0, "{r:?}");
                    assert_eq!(r.gap_ratio, Some(0.0), "{r:?}");
                    // Its errors would be 0 by definition: reported as absent.
                    assert!(errors.iter().all(Option::is_none), "{r:?}");
                    assert!(r.mse.is_some() && r.ssim.is_some(), "{r:?}");
                }
                _ => {
                    let a = r.amviou.unwrap();
                    assert!(a > 50.0 && a <= 100.0, "{r:?}");
                    assert!(r.gap_ratio.is_some(), "{r:?}");
                    for (what, e) in ["vertex", "p2s", "accel"].iter().zip(errors) {
                        let e = e.unwrap_or_else(|| panic!("{what} missing: {r:?}"));
                        assert!(e.mean > 0.0 && e.mean < 200.0, "{what}: {e:?}");
                        assert!(e.p95 >= e.mean, "{what}: {e:?}");
                        // The studio character has a segmentation with a skirt.
                        let (g, b) = (e.garment.unwrap(), e.body.unwrap());
                        assert!(g.mean > 0.0 && b.mean > 0.0, "{what}: {e:?}");
                    }
                    assert_eq!(r.mse.is_some(), method != Method::Skinning, "{r:?}");
                }
            }
            if let Some(m) = r.mse {
                assert!(m.is_finite() && m > 0.0, "{r:?}");
                let s = r.ssim.unwrap();
                assert!(s > 0.0 && s <= 1.0, "{r:?}");
            }
        }
    }
    // `static+light` is the texture of `eg+delta`'s own row: the same numbers.
    for split in 0..4 {
        let nth = |m: Method| rows.iter().filter(|r| r.method == m).nth(split).unwrap();
        let (a, b) = (nth(Method::StaticLight), nth(Method::EgDelta));
        assert_eq!(
            (a.mse, a.mse_inner, a.ssim, a.psnr, a.views),
            (b.mse, b.mse_inner, b.ssim, b.psnr, b.views),
            "split {split}"
        );
        // Inside the silhouettes' intersection the outline's error is gone.
        assert!(a.mse_inner.unwrap() > 0.0, "{a:?}");
    }
    // The symmetric surface distance never exceeds the vertex-to-vertex one by much: each
    // vertex's distance bounds the distance to the other surface from there.
    for r in rows.iter().filter(|r| r.p2s_mm.is_some()) {
        let (p, v) = (r.p2s_mm.unwrap(), r.vertex_err_mm.unwrap());
        assert!(
            p.mean <= v.mean * 1.5 + 1.0,
            "{:?}: p2s {p:?} vertex {v:?}",
            r.method
        );
    }
    // The geometry errors depend only on the motion split.
    let err = |split: usize| {
        let r = rows
            .iter()
            .filter(|r| r.method == Method::EgDelta)
            .nth(split)
            .unwrap();
        (
            r.vertex_err_mm.unwrap(),
            r.p2s_mm.unwrap(),
            r.accel_err_mm.unwrap(),
        )
    };
    assert_eq!(err(0), err(1));
    assert_eq!(err(2), err(3));
}

/// A capture whose character names a file outside the capture, trained with
/// `allow_outside_capture`: before the fix the evaluation opened each split without the run's
/// flag, every open failed, and the failure was read as "no such split", so every per-split
/// row was silently lost. Without the flag the evaluation is refused, by name.
#[test]
fn regression_outside_capture_run_keeps_its_split_rows() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("capture");
    ddc_studio::synth(ddc_studio::Preset::Tiny, 2, &data, false, &|_| {}).unwrap();
    let outside = dir.path().join("elsewhere");
    std::fs::create_dir(&outside).unwrap();
    let skin = outside.join("actor.skin");
    std::fs::rename(data.join("character/actor.skin"), &skin).unwrap();
    let character = data.join("character/actor.character");
    let text = std::fs::read_to_string(&character).unwrap();
    assert!(text.contains("actor.skin"), "{text}");
    let text = text.replace("actor.skin", &skin.display().to_string());
    std::fs::write(&character, text).unwrap();

    let mut refused = config();
    refused.data.capture = data.display().to_string();
    let run = RunDir::create(&dir.path().join("refused"), &refused).unwrap();
    let e = evaluate(&data, &run, 8).expect_err("outside the capture without the flag");
    assert!(e.to_string().contains("actor.skin"), "{e}");

    let mut allowed = refused.clone();
    allowed.data.allow_outside_capture = true;
    let run = RunDir::create(&dir.path().join("allowed"), &allowed).unwrap();
    let rows = evaluate(&data, &run, 8).expect("allowed outside the capture");
    let skinning: Vec<_> = rows
        .iter()
        .filter(|r| r.method == Method::Skinning)
        .collect();
    assert_eq!(skinning.len(), 4, "one skinning row per split: {rows:?}");
    let truth = rows.iter().filter(|r| r.method == Method::Truth).count();
    assert_eq!(truth, 4, "one truth row per split: {rows:?}");
}
