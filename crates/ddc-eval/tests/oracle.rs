//! The `graph-fit` and `window-oracle` diagnostics on a run trained briefly on a tiny studio
//! capture: the graph fitted to the ground truth represents it better than skinning does, a
//! known graph deformation of the studio character is recovered, and on the test motions the
//! window oracle does not beat the fits it learned from.

use ddc_character::{Deformation, Skinning};
use ddc_core::glam::Vec3;
use ddc_eval::{
    evaluate_with, EvalRow, GraphFitOptions, GraphFitter, Method, Oracle, OracleOptions,
};
use ddc_train::capture::{MotionSplit, Split};
use ddc_train::pipeline::{open_training_capture, trainer, StageProgress};
use ddc_train::run::{Preset, RunDir, TrainConfig};

fn config() -> TrainConfig {
    let mut c = TrainConfig::preset(Preset::Tiny);
    c.seed = 3;
    c.egnet.iterations = 4;
    c
}

fn row(rows: &[EvalRow], method: Method, motions: MotionSplit, cameras: Split) -> &EvalRow {
    rows.iter()
        .find(|r| r.method == method && r.split.motions == motions && r.split.cameras == cameras)
        .unwrap_or_else(|| panic!("no {method:?} row for {motions:?}/{cameras:?}"))
}

#[test]
fn graph_fit_bounds_the_window_oracle_on_test_motions() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("capture");
    ddc_studio::synth(ddc_studio::Preset::Tiny, 2, &data, false, &|_| {}).unwrap();
    let run = RunDir::create(&dir.path().join("run"), &config()).unwrap();
    let (train, _) = trainer("eg", run.config()).unwrap();
    train(&data, &run, &mut |_: &StageProgress| {}).unwrap();

    // The studio character deformed by known graph parameters is fitted back to ≈ 0.
    let capture = open_training_capture(&data, &run).unwrap();
    let character = capture
        .load_character(&ddc_character::load::LoadOptions::default())
        .unwrap();
    let (a, t): (Vec<Vec3>, Vec<Vec3>) = character
        .graph
        .positions
        .iter()
        .map(|g| {
            (
                Vec3::new(0.3 * (5.0 * g.y).sin(), 0.2 * (3.0 * g.x).cos(), 0.25 * g.z),
                Vec3::new(0.02 * (4.0 * g.y).cos(), 0.01, -0.015 * g.x),
            )
        })
        .unzip();
    let dofs = &capture.motions()[0].motion.frames[7];
    let known = character
        .pose_deformed(
            dofs,
            Vec3::ZERO,
            &Deformation {
                rotations: &a,
                translations: &t,
                displacements: &[],
            },
            Skinning::Dqs,
        )
        .unwrap();
    let fitter = GraphFitter::new(&character, GraphFitOptions::default()).unwrap();
    let fit = fitter.fit(dofs, &known).unwrap();
    let posed = fitter.pose(dofs, &fit).unwrap();
    for (i, (p, q)) in posed.iter().zip(&known).enumerate() {
        assert!(
            p.distance(*q) < 2e-4,
            "vertex {i}: fitted {p}, known {q}, off by {} m",
            p.distance(*q)
        );
    }

    let options = OracleOptions {
        steps: 200,
        ..OracleOptions::default()
    };
    let mut calls = 0;
    let oracle = Oracle::build(&data, &run, &options, &mut |_| calls += 1).unwrap();
    let s = oracle.summary();
    assert!(calls as u64 >= options.steps, "{calls} progress calls");
    assert!(
        s.train_frames > 0 && s.fitted_frames > s.train_frames,
        "{s:?}"
    );
    assert!(s.fit_rms_mm.is_finite() && s.fit_rms_mm < 20.0, "{s:?}");
    // The loss went down over the (short) schedule: the last quarter of the curve below the
    // first.
    let quarter = |c: &[(u64, f64)]| c.iter().map(|x| x.1).sum::<f64>() / c.len() as f64;
    let (first, last) = (quarter(&s.curve[..5]), quarter(&s.curve[15..]));
    assert!(
        last < first,
        "window oracle RMS {first} → {last} mm: {:?}",
        s.curve
    );
    // The exported network (standardisation folded into its first layer) computes what was
    // trained.
    assert!(
        s.fold_max_abs < 1e-4,
        "folding changed the output by {}",
        s.fold_max_abs
    );
    let (train_rms, test_rms) = (
        s.train_window_rms_mm.unwrap(),
        s.test_window_rms_mm.unwrap(),
    );
    assert!(
        train_rms.is_finite() && test_rms.is_finite() && train_rms < first,
        "window oracle RMS to the fits: train {train_rms}, test {test_rms}, first steps {first}"
    );

    let rows = evaluate_with(&data, &run, 6, Some(&oracle)).unwrap();
    // regression: the evaluation posed the oracle with the default (world-axes) inputs while it
    // was trained on the run's heading-relative ones. Per vertex |p − gt| ≤ |p − fit| +
    // |fit − gt|, so on the training motions its mean error is within its RMS to the fits plus
    // the fits' RMS (a margin for the frames evaluated being a subset).
    let oracle_err = row(
        &rows,
        Method::WindowOracle,
        MotionSplit::Train,
        Split::Train,
    )
    .vertex_err_mm
    .unwrap()
    .mean;
    let bound = 1.5 * (train_rms + s.fit_rms_mm);
    assert!(
        oracle_err <= bound,
        "regression_oracle_posed_with_the_runs_inputs: mean error {oracle_err} mm on the \
         training motions, bound {bound} (RMS to the fits {train_rms}, fits {})",
        s.fit_rms_mm
    );
    for motions in [MotionSplit::Train, MotionSplit::Test] {
        for cameras in [Split::Train, Split::Test] {
            let at = |m| row(&rows, m, motions, cameras);
            let (fit, win, skin) = (
                at(Method::GraphFit),
                at(Method::WindowOracle),
                at(Method::Skinning),
            );
            for r in [fit, win] {
                assert!(r.amviou.is_some() && r.gap_ratio.is_some(), "{r:?}");
                assert!(r.vertex_err_mm.is_some() && r.p2s_mm.is_some(), "{r:?}");
                assert!(r.accel_err_mm.is_some() && r.views > 0, "{r:?}");
            }
            // The fit represents the ground truth better than skinning.
            let (fv, sv) = (fit.vertex_err_mm.unwrap(), skin.vertex_err_mm.unwrap());
            assert!(
                fv.mean < sv.mean,
                "{motions:?}: fit {fv:?}, skinning {sv:?}"
            );
            assert!(
                fit.amviou >= skin.amviou,
                "{motions:?}/{cameras:?}: graph-fit {:?}, skinning {:?}",
                fit.amviou,
                skin.amviou
            );
            if motions == MotionSplit::Test {
                assert!(
                    fit.amviou >= win.amviou,
                    "{cameras:?}: graph-fit {:?} below window-oracle {:?}",
                    fit.amviou,
                    win.amviou
                );
            }
        }
    }
    // Without the oracle, no such rows.
    let plain = evaluate_with(&data, &run, 6, None).unwrap();
    assert!(plain
        .iter()
        .all(|r| !matches!(r.method, Method::GraphFit | Method::WindowOracle)));
}
