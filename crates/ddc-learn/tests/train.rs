//! Training-run infrastructure with a tiny burn model (a line `y = w·x + b` fitted by Adam):
//! config presets and round trip, bit-identical resume after a graceful stop and after a
//! crash, skipped non-finite steps that are never checkpointed, atomic checkpoints, plots.

use burn::module::{Module, Param};
use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use ddc_learn::train::{
    list_checkpoints, run_stage, Control, NoProgress, Preset, Progress, RunDir, StageSpec,
    StepContext, StepLoss, StepReport, TrainConfig, TrainError,
};
use std::path::Path;

#[path = "capture_common/mod.rs"]
#[allow(unused_imports)]
mod capture_common;
use capture_common::tempdir;

#[derive(Module, Debug)]
struct Line {
    w: Param<Tensor<1>>,
    b: Param<Tensor<1>>,
}

fn device() -> Device {
    Device::flex().autodiff()
}

fn scalar(v: f32) -> Tensor<1> {
    Tensor::from_data(TensorData::new(vec![v], [1]), &device())
}

fn fresh() -> (Line, ModuleOptimizer) {
    let line = Line {
        w: Param::from_tensor(scalar(0.5)),
        b: Param::from_tensor(scalar(-0.25)),
    };
    (line, AdamConfig::new().init())
}

fn params(m: &Line) -> [u32; 2] {
    let v = |t: Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap()[0].to_bits();
    [v(m.w.val()), v(m.b.val())]
}

#[derive(Debug, thiserror::Error)]
#[error("simulated crash")]
struct Crash;

/// One step: 8 points x ~ U[0,1) from the stage RNG, target y = 2x + 1, MSE; `nan_at`
/// poisons one step's loss, `crash_at` fails one step.
fn step(
    m: &Line,
    ctx: &mut StepContext<'_>,
    nan_at: Option<u64>,
    crash_at: Option<u64>,
) -> Result<StepLoss, Crash> {
    if crash_at == Some(ctx.step) {
        return Err(Crash);
    }
    let xs: Vec<f32> = (0..8).map(|_| ctx.rng.unit_f32()).collect();
    let ys: Vec<f32> = xs.iter().map(|x| 2.0 * x + 1.0).collect();
    let x = Tensor::<1>::from_data(TensorData::new(xs, [8]), &device());
    let y = Tensor::<1>::from_data(TensorData::new(ys, [8]), &device());
    let pred = x * m.w.val() + m.b.val();
    let mut mse = (pred - y).powf_scalar(2.0).mean();
    if nan_at == Some(ctx.step) {
        mse = mse.mul_scalar(f32::NAN);
    }
    let v = mse.clone().into_scalar::<f32>() as f64;
    Ok(StepLoss {
        total: mse,
        terms: vec![("mse".into(), v)],
    })
}

fn spec(iterations: u64, every: u64) -> StageSpec {
    StageSpec {
        name: "line".into(),
        iterations,
        lr: 0.05,
        checkpoint_every: every,
        keep_checkpoints: 100,
        seed: 9,
    }
}

fn run_dir(root: &Path) -> RunDir {
    RunDir::create(root, &TrainConfig::preset(Preset::Tiny)).unwrap()
}

/// Losses of the stage's metrics, as bits.
fn losses(run: &RunDir) -> Vec<(u64, Option<u64>)> {
    run.stage_metrics("line")
        .unwrap()
        .iter()
        .map(|r| (r.step, r.loss.map(f64::to_bits)))
        .collect()
}

struct StopAfter(u64);
impl Progress for StopAfter {
    fn on_step(&mut self, r: &StepReport<'_>) -> Control {
        assert!(r.iters_per_sec > 0.0);
        if r.step == self.0 {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

#[test]
fn resume_after_stop_or_crash_is_bit_identical() {
    let (a, b, c) = (tempdir(), tempdir(), tempdir());
    // Uninterrupted.
    let ra = run_dir(a.path());
    let (m, o) = fresh();
    let full = run_stage(
        &ra,
        &spec(12, 4),
        m,
        o,
        |m, ctx| step(m, ctx, None, None),
        &mut NoProgress,
    )
    .unwrap();
    assert_eq!(
        (full.step, full.resumed_from, full.stopped),
        (12, None, false)
    );
    let want = losses(&ra);
    assert_eq!(want.len(), 12);
    assert!(
        want[11].1.map(f64::from_bits).unwrap() < want[0].1.map(f64::from_bits).unwrap(),
        "it learns"
    );
    // Stopped gracefully after step 6 (checkpointed there), then resumed from fresh objects.
    let rb = run_dir(b.path());
    let (m, o) = fresh();
    // keep 1: the checkpoint resumed from is pruned while its model is still in use.
    let keep1 = StageSpec {
        keep_checkpoints: 1,
        ..spec(12, 4)
    };
    let part = run_stage(
        &rb,
        &keep1,
        m,
        o,
        |m, ctx| step(m, ctx, None, None),
        &mut StopAfter(6),
    )
    .unwrap();
    assert_eq!((part.step, part.stopped), (6, true));
    let (m, o) = fresh();
    let rest = run_stage(
        &rb,
        &keep1,
        m,
        o,
        |m, ctx| step(m, ctx, None, None),
        &mut NoProgress,
    )
    .unwrap();
    assert_eq!((rest.step, rest.resumed_from), (12, Some(6)));
    assert_eq!(losses(&rb), want);
    assert_eq!(params(&rest.model), params(&full.model));
    // Crashed at step 7: the newest checkpoint is step 4; steps 5–6 are logged, re-run and
    // logged once.
    let rc = run_dir(c.path());
    let (m, o) = fresh();
    let r = run_stage(
        &rc,
        &spec(12, 4),
        m,
        o,
        |m, ctx| step(m, ctx, None, Some(7)),
        &mut NoProgress,
    );
    assert!(matches!(r, Err(TrainError::Step { step: 7, .. })));
    assert_eq!(losses(&rc).len(), 6);
    let steps: Vec<u64> = list_checkpoints(&rc.checkpoint_dir("line"))
        .unwrap()
        .iter()
        .map(|c| c.0)
        .collect();
    assert_eq!(steps, [4]);
    let (m, o) = fresh();
    let rest = run_stage(
        &rc,
        &spec(12, 4),
        m,
        o,
        |m, ctx| step(m, ctx, None, None),
        &mut NoProgress,
    )
    .unwrap();
    assert_eq!(rest.resumed_from, Some(4));
    assert_eq!(losses(&rc), want);
    assert_eq!(params(&rest.model), params(&full.model));
    // A finished stage returns at once with the final model.
    let (m, o) = fresh();
    let again = run_stage(
        &rc,
        &spec(12, 4),
        m,
        o,
        |_, _| -> Result<StepLoss, Crash> { Err(Crash) },
        &mut NoProgress,
    )
    .unwrap();
    assert_eq!((again.step, again.resumed_from), (12, Some(12)));
    assert_eq!(params(&again.model), params(&full.model));
    // The loss plot exists.
    let png = image::open(rc.plot_path("line")).unwrap();
    assert_eq!((png.width(), png.height()), (720, 420));
}

#[derive(Default)]
struct Warnings(Vec<String>);
impl Progress for Warnings {
    fn on_warning(&mut self, m: &str) {
        self.0.push(m.to_string());
    }
}

#[test]
fn non_finite_step_is_skipped_and_never_checkpointed() {
    let (a, b) = (tempdir(), tempdir());
    let ra = run_dir(a.path());
    let mut warn = Warnings::default();
    let (m, o) = fresh();
    let out = run_stage(
        &ra,
        &spec(6, 1),
        m,
        o,
        |m, ctx| step(m, ctx, Some(3), None),
        &mut warn,
    )
    .unwrap();
    assert_eq!(out.skipped, 1);
    assert_eq!(warn.0.len(), 1, "{:?}", warn.0);
    assert!(warn.0[0].contains("step 3"));
    let recs = ra.stage_metrics("line").unwrap();
    assert!(recs[2].skipped && recs[2].loss.is_none() && recs[2].losses["mse"].is_none());
    assert!(recs
        .iter()
        .enumerate()
        .all(|(i, r)| i == 2 || (!r.skipped && r.loss.is_some())));
    let steps: Vec<u64> = list_checkpoints(&ra.checkpoint_dir("line"))
        .unwrap()
        .iter()
        .map(|c| c.0)
        .collect();
    assert_eq!(steps, [1, 2, 4, 5, 6], "no checkpoint of the skipped step");
    // The skip changed nothing: the model after step 3 is the model after step 2, so a run
    // that draws step 3's batch and never trains on it matches step for step.
    let rb = run_dir(b.path());
    let (m, o) = fresh();
    let skip_once = |m: &Line, ctx: &mut StepContext<'_>| {
        let r = step(m, ctx, None, None);
        if ctx.step == 3 {
            r.map(|l| StepLoss {
                total: l.total.mul_scalar(f32::INFINITY),
                terms: l.terms,
            })
        } else {
            r
        }
    };
    let out_b = run_stage(&rb, &spec(6, 1), m, o, skip_once, &mut NoProgress).unwrap();
    assert_eq!(params(&out_b.model), params(&out.model));
    let la: Vec<_> = losses(&ra).into_iter().filter(|l| l.0 != 3).collect();
    let lb: Vec<_> = losses(&rb).into_iter().filter(|l| l.0 != 3).collect();
    assert_eq!(la, lb);
}

#[test]
fn checkpoints_are_pruned_and_complete() {
    let a = tempdir();
    let ra = run_dir(a.path());
    let (m, o) = fresh();
    let s = StageSpec {
        keep_checkpoints: 2,
        ..spec(10, 2)
    };
    run_stage(
        &ra,
        &s,
        m,
        o,
        |m, ctx| step(m, ctx, None, None),
        &mut NoProgress,
    )
    .unwrap();
    let dir = ra.checkpoint_dir("line");
    let cks = list_checkpoints(&dir).unwrap();
    assert_eq!(cks.iter().map(|c| c.0).collect::<Vec<_>>(), [8, 10]);
    for (_, p) in &cks {
        for f in ["model.bpk", "optim.bpk", "state.json"] {
            assert!(p.join(f).is_file(), "{}", p.join(f).display());
        }
    }
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.iter().all(|n| n.starts_with("step_")),
        "no temporary folders: {names:?}"
    );
    let bad = StageSpec {
        name: "a/b".into(),
        ..spec(1, 1)
    };
    let (m, o) = fresh();
    assert!(run_stage(
        &ra,
        &bad,
        m,
        o,
        |m, ctx| step(m, ctx, None, None),
        &mut NoProgress
    )
    .is_err());
}

#[test]
fn config_presets_and_round_trip() {
    for p in [Preset::Tiny, Preset::Demo, Preset::Paper] {
        let c = TrainConfig::preset(p);
        c.validate().unwrap();
        let text = c.to_toml_string().unwrap();
        assert_eq!(TrainConfig::from_toml_str(&text).unwrap(), c, "{text}");
    }
    let paper = TrainConfig::preset(Preset::Paper);
    assert_eq!(paper.egnet.lr, 1e-4);
    assert_eq!(
        (paper.egnet.weights.silhouette, paper.egnet.weights.arap),
        (100.0, 1500.0)
    );
    let d = &paper.deltanet.weights;
    assert_eq!((d.chroma, d.silhouette, d.laplacian), (0.03775, 500.0, 1e5));
    assert_eq!(
        (paper.lighting.batch_size, paper.lighting.iterations),
        (4, 30_000)
    );
    assert_eq!(
        (
            paper.egnet.batch_size,
            paper.egnet.iterations,
            paper.deltanet.batch_size
        ),
        (40, 360_000, 8)
    );
    assert_eq!(paper.data.cameras_per_step, 40);
    // Overrides keep the rest of the preset; a missing preset key means demo.
    let c =
        TrainConfig::from_toml_str("preset = \"tiny\"\nseed = 4\n[egnet.weights]\narap = 7.0\n")
            .unwrap();
    let tiny = TrainConfig::preset(Preset::Tiny);
    assert_eq!(
        (c.seed, c.egnet.weights.arap, c.egnet.weights.silhouette),
        (4, 7.0, 100.0)
    );
    assert_eq!(
        (c.egnet.iterations, &c.deltanet),
        (tiny.egnet.iterations, &tiny.deltanet)
    );
    assert_eq!(
        TrainConfig::from_toml_str("").unwrap(),
        TrainConfig::preset(Preset::Demo)
    );
    for bad in [
        "preset = \"huge\"",
        "[egnet]\nitrations = 3",
        "[egnet]\nlr = -1.0",
        "[data]\nresolution = 0",
        "seed = [",
    ] {
        assert!(
            matches!(TrainConfig::from_toml_str(bad), Err(TrainError::Config(_))),
            "{bad}"
        );
    }
}

#[test]
fn run_folder_keeps_its_config() {
    let a = tempdir();
    let c = TrainConfig::preset(Preset::Tiny);
    RunDir::create(a.path(), &c).unwrap();
    assert_eq!(RunDir::open(a.path()).unwrap().config(), &c);
    assert_eq!(
        RunDir::create(a.path(), &c).unwrap().config(),
        &c,
        "same config: resume"
    );
    let other = TrainConfig { seed: 1, ..c };
    assert!(matches!(
        RunDir::create(a.path(), &other),
        Err(TrainError::ConfigMismatch(_))
    ));
}

#[test]
fn loss_plot_handles_empty_and_non_positive_series() {
    let a = tempdir();
    let p = a.path().join("x.png");
    ddc_learn::train::write_loss_plot(&p, "empty", &[]).unwrap();
    let s = vec![(
        "total".to_string(),
        vec![(1, 0.0), (2, f64::NAN), (3, 1e-3), (4, 5.0)],
    )];
    ddc_learn::train::write_loss_plot(&p, "egnet", &s).unwrap();
    assert!(image::open(&p).is_ok());
}
