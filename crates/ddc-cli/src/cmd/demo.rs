//! `ddc demo [--preset tiny|demo] [--out DIR]`: synthesise → train every stage (eg, light,
//! delta, tex) → evaluate.

use super::{eval, train};
use anyhow::{bail, Result};
use ddc_train::run::RunDir;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// tiny (about a minute) or demo (minutes on 2 cores).
    #[arg(long, default_value = "demo")]
    preset: String,
    /// Writes OUT/capture and OUT/run; must not hold an earlier demo unless --overwrite.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replace an earlier demo in --out.
    #[arg(long)]
    overwrite: bool,
    /// Print the evaluation as JSON (as `ddc eval --json`) instead of the table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let preset = match args.preset.as_str() {
        "tiny" => ddc_studio::Preset::Tiny,
        "demo" => ddc_studio::Preset::Demo,
        other => bail!("ddc demo runs the tiny or demo preset, not {other:?}"),
    };
    let capture = args.out.join("capture");
    let run_dir = args.out.join("run");
    if args.overwrite {
        let _ = std::fs::remove_dir_all(&run_dir);
    } else if run_dir.exists() {
        bail!(
            "{} holds an earlier demo; pass --overwrite to replace it",
            args.out.display()
        );
    }
    eprintln!(
        "== synthesising the {} capture into {}",
        args.preset,
        capture.display()
    );
    let report = ddc_studio::synth(preset, args.seed, &capture, args.overwrite, &|_| {})?;
    eprintln!(
        "   {} vertices, {} cameras, {} frames; garment deviation on test motions {:.1} cm mean",
        report.vertices,
        report.cameras,
        report.frames,
        report.test_deviation.0 * 100.0
    );
    let mut config = train::make_config(&args.preset, "default", None, &capture)?;
    config.seed = args.seed;
    let run = RunDir::create(&run_dir, &config)?;
    for stage in train::stages("all")? {
        eprintln!("== training stage {stage} into {}", run_dir.display());
        train::train_stage(&capture, &run, stage)?;
    }
    eprintln!("== evaluating");
    let rows = eval::evaluate(&run_dir, &capture, 2, 1)?;
    eval::print_rows(&rows, args.json);
    Ok(())
}
