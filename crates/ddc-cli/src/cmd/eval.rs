//! `ddc eval --run RUN --data DIR [--every N] [--json]`: per method and split, AMVIoU (%) and
//! its gap ratio, static-texture MSE / SSIM, and the vertex, point-to-surface and acceleration
//! errors against ground truth (mm; mm per frame² for the acceleration).

use anyhow::Result;
use ddc_eval::{evaluate as evaluate_run, ErrorStats, EvalRow, GeometryError};
use ddc_train::capture::{check_capture, CheckOptions};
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
    /// Evaluate every n-th frame (1–1000000).
    #[arg(long, default_value_t = 5, value_parser = super::checks::every)]
    pub every: usize,
    /// Print one JSON object whose `rows` is a list of {method, split, amviou, gap_ratio, mse,
    /// ssim, psnr, vertex_err_mm, p2s_mm, accel_err_mm, views}, each error {mean, p95,
    /// garment: {mean, p95}, body: {mean, p95}} (null where a value does not apply).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let rows = evaluate(&args.run, &args.data, args.every)?;
    print_rows(&rows, args.json);
    Ok(())
}

/// Checks the capture whole (`ddc_train::capture::check_capture`), then evaluates `run` on
/// it, every `every`-th frame.
pub fn evaluate(run: &Path, data: &Path, every: usize) -> Result<Vec<EvalRow>> {
    let run = RunDir::open(run)?;
    let options = CheckOptions {
        decode: false,
        allow_outside_capture: run.config().data.allow_outside_capture,
    };
    check_capture(data, &options)?;
    Ok(evaluate_run(data, &run, every)?)
}

/// `{mean, p95}`, or null.
fn stats_json(s: Option<ErrorStats>) -> Value {
    s.map_or(Value::Null, |s| json!({"mean": s.mean, "p95": s.p95}))
}

/// `{mean, p95, garment: {mean, p95}, body: {mean, p95}}`, or null.
fn geometry_json(g: Option<GeometryError>) -> Value {
    g.map_or(Value::Null, |g| {
        json!({
            "mean": g.mean,
            "p95": g.p95,
            "garment": stats_json(g.garment),
            "body": stats_json(g.body),
        })
    })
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
                "gap_ratio": r.gap_ratio,
                "mse": r.mse,
                "ssim": r.ssim,
                "psnr": r.psnr,
                "vertex_err_mm": geometry_json(r.vertex_err_mm),
                "p2s_mm": geometry_json(r.p2s_mm),
                "accel_err_mm": geometry_json(r.accel_err_mm),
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
        "{:<9} {:<26} {:>8} {:>5} {:>7} {:>6} {:>6} {:>6} {:>6} {:>9} {:>5}",
        "method",
        "split",
        "AMVIoU %",
        "gap",
        "MSE",
        "SSIM",
        "err mm",
        "p95 mm",
        "p2s mm",
        "acc mm/f²",
        "views"
    );
    for r in rows {
        println!(
            "{:<9} {:<26} {:>8} {:>5} {:>7} {:>6} {:>6} {:>6} {:>6} {:>9} {:>5}",
            r.method.name(),
            r.split.name(),
            f(r.amviou, 2),
            f(r.gap_ratio, 2),
            f(r.mse, 1),
            f(r.ssim, 4),
            f(r.vertex_err_mm.map(|v| v.mean), 1),
            f(r.vertex_err_mm.map(|v| v.p95), 1),
            f(r.p2s_mm.map(|v| v.mean), 1),
            f(r.accel_err_mm.map(|v| v.mean), 2),
            r.views
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ddc_eval::{EvalSplit, Method};

    fn geometry(mean: f64, split: bool) -> GeometryError {
        let s = |mean: f64| ErrorStats {
            mean,
            p95: 2.0 * mean,
        };
        GeometryError {
            mean,
            p95: 2.0 * mean,
            garment: split.then(|| s(mean + 1.0)),
            body: split.then(|| s(mean - 1.0)),
            frames: 3,
        }
    }

    fn row(method: Method, geometry_errors: Option<GeometryError>) -> EvalRow {
        EvalRow {
            method,
            split: EvalSplit::ALL[2],
            amviou: Some(96.0),
            gap_ratio: Some(0.5),
            mse: None,
            ssim: None,
            psnr: None,
            vertex_err_mm: geometry_errors,
            p2s_mm: geometry_errors,
            accel_err_mm: geometry_errors,
            views: 8,
        }
    }

    #[test]
    fn rows_json_has_the_documented_shape() {
        let rows = [
            row(Method::Truth, None),
            row(Method::Eg, Some(geometry(5.0, true))),
            row(Method::Skinning, Some(geometry(6.0, false))),
        ];
        let v = rows_json(&rows);
        let rows = v["rows"].as_array().unwrap();
        let keys = [
            "method",
            "split",
            "amviou",
            "gap_ratio",
            "mse",
            "ssim",
            "psnr",
            "vertex_err_mm",
            "p2s_mm",
            "accel_err_mm",
            "views",
        ];
        for r in rows {
            let o = r.as_object().unwrap();
            assert_eq!(o.len(), keys.len(), "{r}");
            for k in keys {
                assert!(o.contains_key(k), "{k} missing in {r}");
            }
            assert!(r["psnr"].is_null(), "{r}");
        }
        assert_eq!(rows[0]["method"], "truth");
        assert_eq!(rows[0]["split"], "test-motion/train-camera");
        assert_eq!(rows[0]["gap_ratio"], 0.5);
        for key in ["vertex_err_mm", "p2s_mm", "accel_err_mm"] {
            assert!(rows[0][key].is_null(), "truth {key}: {}", rows[0]);
            let e = &rows[1][key];
            assert_eq!(e.as_object().unwrap().len(), 4, "{e}");
            assert_eq!(e["mean"], 5.0, "{e}");
            assert_eq!(e["p95"], 10.0, "{e}");
            assert_eq!(e["garment"], json!({"mean": 6.0, "p95": 12.0}), "{e}");
            assert_eq!(e["body"], json!({"mean": 4.0, "p95": 8.0}), "{e}");
            // Without a segmentation: mean and p95, garment and body null.
            let e = &rows[2][key];
            assert_eq!(e["mean"], 6.0, "{e}");
            assert!(e["garment"].is_null() && e["body"].is_null(), "{e}");
        }
    }
}
