//! `ddc train --data DIR --out RUN [--stage eg] [--preset P] [--config FILE] [--resume]`

use crate::progress;
use anyhow::{bail, Context, Result};
use ddc_learn::pipeline::{train_eg, EgProgress};
use ddc_learn::train::{Preset, RunDir, TrainConfig};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The capture folder (`capture.toml` layout or a DynaCap-style folder).
    #[arg(long)]
    pub data: PathBuf,
    /// The run folder: config.toml, metrics.jsonl, checkpoints/, plots/.
    #[arg(long)]
    pub out: PathBuf,
    /// Which stage to train. Only the geometry stage `eg` is implemented so far.
    #[arg(long, default_value = "eg")]
    pub stage: String,
    /// Preset defaults for the schedule: tiny, demo or paper.
    #[arg(long, default_value = "demo")]
    pub preset: String,
    /// A TOML config laid over the preset (see config.toml in any run folder).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue an existing run folder from its newest checkpoint.
    #[arg(long)]
    pub resume: bool,
}

pub fn parse_preset(name: &str) -> Result<Preset> {
    Ok(match name {
        "tiny" => Preset::Tiny,
        "demo" => Preset::Demo,
        "paper" => Preset::Paper,
        _ => bail!("unknown preset {name:?} (tiny, demo, paper)"),
    })
}

/// The run's config: from `--config` (over its own `preset` key), else the preset's defaults;
/// the capture path recorded in it.
pub fn make_config(preset: &str, config: Option<&Path>, data: &Path) -> Result<TrainConfig> {
    let mut cfg = match config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            TrainConfig::from_toml_str(&text).with_context(|| format!("{}", path.display()))?
        }
        None => TrainConfig::preset(parse_preset(preset)?),
    };
    cfg.data.capture = data.display().to_string();
    cfg.validate()?;
    Ok(cfg)
}

pub fn run(args: &Args) -> Result<()> {
    if args.stage != "eg" {
        bail!(
            "stage {:?} is not implemented yet; available: eg",
            args.stage
        );
    }
    let run = if args.resume {
        RunDir::open(&args.out)?
    } else {
        if args.out.join("config.toml").exists() {
            bail!(
                "{} already holds a run; pass --resume to continue it",
                args.out.display()
            );
        }
        RunDir::create(
            &args.out,
            &make_config(&args.preset, args.config.as_deref(), &args.data)?,
        )?
    };
    train_stage_eg(&args.data, &run)
}

/// Trains stage `eg` with a progress bar (loss, it/s, ETA).
pub fn train_stage_eg(data: &Path, run: &RunDir) -> Result<()> {
    let bar = progress::bar("eg", run.config().egnet.iterations);
    let mut on_step = |p: EgProgress| {
        bar.set_position(p.step);
        bar.set_message(format!(
            "loss {:.4} (sil {:.1} arap {:.2e}) {:.1} it/s",
            p.loss, p.silhouette, p.arap, p.iters_per_sec
        ));
    };
    let summary = train_eg(data, run, &mut on_step)?;
    bar.finish();
    eprintln!(
        "eg: {} steps run ({} skipped), loss {} → {}, checkpoint {}",
        summary.steps_run,
        summary.skipped,
        summary.first_loss.map_or("-".into(), |l| format!("{l:.4}")),
        summary.last_loss.map_or("-".into(), |l| format!("{l:.4}")),
        summary.checkpoint.display()
    );
    Ok(())
}
