//! The demo-preset acceptance of the geometry pipeline (issue: training the geometry), on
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
    println!("{stderr}\nddc demo --preset demo: {minutes:.1} min");
    let v: Value = serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    for split in ["test-motion/train-camera", "test-motion/test-camera"] {
        let amviou = |m: &str| row(rows, m, split)["amviou"].as_f64().unwrap();
        let (skin, eg, delta) = (amviou("skinning"), amviou("eg"), amviou("eg+delta"));
        println!("{split}: AMVIoU skinning {skin:.2} eg {eg:.2} eg+delta {delta:.2}");
        assert!(eg > skin, "{split}: eg {eg} ≤ skinning {skin}");
        assert!(delta >= eg - 0.05, "{split}: eg+delta {delta} < eg {eg}");
        let mse = |m: &str| row(rows, m, split)["mse"].as_f64().unwrap();
        println!(
            "{split}: static-texture MSE no light {:.1}, fitted light {:.1}",
            mse("static"),
            mse("eg")
        );
        assert!(
            mse("eg") < mse("static"),
            "the fitted light does not lower the MSE"
        );
    }
    assert!(minutes <= 15.0, "demo took {minutes:.1} min");
}
