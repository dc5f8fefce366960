//! `ddc bench checkpoint`, [`bench_checkpoint`]: what sealing a checkpoint costs at paper
//! scale. The networks are the geometry bench's (EGNet and DeltaNet at 5,552 vertices and
//! ~500 nodes, random initialisation); each stage's checkpoint folder is written as a stage
//! writes it — plain weights (safetensors), the burn record — plus Adam's two moment buffers,
//! stood in for by two files of the parameters' size (the optimiser record holds one f32 per
//! parameter and moment). The baseline is writing the folder; then the seal
//! (`ddc_train::run::seal_checkpoint`) and its verification on resume
//! (`verify_checkpoint`) are timed on the same files (in the page cache: a cold read adds the
//! disk's time, which writing the folder also paid).

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use burn::module::Module;
use ddc_learn::nets::Sagcn;
use ddc_runtime::synth::{self, SynthSpec};
use ddc_train::run::{seal_checkpoint, verify_checkpoint};
use serde::Serialize;

/// What [`bench_checkpoint`] measures, per checkpoint of the two stages together.
#[derive(Clone, Debug, Serialize)]
pub struct CheckpointBench {
    /// Parameters of EGNet and DeltaNet together.
    pub parameters: usize,
    /// Bytes of the two checkpoint folders.
    pub bytes: u64,
    /// Seconds to write the folders (the baseline), median of the rounds.
    pub write_s: f64,
    /// Seconds to seal them, median.
    pub seal_s: f64,
    /// Seconds to verify their seals (what a resume adds), median.
    pub verify_s: f64,
    /// `seal_s / write_s`: the seal's share of a checkpoint's cost.
    pub seal_over_write: f64,
    /// Hash throughput of the seal, MB/s (10⁶ bytes).
    pub seal_mb_per_s: f64,
}

/// Writes, seals and verifies paper-scale checkpoint folders `rounds` times (median reported).
pub fn bench_checkpoint(rounds: usize) -> Result<CheckpointBench> {
    let character = synth::character(SynthSpec::paper())?;
    let (egnet, deltanet) = super::geometry::random_networks(&character)?;
    let nets = [("eg", &egnet), ("delta", &deltanet)];
    let parameters = egnet.num_params() + deltanet.num_params();
    let scratch = tempfile_dir()?;
    let (mut write, mut seal, mut verify) = (Vec::new(), Vec::new(), Vec::new());
    let mut bytes = 0;
    for round in 0..rounds.max(1) {
        let dirs: Vec<_> = nets
            .iter()
            .map(|(stage, _)| scratch.join(format!("{stage}-{round}")))
            .collect();
        let t = Instant::now();
        for ((_, net), dir) in nets.iter().zip(&dirs) {
            write_checkpoint(net, dir)?;
        }
        write.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        for dir in &dirs {
            seal_checkpoint(dir)?;
        }
        seal.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        for dir in &dirs {
            verify_checkpoint(dir).map_err(|why| anyhow::anyhow!("{}: {why}", dir.display()))?;
        }
        verify.push(t.elapsed().as_secs_f64());
        bytes = dirs
            .iter()
            .map(|d| folder_bytes(d))
            .sum::<std::io::Result<u64>>()?;
        for dir in &dirs {
            std::fs::remove_dir_all(dir)?;
        }
    }
    std::fs::remove_dir_all(&scratch)?;
    let (write_s, seal_s, verify_s) = (median(write), median(seal), median(verify));
    Ok(CheckpointBench {
        parameters,
        bytes,
        write_s,
        seal_s,
        verify_s,
        seal_over_write: seal_s / write_s,
        seal_mb_per_s: bytes as f64 / 1e6 / seal_s,
    })
}

/// One stage's checkpoint folder: plain weights, burn record, and Adam's two moments.
fn write_checkpoint(net: &Sagcn, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    net.plain_weights()?.save(&dir.join("net.safetensors"))?;
    net.save(&dir.join("net.bpk"))?;
    let moment: Vec<u8> = (0..net.num_params() * 4).map(|i| (i * 131) as u8).collect();
    for name in ["adam-m.bin", "adam-v.bin"] {
        ddc_core::atomic::write_atomic_bytes(&dir.join(name), &moment)?;
    }
    Ok(())
}

fn folder_bytes(dir: &Path) -> std::io::Result<u64> {
    std::fs::read_dir(dir)?
        .map(|e| e.and_then(|e| e.metadata()).map(|m| m.len()))
        .sum()
}

fn tempfile_dir() -> Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("ddc-bench-checkpoint-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
