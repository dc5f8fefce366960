//! `ddc eval --run RUN --data DIR [--every N] [--json]`: AMVIoU (%) per method and split.

use anyhow::Result;
use ddc_learn::pipeline::{evaluate_silhouettes, EvalRow};
use ddc_learn::train::RunDir;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The run folder written by `ddc train`.
    #[arg(long)]
    pub run: PathBuf,
    /// The capture folder.
    #[arg(long)]
    pub data: PathBuf,
    /// Evaluate every n-th frame.
    #[arg(long, default_value_t = 5)]
    pub every: usize,
    /// Print one JSON object whose `rows` is a list of {method, split, amviou, mse, ssim,
    /// vertex_err_mm} (null where a value does not apply).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let rows = evaluate(&args.run, &args.data, args.every)?;
    print_rows(&rows, args.json);
    Ok(())
}

pub fn evaluate(run: &Path, data: &Path, every: usize) -> Result<Vec<EvalRow>> {
    let run = RunDir::open(run)?;
    Ok(evaluate_silhouettes(data, &run, every)?)
}

pub fn print_rows(rows: &[EvalRow], as_json: bool) {
    if as_json {
        let rows: Vec<Value> = rows
            .iter()
            .map(|r| {
                json!({
                    "method": r.method.name(),
                    "split": r.split.name(),
                    "amviou": r.amviou,
                    "mse": Value::Null,
                    "ssim": Value::Null,
                    "vertex_err_mm": Value::Null,
                })
            })
            .collect();
        println!("{}", json!({ "rows": rows }));
        return;
    }
    println!(
        "{:<10} {:<28} {:>9} {:>7}",
        "method", "split", "AMVIoU %", "views"
    );
    for r in rows {
        println!(
            "{:<10} {:<28} {:>9.2} {:>7}",
            r.method.name(),
            r.split.name(),
            r.amviou,
            r.views
        );
    }
}
