//! The demo preset end to end (minutes in debug, ~20 s in release; part of `cargo test
//! --release`): `cargo test --release -p ddc-studio --test demo -- --nocapture` prints the sizes.

use ddc_studio::*;

#[test]
fn demo_synth_time_sizes_and_deviation() {
    let dir = tempfile::tempdir().unwrap();
    let cpu0 = cpu_seconds();
    let t0 = std::time::Instant::now();
    let r = synth(Preset::Demo, 1, dir.path(), false, &|_| {}).unwrap();
    let secs = t0.elapsed().as_secs_f32();
    let cpu = cpu_seconds().map(|c| c - cpu0.unwrap_or(0.0));
    let mut bytes = 0u64;
    let mut files = 0usize;
    let mut stack = vec![dir.path().to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                stack.push(e.path());
            } else {
                files += 1;
                bytes += e.metadata().unwrap().len();
            }
        }
    }
    println!(
        "demo synth: {secs:.1} s wall, {cpu:?} s CPU, {} vertices, {} cameras, {} frames, {files} files, {:.1} MB",
        r.vertices,
        r.cameras,
        r.frames,
        bytes as f64 / 1e6
    );
    for m in &r.motions {
        println!(
            "  {:5} {:14} deviation mean {:.4} m p95 {:.4} m, stretch residual mean {:.4} max {:.3}",
            m.split,
            m.name,
            m.garment_deviation_mean,
            m.garment_deviation_p95,
            m.stretch_residual_mean,
            m.stretch_residual_max
        );
    }
    println!("test motions pooled: {:?}", r.test_deviation);
    // The budget is the process's CPU time where Linux reports it: wall time depends on what
    // else the machine runs (287 s wall for 137 s of CPU beside two training runs).
    match cpu {
        Some(c) => assert!(c < 180.0, "demo synth took {c:.1} s of CPU (budget 180)"),
        None => assert!(secs < 180.0, "demo synth took {secs:.1} s (budget 180)"),
    }
    assert!(r.test_deviation.0 >= 0.03 && r.test_deviation.1 >= 0.08);
}

/// User + system CPU seconds of this process (Linux), to report the cost independent of
/// other load on the machine.
fn cpu_seconds() -> Option<f32> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks: f32 = f.get(11)?.parse::<f32>().ok()? + f.get(12)?.parse::<f32>().ok()?;
    Some(ticks / 100.0)
}
