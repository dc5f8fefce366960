//! `ddc train --data DIR --out RUN [--stage eg|light|delta|tex|all] [--preset P]
//! [--schedule default|long] [--config FILE] [--resume] [--check-only]
//! [--allow-outside-capture]`
//!
//! Before any step the capture is checked whole (`ddc_train::capture::check_capture`); a
//! start that fails leaves no run folder behind (or one a retry without `--resume` reuses);
//! `--resume` refuses another capture than the run's; temporary files of a killed run are
//! removed.

use super::checks;
use crate::progress;
use anyhow::{bail, Context, Result};
use ddc_train::capture::{check_capture, CheckOptions};
use ddc_train::pipeline::{trainer, StageProgress, StageSummary, STAGES};
use ddc_train::run::{Preset, RunDir, Schedule, TrainConfig};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The capture folder (`capture.toml` layout or a DynaCap-style folder).
    #[arg(long)]
    pub data: PathBuf,
    /// The run folder: config.toml, metrics.jsonl, checkpoints/, plots/.
    #[arg(long)]
    pub out: PathBuf,
    /// Which stage to train: eg (EGNet), light (SH lighting per camera, after eg), delta
    /// (DeltaNet, after eg and light), tex (TexNet, after delta) or all (eg → light → delta
    /// → tex).
    #[arg(long, default_value = "all")]
    pub stage: String,
    /// Preset defaults for the schedule: tiny, demo or paper.
    #[arg(long, default_value = "demo")]
    pub preset: String,
    /// The preset's schedule: default, or long (EGNet 5×, DeltaNet and TexNet 4× the steps, the
    /// learning rate decayed to a tenth; tiny and demo).
    #[arg(long, default_value = "default")]
    pub schedule: String,
    /// A TOML config laid over the preset (see config.toml in any run folder).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue an existing run folder from its newest checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Check the capture whole, decoding every image and mask, print the report and stop
    /// (nothing is written).
    #[arg(long)]
    pub check_only: bool,
    /// Read files the capture's character names outside the capture folder (refused
    /// otherwise; the ground truth is refused always). Recorded in the run's config.
    #[arg(long)]
    pub allow_outside_capture: bool,
}

pub fn parse_preset(name: &str) -> Result<Preset> {
    Ok(match name {
        "tiny" => Preset::Tiny,
        "demo" => Preset::Demo,
        "paper" => Preset::Paper,
        _ => bail!("unknown preset {name:?} (tiny, demo, paper)"),
    })
}

pub fn parse_schedule(name: &str) -> Result<Schedule> {
    Schedule::from_name(name).with_context(|| format!("unknown schedule {name:?} (default, long)"))
}

/// The run's config: from `--config` laid over the defaults of its own `preset` and
/// `schedule` keys, or of `--preset` and `--schedule` where the file names none; else the
/// preset's defaults on `schedule`; the capture path recorded in it.
pub fn make_config(
    preset: &str,
    schedule: &str,
    config: Option<&Path>,
    data: &Path,
) -> Result<TrainConfig> {
    let schedule = parse_schedule(schedule)?;
    let mut cfg = match config {
        Some(path) => TrainConfig::read_file_over(path, parse_preset(preset)?, schedule)?,
        None => TrainConfig::preset_schedule(parse_preset(preset)?, schedule),
    };
    cfg.data.capture = data.display().to_string();
    cfg.validate()?;
    Ok(cfg)
}

/// The stages `--stage` names, in training order.
pub fn stages(name: &str) -> Result<&'static [&'static str]> {
    match name {
        "all" => Ok(&STAGES),
        _ => match STAGES.iter().position(|s| *s == name) {
            Some(i) => Ok(&STAGES[i..=i]),
            None => bail!("unknown stage {name:?} (eg, light, delta, tex, all)"),
        },
    }
}

pub fn run(args: &Args) -> Result<()> {
    let stages = stages(&args.stage)?;
    checks::out_outside_capture(&args.out, &args.data)?;
    // A later stage builds on the earlier ones of the same run folder.
    let resume = args.resume || (stages[0] != "eg" && args.out.join("config.toml").exists());
    let existing = resume.then(|| RunDir::open(&args.out)).transpose()?;
    let allow = args.allow_outside_capture
        || existing
            .as_ref()
            .is_some_and(|r| r.config().data.allow_outside_capture);
    let options = CheckOptions {
        decode: args.check_only,
        allow_outside_capture: allow,
    };
    let report = check_capture(&args.data, &options)?;
    if args.check_only {
        for line in report.lines() {
            println!("{line}");
        }
        return Ok(());
    }
    eprintln!("{}", report.lines().join("\n"));
    let config = || -> Result<TrainConfig> {
        let mut cfg = make_config(
            &args.preset,
            &args.schedule,
            args.config.as_deref(),
            &args.data,
        )?;
        cfg.data.allow_outside_capture |= args.allow_outside_capture;
        Ok(cfg)
    };
    let existed = args.out.exists();
    let run = match existing {
        // The given config must be the run's (RunDir refuses a different one).
        Some(_) if args.config.is_some() => RunDir::create(&args.out, &config()?)?,
        Some(run) => run,
        None => {
            let run = RunDir::create_fresh(&args.out, &config()?)?;
            run.record_capture(&args.data)?;
            run
        }
    };
    if resume {
        run.check_capture(&args.data)?;
    }
    for p in run.clean_stale()? {
        eprintln!("removed {} (left by a killed run)", p.display());
    }
    for stage in stages {
        if let Err(e) = train_stage(&args.data, &run, stage) {
            // A fresh start that failed before its first checkpoint leaves nothing behind.
            if !resume && !existed && !run.is_started().unwrap_or(true) {
                let _ = std::fs::remove_dir_all(&args.out);
            }
            return Err(e);
        }
    }
    Ok(())
}

/// Trains one stage (`eg`, `light`, `delta` or `tex`) with a progress bar (loss, it/s, ETA).
pub fn train_stage(data: &Path, run: &RunDir, stage: &str) -> Result<StageSummary> {
    let Some((train, total)) = trainer(stage, run.config()) else {
        bail!("unknown stage {stage:?} (eg, light, delta, tex)");
    };
    let bar = progress::bar(stage, total);
    let mut first = true;
    let mut on_step = |p: &StageProgress| {
        if first {
            // A resumed stage starts where its checkpoint left off; the ETA counts from here.
            bar.set_position(p.step - 1);
            bar.reset_eta();
            first = false;
        }
        bar.set_position(p.step);
        let terms: Vec<String> = p
            .terms
            .iter()
            .map(|(k, v)| format!("{k} {v:.3e}"))
            .collect();
        bar.set_message(format!(
            "loss {:.4e} ({}) {:.2} it/s",
            p.loss,
            terms.join(" "),
            p.iters_per_sec
        ));
    };
    let summary = train(data, run, &mut on_step)?;
    bar.finish();
    eprintln!(
        "{stage}: {} steps run ({} skipped) in {:.1} s, loss {} → {}, checkpoint {}",
        summary.steps_run,
        summary.skipped,
        summary.seconds,
        summary
            .first_loss
            .map_or("-".into(), |l| format!("{l:.4e}")),
        summary.last_loss.map_or("-".into(), |l| format!("{l:.4e}")),
        summary.checkpoint.display()
    );
    if summary.steps_run > 0 && !summary.phases.is_empty() {
        let per_step = 1e3 / summary.steps_run as f64;
        let phases: Vec<String> = (summary.phases.iter())
            .map(|(name, s)| format!("{name} {:.1}", s * per_step))
            .collect();
        eprintln!("{stage}: ms per step: {}", phases.join(", "));
    }
    Ok(summary)
}
