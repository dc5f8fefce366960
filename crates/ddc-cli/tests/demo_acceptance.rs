//! The demo-preset acceptance of the pipeline (issues: training the geometry; TexNet), on
//! the test motions the networks never saw, seed 1. Part of `cargo test --release` (CI); it
//! takes minutes on 2 cores: `cargo test --release -p ddc-cli --test demo_acceptance --
//! --nocapture` prints the figures.

use serde_json::Value;
use std::process::Command;

fn row<'a>(rows: &'a [Value], method: &str, split: &str) -> &'a Value {
    rows.iter()
        .find(|r| r["method"] == method && r["split"] == split)
        .unwrap_or_else(|| panic!("no {method} row for {split}"))
}

#[test]
fn demo_preset_acceptance() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let t0 = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_ddc"))
        .args(["demo", "--preset", "demo", "--json", "--out"])
        .arg(&out)
        .output()
        .expect("run ddc");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "ddc demo failed: {stderr}");
    let minutes = t0.elapsed().as_secs_f64() / 60.0;
    let core_minutes = children_cpu_seconds().map(|s| s / 60.0);
    println!(
        "{stderr}\nddc demo --preset demo: {minutes:.1} min wall, {core_minutes:?} core-minutes"
    );
    let v: Value = serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    for split in ["test-motion/train-camera", "test-motion/test-camera"] {
        let amviou = |m: &str| row(rows, m, split)["amviou"].as_f64().unwrap();
        let (skin, eg, delta) = (amviou("skinning"), amviou("eg"), amviou("eg+delta"));
        println!("{split}: AMVIoU skinning {skin:.2} eg {eg:.2} eg+delta {delta:.2}");
        assert!(eg > skin, "{split}: eg {eg} ≤ skinning {skin}");
        assert!(delta >= eg - 0.05, "{split}: eg+delta {delta} < eg {eg}");
        // The texture rows (issue: TexNet), all on the eg+delta geometry: the static texture
        // without light, under the fitted light, and TexNet's dynamic texture, unlit.
        let value = |m: &str, key: &str| row(rows, m, split)[key].as_f64().unwrap();
        for key in ["mse", "mse_inner", "ssim", "psnr"] {
            println!(
                "{split}: {key} static {:.4} static+light {:.4} dynamic {:.4}",
                value("static", key),
                value("static+light", key),
                value("dynamic", key)
            );
        }
        assert_eq!(
            value("static+light", "mse"),
            value("eg+delta", "mse"),
            "{split}: static+light is the eg+delta geometry under the fitted light"
        );
        for key in ["mse", "mse_inner"] {
            let (st, lit, dy) = (
                value("static", key),
                value("static+light", key),
                value("dynamic", key),
            );
            assert!(
                st > lit && lit > dy,
                "{split}: {key} not ordered static {st} > static+light {lit} > dynamic {dy}"
            );
        }
        let ratio = value("dynamic", "mse_inner") / value("static+light", "mse_inner");
        println!("{split}: dynamic / static+light mse_inner {ratio:.3}");
        assert!(
            ratio <= 0.9,
            "{split}: dynamic mse_inner is {ratio:.3} of static+light's (goal ≤ 0.9)"
        );
        let (ssim_lit, ssim_dy) = (value("static+light", "ssim"), value("dynamic", "ssim"));
        assert!(
            ssim_dy >= ssim_lit,
            "{split}: dynamic SSIM {ssim_dy} < static+light {ssim_lit}"
        );
    }
    // The budget is 15 minutes on 2 cores: 30 core-minutes of CPU. Wall time depends on what
    // else the machine runs (measured on a shared 2-core machine: 17 min wall at ~1.1 cores
    // busy), so it is printed, and the CPU time is asserted where Linux reports it.
    match core_minutes {
        Some(cpu) => assert!(cpu <= 30.0, "demo took {cpu:.1} core-minutes (budget 30)"),
        None => assert!(minutes <= 15.0, "demo took {minutes:.1} min"),
    }
}

/// User + system CPU seconds of this process's waited-for children (Linux `/proc/self/stat`
/// fields `cutime`, `cstime`), `None` elsewhere.
fn children_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks: f64 = f.get(13)?.parse::<f64>().ok()? + f.get(14)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}
