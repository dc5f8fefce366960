//! Batched geometry throughput at paper scale (networks at random initialisation, built with
//! burn and exported as plain weights): `cargo run --release -p ddc-runtime --example
//! batched -- [batch] [frames] [f32|bf16|amx]` prints frames/s and per-frame stage times
//! (batch 0: one frame per call through `GeometryRuntime::frame`).

use std::time::Instant;

use burn::tensor::Device;
use ddc_learn::nets::{Sagcn, SagcnConfig};
use ddc_runtime::runtime::{deltanet_adjacency, egnet_adjacency, NetSource, RuntimeOptions};
use ddc_runtime::synth::{self, SynthSpec};
use ddc_runtime::{GeometryRuntime, Precision};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let batch: usize = args.next().map_or(Ok(8), |a| a.parse())?;
    // Batch 0: one frame per call through `GeometryRuntime::frame` (the viewer's path).
    let single = batch == 0;
    let batch = batch.max(1);
    let frames: usize = args.next().map_or(Ok(160), |a| a.parse())?;
    let precision = match args.next().as_deref() {
        Some("bf16") => Precision::Bf16,
        Some("amx") => Precision::Bf16Amx,
        _ => Precision::F32,
    };
    let character = synth::character(SynthSpec::paper())?;
    let device = Device::flex();
    let egnet = Sagcn::from_adjacency(
        &SagcnConfig::egnet(2),
        &egnet_adjacency(&character),
        &device,
    )?;
    let deltanet = Sagcn::from_adjacency(
        &SagcnConfig::deltanet(2),
        &deltanet_adjacency(&character)?,
        &device,
    )?;
    let (egnet, deltanet) = (egnet.plain_weights()?, deltanet.plain_weights()?);
    let motion = synth::walk(frames + batch + 8);
    let mut rt = GeometryRuntime::new(
        character,
        NetSource::Weights(&egnet),
        Some(NetSource::Weights(&deltanet)),
        RuntimeOptions {
            precision,
            ..RuntimeOptions::default()
        },
    )?
    .with_batch_capacity(batch);
    rt.frames(&motion, 0, batch)?;
    rt.frame(&motion, 0)?;
    println!(
        "{}: tile windows per block (EGNet, DeltaNet) {:?}",
        rt.isa(),
        rt.tile_windows()
    );
    let rounds: usize = std::env::var("ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    for _ in 0..rounds {
        rt.reset_stage_times();
        let t = Instant::now();
        let calls = frames.div_ceil(batch.max(1));
        for i in 0..calls {
            if single {
                rt.frame(&motion, i % frames.max(1))?;
            } else {
                rt.frames(&motion, i * batch % frames.max(1), batch)?;
            }
        }
        let s = rt.stage_times();
        let per = |d: std::time::Duration| d.as_secs_f64() * 1e3 / s.frames as f64;
        println!(
            "B={} {precision:?}: {:.1} fps  inputs {:.3} egnet {:.3} deltanet {:.3} pose {:.3} ms/frame",
            if single { 0 } else { batch },
            (calls * batch) as f64 / t.elapsed().as_secs_f64(),
            per(s.inputs),
            per(s.egnet),
            per(s.deltanet),
            per(s.pose)
        );
    }
    Ok(())
}
