//! Training-run infrastructure with a tiny burn model (a line `y = w·x + b` fitted by Adam)
//! driven by the one stage loop (`pipeline::stage_loop::run_loop`): bit-identical resume after
//! a shorter run and after a crash, non-finite steps that are logged, redrawn and never
//! checkpointed, divergence, checkpoint retention, the metrics lines; config presets and round
//! trip, the run folder, plots.

use burn::module::{Module, Param};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device, Tensor, TensorData};
use ddc_train::capture::Rng;
use ddc_train::pipeline::stage_loop::{
    name_salt, restore_latest, run_loop, LoopSpec, LoopStage, StageProgress, StepOutcome,
    MAX_RETRIES,
};
use ddc_train::pipeline::PipelineError;
use ddc_train::run::{list_checkpoints, Preset, RunDir, Schedule, TrainConfig, TrainError};
use ddc_train::stages::StageError;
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

const LR: f64 = 0.05;

/// A stage as the loop sees it: the line, its Adam state and its step count.
struct LineStage {
    model: Line,
    optim: ModuleOptimizer,
    steps: u64,
    lr: f64,
}

fn fresh() -> LineStage {
    LineStage {
        model: Line {
            w: Param::from_tensor(scalar(0.5)),
            b: Param::from_tensor(scalar(-0.25)),
        },
        optim: AdamConfig::new().init(),
        steps: 0,
        lr: LR,
    }
}

fn ckpt_err(path: &Path, e: impl std::fmt::Display) -> StageError {
    StageError::Checkpoint {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn read_bytes(path: &Path) -> Result<Bytes, StageError> {
    let v = std::fs::read(path).map_err(|e| ckpt_err(path, e))?;
    Ok(Bytes::from_bytes_vec(v))
}

impl LoopStage for LineStage {
    fn steps(&self) -> u64 {
        self.steps
    }

    fn set_learning_rate(&mut self, lr: f64) {
        self.lr = lr;
    }

    fn save(&self, dir: &Path) -> Result<(), StageError> {
        std::fs::create_dir_all(dir).map_err(|e| ckpt_err(dir, e))?;
        let model = dir.join("line.bpk");
        (self.model.clone().save_file(&model)).map_err(|e| ckpt_err(&model, e))?;
        let optim = dir.join("line-adam.bpk");
        self.optim.save(&optim).map_err(|e| ckpt_err(&optim, e))?;
        let steps = dir.join("line-steps.txt");
        std::fs::write(&steps, self.steps.to_string()).map_err(|e| ckpt_err(&steps, e))
    }
}

/// Restores what `save` wrote, reading every file into memory (the folder may be pruned
/// while the restored stage trains on).
fn load(mut stage: LineStage, dir: &Path) -> Result<LineStage, StageError> {
    let model = dir.join("line.bpk");
    let record = ModuleRecord::from_bytes(read_bytes(&model)?).map_err(|e| ckpt_err(&model, e))?;
    stage.model = (stage.model.try_load_record(record)).map_err(|e| ckpt_err(&model, e))?;
    let optim = dir.join("line-adam.bpk");
    stage.optim = (stage.optim.from_bytes(read_bytes(&optim)?)).map_err(|e| ckpt_err(&optim, e))?;
    let steps = dir.join("line-steps.txt");
    let text = std::fs::read_to_string(&steps).map_err(|e| ckpt_err(&steps, e))?;
    stage.steps = text.trim().parse().map_err(|e| ckpt_err(&steps, e))?;
    Ok(stage)
}

/// The line's parameters, as bits.
fn params(m: &Line) -> [u32; 2] {
    let v = |t: Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap()[0].to_bits();
    [v(m.w.val()), v(m.b.val())]
}

/// What a step function does at a given call: train, report a non-finite loss (no update),
/// or fail.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Call {
    Train,
    NonFinite,
    Crash,
}

/// One step: 8 points x ~ U[0,1) from the loop's RNG, target y = 2x + 1, MSE, one Adam step.
/// A non-finite loss is reported as the stages report it, before any update.
fn step(stage: &mut LineStage, rng: &mut Rng, call: Call) -> Result<StepOutcome, PipelineError> {
    if call == Call::Crash {
        return Err(PipelineError::Invalid("simulated crash".into()));
    }
    let xs: Vec<f32> = (0..8).map(|_| rng.unit_f32()).collect();
    let ys: Vec<f32> = xs.iter().map(|x| 2.0 * x + 1.0).collect();
    let x = Tensor::<1>::from_data(TensorData::new(xs, [8]), &device());
    let y = Tensor::<1>::from_data(TensorData::new(ys, [8]), &device());
    let pred = x * stage.model.w.val() + stage.model.b.val();
    let mut mse = (pred - y).powf_scalar(2.0).mean();
    if call == Call::NonFinite {
        mse = mse.mul_scalar(f32::NAN);
    }
    let total = mse.clone().into_scalar::<f32>();
    if !total.is_finite() {
        return Err(StageError::Batch(format!("non-finite loss {total}; not updating")).into());
    }
    let grads = GradientsParams::from_grads(mse.backward(), &stage.model);
    stage.model = stage.optim.step(stage.lr, stage.model.clone(), grads);
    stage.steps += 1;
    Ok(StepOutcome {
        total,
        terms: vec![("mse", total)],
    })
}

fn spec(iterations: u64) -> LoopSpec {
    LoopSpec {
        name: "line",
        iterations,
        lr: LR,
        lr_final_fraction: 1.0,
        salt: name_salt("line"),
    }
}

/// [`spec`] with the rate decayed to 0.1 LR over the stage.
fn decayed(iterations: u64) -> LoopSpec {
    LoopSpec {
        lr_final_fraction: 0.1,
        ..spec(iterations)
    }
}

/// A run folder whose config checkpoints every `every` steps and keeps `keep`.
fn run_dir(root: &Path, every: u64, keep: usize) -> RunDir {
    let mut c = TrainConfig::preset(Preset::Tiny);
    c.seed = 9;
    c.checkpoints.every = every;
    c.checkpoints.keep = keep;
    RunDir::create(root, &c).unwrap()
}

/// The stage restored from the run's newest checkpoint (fresh without one).
fn restored(run: &RunDir) -> LineStage {
    restore_latest(fresh(), run, "line", load).unwrap()
}

/// Runs the stage to `iterations`, the step function deciding per (step, call of that step).
fn train(
    run: &RunDir,
    stage: &mut LineStage,
    iterations: u64,
    call: impl FnMut(u64, u64) -> Call,
) -> Result<ddc_train::pipeline::StageSummary, PipelineError> {
    train_spec(run, stage, spec(iterations), call)
}

/// [`train`] on any schedule.
fn train_spec(
    run: &RunDir,
    stage: &mut LineStage,
    spec: LoopSpec,
    mut call: impl FnMut(u64, u64) -> Call,
) -> Result<ddc_train::pipeline::StageSummary, PipelineError> {
    let mut calls = std::collections::BTreeMap::<u64, u64>::new();
    run_loop(
        run,
        spec,
        stage,
        |s, rng| {
            let step = s.steps() + 1;
            let n = calls.entry(step).or_default();
            *n += 1;
            let c = call(step, *n);
            self::step(s, rng, c)
        },
        &mut |_| {},
    )
}

/// Losses of the stage's metrics, as bits.
fn losses(run: &RunDir) -> Vec<(u64, Option<u64>)> {
    run.stage_metrics("line")
        .unwrap()
        .iter()
        .map(|r| (r.step, r.loss.map(f64::to_bits)))
        .collect()
}

fn checkpoint_steps(run: &RunDir) -> Vec<u64> {
    let cks = list_checkpoints(&run.checkpoint_dir("line")).unwrap();
    cks.iter().map(|c| c.0).collect()
}

#[test]
fn resume_after_a_shorter_run_or_a_crash_is_bit_identical() {
    let (a, b, c) = (tempdir(), tempdir(), tempdir());
    // Uninterrupted.
    let ra = run_dir(a.path(), 4, 100);
    let mut full = restored(&ra);
    let s = train(&ra, &mut full, 12, |_, _| Call::Train).unwrap();
    assert_eq!((s.steps_run, s.skipped), (12, 0));
    let want = losses(&ra);
    assert_eq!(want.len(), 12);
    let (first, last) = (s.first_loss.unwrap(), s.last_loss.unwrap());
    assert!(last < first, "it learns: first loss {first}, last {last}");
    assert_eq!(checkpoint_steps(&ra), [4, 8, 12]);
    // 6 steps (checkpointed at 4 and at the end), then resumed to 12 from fresh objects; keep
    // 1: the checkpoint resumed from is pruned while its model is still in use.
    let rb = run_dir(b.path(), 4, 1);
    let mut part = restored(&rb);
    assert_eq!(
        train(&rb, &mut part, 6, |_, _| Call::Train)
            .unwrap()
            .steps_run,
        6
    );
    assert_eq!(checkpoint_steps(&rb), [6]);
    let mut rest = restored(&rb);
    assert_eq!(rest.steps, 6);
    assert_eq!(
        train(&rb, &mut rest, 12, |_, _| Call::Train)
            .unwrap()
            .steps_run,
        6
    );
    assert_eq!(losses(&rb), want, "resumed losses");
    assert_eq!(
        params(&rest.model),
        params(&full.model),
        "resumed parameters"
    );
    assert_eq!(checkpoint_steps(&rb), [12]);
    // Crashed at step 7: the newest checkpoint is step 4; steps 5–6 are logged, re-run and
    // logged once.
    let rc = run_dir(c.path(), 4, 100);
    let mut crashed = restored(&rc);
    let crash = |step: u64, _: u64| if step == 7 { Call::Crash } else { Call::Train };
    let r = train(&rc, &mut crashed, 12, crash);
    assert!(
        matches!(r, Err(PipelineError::Invalid(ref m)) if m == "simulated crash"),
        "{r:?}"
    );
    assert_eq!(losses(&rc).len(), 6, "steps 1–6 logged");
    assert_eq!(checkpoint_steps(&rc), [4]);
    let mut rest = restored(&rc);
    assert_eq!(rest.steps, 4);
    assert_eq!(
        train(&rc, &mut rest, 12, |_, _| Call::Train)
            .unwrap()
            .steps_run,
        8
    );
    assert_eq!(losses(&rc), want, "resumed losses");
    assert_eq!(
        params(&rest.model),
        params(&full.model),
        "resumed parameters"
    );
    // A finished stage returns at once (its step function is never called) with the final
    // model.
    let mut again = restored(&rc);
    let s = train(&rc, &mut again, 12, |step, _| panic!("step {step} called")).unwrap();
    assert_eq!((s.steps_run, s.first_loss), (0, None));
    assert_eq!(params(&again.model), params(&full.model));
    assert_eq!(losses(&rc), want, "nothing logged");
    // The loss plot exists.
    let png = image::open(rc.plot_path("line")).unwrap();
    assert_eq!((png.width(), png.height()), (720, 420));
}

#[test]
fn resume_after_a_crash_continues_the_lr_schedule() {
    let (a, c) = (tempdir(), tempdir());
    let ra = run_dir(a.path(), 4, 100);
    let mut full = restored(&ra);
    train_spec(&ra, &mut full, decayed(12), |_, _| Call::Train).unwrap();
    let want = losses(&ra);
    let rc = run_dir(c.path(), 4, 100);
    let mut crashed = restored(&rc);
    let crash = |step: u64, _: u64| if step == 7 { Call::Crash } else { Call::Train };
    assert!(train_spec(&rc, &mut crashed, decayed(12), crash).is_err());
    let mut rest = restored(&rc);
    assert_eq!(rest.steps, 4);
    train_spec(&rc, &mut rest, decayed(12), |_, _| Call::Train).unwrap();
    assert_eq!(losses(&rc), want, "resumed losses");
    assert_eq!(
        params(&rest.model),
        params(&full.model),
        "resumed parameters"
    );
    let lrs: Vec<f64> = (rc.stage_metrics("line").unwrap().iter())
        .map(|r| r.lr)
        .collect();
    let first: Vec<f64> = (ra.stage_metrics("line").unwrap().iter())
        .map(|r| r.lr)
        .collect();
    assert_eq!(lrs, first, "the logged rates");
    // A constant schedule gives other losses: the decay took effect.
    let b = tempdir();
    let rb = run_dir(b.path(), 4, 100);
    let mut constant = restored(&rb);
    train(&rb, &mut constant, 12, |_, _| Call::Train).unwrap();
    assert_ne!(losses(&rb), want);
}

#[test]
fn non_finite_step_is_logged_redrawn_and_never_checkpointed() {
    let a = tempdir();
    let ra = run_dir(a.path(), 1, 100);
    let mut stage = restored(&ra);
    // Per call: (step, call of the step, parameters on entry, first x drawn, checkpoints).
    let mut seen = Vec::new();
    let s = run_loop(
        &ra,
        spec(6),
        &mut stage,
        |s, rng| {
            let step = s.steps() + 1;
            let call = seen
                .iter()
                .filter(|c: &&(u64, _, _, _, _)| c.0 == step)
                .count()
                + 1;
            let x = rng.clone().unit_f32();
            seen.push((step, call, params(&s.model), x, checkpoint_steps(&ra)));
            let c = if (step, call) == (3, 1) {
                Call::NonFinite
            } else {
                Call::Train
            };
            self::step(s, rng, c)
        },
        &mut |_| {},
    )
    .unwrap();
    assert_eq!((s.steps_run, s.skipped), (6, 1));
    let recs = ra.stage_metrics("line").unwrap();
    let steps: Vec<u64> = recs.iter().map(|r| r.step).collect();
    assert_eq!(
        steps,
        [1, 2, 3, 3, 4, 5, 6],
        "the skipped step is logged, then redone"
    );
    assert!(recs[2].skipped && recs[2].loss.is_none() && recs[2].losses.is_empty());
    for (i, r) in recs.iter().enumerate() {
        if i != 2 {
            assert!(!r.skipped && r.loss.is_some(), "record {i}: {r:?}");
        }
    }
    // The attempts of step 3: the skip changed nothing (same parameters on entry, nothing
    // checkpointed in between), and the redraw draws other numbers.
    let (skip, redo) = (&seen[2], &seen[3]);
    assert_eq!((skip.0, skip.1, redo.0, redo.1), (3, 1, 3, 2));
    assert_eq!(skip.2, redo.2, "parameters after the skipped attempt");
    assert_eq!(redo.4, [1, 2], "no checkpoint of the skipped attempt");
    assert_ne!(
        skip.3.to_bits(),
        redo.3.to_bits(),
        "the redraw has its own seed"
    );
    assert_eq!(checkpoint_steps(&ra), [1, 2, 3, 4, 5, 6]);
}

#[test]
fn consecutive_non_finite_steps_end_the_stage_as_diverged() {
    let a = tempdir();
    let ra = run_dir(a.path(), 1, 100);
    let mut stage = restored(&ra);
    let r = train(&ra, &mut stage, 6, |step, _| {
        if step >= 2 {
            Call::NonFinite
        } else {
            Call::Train
        }
    });
    match r {
        Err(PipelineError::Invalid(m)) => assert!(m.contains("diverged"), "{m}"),
        other => panic!("expected divergence, got {other:?}"),
    }
    let recs = ra.stage_metrics("line").unwrap();
    assert_eq!(
        recs.len() as u64,
        1 + MAX_RETRIES,
        "step 1 and the skipped attempts"
    );
    assert!(recs[1..].iter().all(|r| r.step == 2 && r.skipped));
    assert_eq!(checkpoint_steps(&ra), [1]);
}

#[test]
fn checkpoints_are_pruned_and_complete() {
    let a = tempdir();
    let ra = run_dir(a.path(), 2, 2);
    let mut stage = restored(&ra);
    let s = train(&ra, &mut stage, 10, |_, _| Call::Train).unwrap();
    let dir = ra.checkpoint_dir("line");
    let cks = list_checkpoints(&dir).unwrap();
    assert_eq!(cks.iter().map(|c| c.0).collect::<Vec<_>>(), [8, 10]);
    assert_eq!(
        s.checkpoint, cks[1].1,
        "the summary names the newest checkpoint"
    );
    for (_, p) in &cks {
        for f in ["line.bpk", "line-adam.bpk", "line-steps.txt"] {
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
    // The newest checkpoint holds the final model.
    let back = restored(&ra);
    assert_eq!(back.steps, 10);
    assert_eq!(params(&back.model), params(&stage.model));
}

#[test]
fn metrics_lines_and_progress_name_the_stage_and_its_terms() {
    let a = tempdir();
    let ra = run_dir(a.path(), 5, 100);
    let mut stage = restored(&ra);
    let mut reports: Vec<StageProgress> = Vec::new();
    run_loop(
        &ra,
        decayed(5),
        &mut stage,
        |s, rng| step(s, rng, Call::Train),
        &mut |p| reports.push(p.clone()),
    )
    .unwrap();
    let recs = ra.stage_metrics("line").unwrap();
    assert_eq!(recs.len(), 5);
    for (i, (r, p)) in recs.iter().zip(&reports).enumerate() {
        let step = i as u64 + 1;
        assert_eq!((r.stage.as_str(), r.step, r.skipped), ("line", step, false));
        // The logged rate is the step's on the half-cosine schedule: LR at the first step,
        // 0.1 LR at the last.
        let want = ddc_train::run::config::lr_at(LR, 0.1, step, 5);
        assert!(
            (r.lr - want).abs() < 1e-12,
            "record {i}: lr {} want {want}",
            r.lr
        );
        let loss = r.loss.unwrap();
        assert!(
            loss.is_finite() && r.iters_per_sec > 0.0,
            "record {i}: {r:?}"
        );
        let terms: Vec<(&str, Option<f64>)> =
            r.losses.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        assert_eq!(terms, [("mse", Some(loss))], "record {i}");
        assert_eq!((p.stage, p.step, p.total), ("line", step, 5), "report {i}");
        // metrics.jsonl holds the f32 loss widened to f64 (read back to within an ulp).
        assert_eq!(p.loss, loss as f32, "report {i}");
        assert_eq!(p.terms, [("mse", p.loss)], "report {i}");
        assert!(p.iters_per_sec > 0.0, "report {i}");
    }
    assert!((recs[0].lr - LR).abs() < 1e-12 && (recs[4].lr - 0.1 * LR).abs() < 1e-12);
    assert!(
        recs.windows(2).all(|w| w[1].lr < w[0].lr),
        "the rate decays"
    );
    assert_eq!(reports.len(), 5);
    assert_eq!(
        reports[4].eta,
        Some(std::time::Duration::ZERO),
        "nothing left after the last"
    );
    // Other stages of the run folder keep their own lines.
    assert!(ra.stage_metrics("eg").unwrap().is_empty());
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
        "schedule = \"forever\"",
        "[egnet]\nlr_final_fraction = 0.0",
        "[deltanet]\nlr_final_fraction = 1.5",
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
    ddc_train::run::write_loss_plot(&p, "empty", &[]).unwrap();
    let s = vec![(
        "total".to_string(),
        vec![(1, 0.0), (2, f64::NAN), (3, 1e-3), (4, 5.0)],
    )];
    ddc_train::run::write_loss_plot(&p, "egnet", &s).unwrap();
    assert!(image::open(&p).is_ok());
}

#[test]
fn long_schedule_multiplies_the_steps_and_decays_the_rate() {
    let demo = TrainConfig::preset(Preset::Demo);
    let long = TrainConfig::preset_schedule(Preset::Demo, Schedule::Long);
    assert_eq!(long.schedule, Schedule::Long);
    assert_eq!(long.egnet.iterations, 5 * demo.egnet.iterations);
    assert_eq!(long.deltanet.iterations, 4 * demo.deltanet.iterations);
    assert_eq!(long.lighting, demo.lighting);
    assert_eq!(
        (
            long.egnet.lr_final_fraction,
            long.deltanet.lr_final_fraction
        ),
        (0.1, 0.1)
    );
    assert_eq!(demo.egnet.lr_final_fraction, 0.1);
    assert_eq!(demo.deltanet.lr_final_fraction, 1.0);
    assert_eq!(long.egnet.lr_at(1), long.egnet.lr);
    let last = long.egnet.lr_at(long.egnet.iterations);
    assert!((last - 0.1 * long.egnet.lr).abs() < 1e-15, "{last}");
    // The schedule is recorded and read back: a run's config.toml rebuilds the same config.
    let text = long.to_toml_string().unwrap();
    assert!(text.contains("schedule = \"long\""), "{text}");
    assert_eq!(TrainConfig::from_toml_str(&text).unwrap(), long);
    // A file without a schedule key takes the one asked for; one with a key keeps its own.
    let c = TrainConfig::from_toml_str_on("seed = 2\n", Schedule::Long).unwrap();
    assert_eq!((c.seed, c.egnet.iterations), (2, long.egnet.iterations));
    let c = TrainConfig::from_toml_str_on("schedule = \"default\"\n", Schedule::Long).unwrap();
    assert_eq!(c, demo);
    // The paper's schedule is the paper's either way.
    assert_eq!(
        TrainConfig::preset_schedule(Preset::Paper, Schedule::Long).egnet,
        TrainConfig::preset(Preset::Paper).egnet
    );
}

#[test]
fn regression_preset_flag_applies_under_a_config_file() {
    // `ddc train --preset tiny --config FILE` with a file that names no preset trained the
    // demo preset's schedule and resolution on the tiny capture.
    let tiny = TrainConfig::preset(Preset::Tiny);
    let c = TrainConfig::from_toml_str_over("seed = 4\n", Preset::Tiny, Schedule::Default).unwrap();
    assert_eq!(c.preset, Preset::Tiny);
    assert_eq!((c.seed, c.egnet.iterations), (4, tiny.egnet.iterations));
    assert_eq!(c.data.resolution, tiny.data.resolution);
    // A file naming its own preset keeps it.
    let c = TrainConfig::from_toml_str_over("preset = \"demo\"\n", Preset::Tiny, Schedule::Default)
        .unwrap();
    assert_eq!(c, TrainConfig::preset(Preset::Demo));
}

/// Before, resuming read the newest checkpoint folder whatever its state: a damaged file
/// there failed the resume (or restored garbage). Now every checkpoint is sealed, and the
/// resume falls back to the newest intact one; the resumed run is the uninterrupted one.
#[test]
fn regression_corrupt_newest_checkpoint_resumes_from_the_newest_intact_one() {
    let (a, b) = (tempdir(), tempdir());
    let (ra, rb) = (run_dir(a.path(), 2, 3), run_dir(b.path(), 2, 3));
    let mut whole = restored(&ra);
    train(&ra, &mut whole, 10, |_, _| Call::Train).unwrap();
    let mut part = restored(&rb);
    train(&rb, &mut part, 6, |_, _| Call::Train).unwrap();
    let newest = ddc_train::run::checkpoint_path(&rb.checkpoint_dir("line"), 6);
    let bpk = newest.join("line.bpk");
    let mut bytes = std::fs::read(&bpk).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x01;
    std::fs::write(&bpk, bytes).unwrap();
    let mut resumed = restored(&rb);
    assert_eq!(
        resumed.steps, 4,
        "resumed from the checkpoint before the damaged one"
    );
    train(&rb, &mut resumed, 10, |_, _| Call::Train).unwrap();
    assert_eq!(
        losses(&rb),
        losses(&ra),
        "the resumed run differs from the whole one"
    );
    assert_eq!(params(&resumed.model), params(&whole.model));
}
