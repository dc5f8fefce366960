//! The evaluation of a run trained on a tiny studio capture (stages eg → light → delta): one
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
            assert!(r.psnr.is_none(), "{r:?}");
            match method {
                Method::Static => {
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
