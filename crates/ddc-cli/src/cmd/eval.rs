//! `ddc eval --run RUN --data DIR [--every N] [--json]`: per method and split, AMVIoU (%),
//! static-texture MSE / SSIM and the vertex error against ground truth (mm).

use anyhow::Result;
use ddc_eval::{evaluate as evaluate_run, EvalRow};
use ddc_train::run::RunDir;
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
    /// vertex_err_mm: {mean, p95}} (null where a value does not apply).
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
    Ok(evaluate_run(data, &run, every)?)
}

/// The JSON object `{"rows": [...]}` of `rows`.
pub fn rows_json(rows: &[EvalRow]) -> Value {
    let rows: Vec<Value> = rows
        .iter()
        .map(|r| {
            json!({
                "method": r.method.name(),
                "split": r.split.name(),
                "amviou": r.amviou,
                "mse": r.mse,
                "ssim": r.ssim,
                "vertex_err_mm": r.vertex_err_mm.map(|v| json!({"mean": v.mean, "p95": v.p95})),
                "views": r.views,
            })
        })
        .collect();
    json!({ "rows": rows })
}

pub fn print_rows(rows: &[EvalRow], as_json: bool) {
    if as_json {
        println!("{}", rows_json(rows));
        return;
    }
    let f = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$}"));
    println!(
        "{:<10} {:<28} {:>9} {:>9} {:>7} {:>9} {:>9} {:>6}",
        "method", "split", "AMVIoU %", "MSE", "SSIM", "err mm", "p95 mm", "views"
    );
    for r in rows {
        println!(
            "{:<10} {:<28} {:>9} {:>9} {:>7} {:>9} {:>9} {:>6}",
            r.method.name(),
            r.split.name(),
            f(r.amviou, 2),
            f(r.mse, 1),
            f(r.ssim, 4),
            f(r.vertex_err_mm.map(|v| v.mean), 1),
            f(r.vertex_err_mm.map(|v| v.p95), 1),
            r.views
        );
    }
}
