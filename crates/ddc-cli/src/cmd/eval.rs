//! `ddc eval --run RUN --data DIR [--every N] [--texture-every N] [--json]`: per method and
//! split, AMVIoU (%) and its gap ratio, texture MSE (union and inner) / SSIM / PSNR, and the vertex, point-to-surface and acceleration
//! errors against ground truth (mm; mm per frame² for the acceleration). `--oracle` adds the
//! diagnostics `graph-fit` and `window-oracle` (`ddc_eval::oracle`).

use crate::progress;
use anyhow::Result;
use ddc_eval::{
    evaluate_options, ErrorStats, EvalOptions, EvalRow, GeometryError, Oracle, OracleOptions,
    OracleProgress, OracleSummary,
};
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
    /// The texture metrics (MSE, SSIM, PSNR; TexNet runs per frame and camera) on every n-th
    /// evaluated frame (1–1000000).
    #[arg(long, default_value_t = 1, value_parser = super::checks::every)]
    pub texture_every: usize,
    /// Print one JSON object whose `rows` is a list of {method, split, amviou, gap_ratio, mse,
    /// mse_inner, ssim, psnr, vertex_err_mm, p2s_mm, accel_err_mm, views}, each error {mean, p95,
    /// garment: {mean, p95}, body: {mean, p95}} (null where a value does not apply).
    #[arg(long)]
    pub json: bool,
    /// Also the diagnostics `graph-fit` (the embedded graph fitted to each ground-truth mesh)
    /// and `window-oracle` (EGNet trained supervised on the training motions' fits); needs
    /// the capture's groundTruth/. Writes the oracle's EGNet to RUN/eval/window-oracle/.
    #[arg(long)]
    pub oracle: bool,
    /// Training steps of the window oracle (default: its fixed schedule).
    #[arg(long, requires = "oracle")]
    pub oracle_steps: Option<u64>,
}

pub fn run(args: &Args) -> Result<()> {
    if !args.oracle {
        let rows = evaluate(&args.run, &args.data, args.every, args.texture_every)?;
        print_rows(&rows, args.json);
        return Ok(());
    }
    let run = RunDir::open(&args.run)?;
    check(&args.data, &run)?;
    let mut options = OracleOptions::default();
    if let Some(steps) = args.oracle_steps {
        options.steps = steps;
    }
    let oracle = build_oracle(&args.data, &run, &options)?;
    let dir = oracle.save(&run)?;
    let s = oracle.summary();
    let mm = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.2}"));
    eprintln!(
        "oracle: {} frames fitted in {:.1} s (mean RMS {:.2} mm on the training motions); \
         window oracle {} steps on {} frames in {:.1} s, RMS to the fits {} mm on the training \
         motions, {} mm on the test motions (loss of the last tenth of the steps / the tenth \
         before: {:.3}); its EGNet in {}",
        s.fitted_frames,
        s.fit_seconds,
        s.fit_rms_mm,
        s.options.steps,
        s.train_frames,
        s.train_seconds,
        mm(s.train_window_rms_mm),
        mm(s.test_window_rms_mm),
        s.plateau_ratio,
        dir.display()
    );
    let rows = evaluate_options(
        &args.data,
        &run,
        &EvalOptions {
            every: args.every,
            texture_every: args.texture_every,
            oracle: Some(&oracle),
        },
    )?;
    if args.json {
        let mut v = rows_json(&rows);
        v["oracle"] = summary_json(s);
        println!("{v}");
    } else {
        print_rows(&rows, false);
    }
    Ok(())
}

/// Checks the capture whole (`ddc_train::capture::check_capture`), then evaluates `run` on
/// it, every `every`-th frame, the texture metrics on every `texture_every`-th of those.
pub fn evaluate(
    run: &Path,
    data: &Path,
    every: usize,
    texture_every: usize,
) -> Result<Vec<EvalRow>> {
    let run = RunDir::open(run)?;
    check(data, &run)?;
    let options = EvalOptions {
        every,
        texture_every,
        oracle: None,
    };
    Ok(evaluate_options(data, &run, &options)?)
}

/// Checks the capture whole before anything is evaluated (`ddc_train::capture::check_capture`).
fn check(data: &Path, run: &RunDir) -> Result<()> {
    let options = CheckOptions {
        decode: false,
        allow_outside_capture: run.config().data.allow_outside_capture,
    };
    check_capture(data, &options)?;
    Ok(())
}

/// Fits the graph to the capture's ground truth and trains the window oracle, with progress
/// bars (frames fitted; steps, RMS and ETA).
pub fn build_oracle(data: &Path, run: &RunDir, options: &OracleOptions) -> Result<Oracle> {
    let fit_bar = progress::bar("graph-fit", 0);
    let train_bar = progress::bar("oracle", options.steps);
    let mut on_progress = |p: &OracleProgress| match p.phase {
        "graph-fit" => {
            fit_bar.set_length(p.total);
            fit_bar.set_position(p.done);
        }
        _ => {
            if !fit_bar.is_finished() {
                fit_bar.finish();
                train_bar.reset_eta();
            }
            train_bar.set_position(p.done);
            if let Some(r) = p.rms_mm {
                train_bar.set_message(format!("rms {r:.2} mm"));
            }
        }
    };
    let oracle = Oracle::build(data, run, options, &mut on_progress)?;
    fit_bar.finish();
    train_bar.finish();
    Ok(oracle)
}

/// The oracle's summary as JSON: fits, schedule, times, loss curve, plateau ratio.
pub fn summary_json(s: &OracleSummary) -> Value {
    let o = &s.options;
    json!({
        "fitted_frames": s.fitted_frames,
        "fit_seconds": s.fit_seconds,
        "fit_rms_mm": s.fit_rms_mm,
        "train_frames": s.train_frames,
        "steps": o.steps,
        "batch_size": o.batch_size,
        "learning_rate": o.learning_rate,
        "final_learning_rate": o.final_learning_rate,
        "train_seconds": s.train_seconds,
        "curve": s
            .curve
            .iter()
            .map(|(step, rms)| json!({"step": step, "rms_mm": rms}))
            .collect::<Vec<_>>(),
        "plateau_ratio": s.plateau_ratio,
        "fold_max_abs": s.fold_max_abs,
        "train_window_rms_mm": s.train_window_rms_mm,
        "test_window_rms_mm": s.test_window_rms_mm,
    })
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
                "mse_inner": r.mse_inner,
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
    // Wide enough for every method name in the table (`window-oracle` with --oracle).
    let w = rows
        .iter()
        .map(|r| r.method.name().len())
        .max()
        .unwrap_or(0)
        .max(9);
    println!(
        "{:<w$} {:<26} {:>8} {:>5} {:>7} {:>7} {:>6} {:>5} {:>6} {:>6} {:>6} {:>9} {:>5}",
        "method",
        "split",
        "AMVIoU %",
        "gap",
        "MSE",
        "MSE in",
        "SSIM",
        "PSNR",
        "err mm",
        "p95 mm",
        "p2s mm",
        "acc mm/f²",
        "views"
    );
    for r in rows {
        println!(
            "{:<w$} {:<26} {:>8} {:>5} {:>7} {:>7} {:>6} {:>5} {:>6} {:>6} {:>6} {:>9} {:>5}",
            r.method.name(),
            r.split.name(),
            f(r.amviou, 2),
            f(r.gap_ratio, 2),
            f(r.mse, 1),
            f(r.mse_inner, 1),
            f(r.ssim, 4),
            f(r.psnr, 1),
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
            mse_inner: None,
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
            "mse_inner",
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
