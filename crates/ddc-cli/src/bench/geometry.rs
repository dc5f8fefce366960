//! `ddc bench geometry`, [`bench_geometry`]: frames per second of the geometry runtime at a given
//! scale (the paper's by default), with f32 and bf16 weights, batched (f32, and bf16 activations
//! on AMX tiles where the machine has them), and through burn (`fps_burn`: the same networks as
//! burn modules, the comparison the runtime is measured against), against the memory-bandwidth
//! floor. The networks are built with burn at random initialisation and handed to the runtime
//! as plain weights.

use std::time::Instant;

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use ddc_character::{Deformation, PoseBuffers, Skinning};
use ddc_learn::nets::{Sagcn, SagcnConfig};
use ddc_motion::MotionInputs;
use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::peak;
use anyhow::{anyhow, Result};
use ddc_runtime::synth::{self, SynthSpec};
use ddc_runtime::{
    deltanet_adjacency, egnet_adjacency, GeometryRuntime, IsaLevel, NetSource, Precision,
    RuntimeOptions,
};

/// Settings of [`bench_geometry`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GeometryBenchConfig {
    /// Tube rings of the synthetic character.
    pub rings: usize,
    /// Vertices per ring.
    pub segments: usize,
    /// Target graph nodes K.
    pub nodes: usize,
    /// The tube's vertices numbered in a random order drawn with this seed (`None`: ring by
    /// ring). A template from a file comes in its modelling tool's order, not a ring order
    /// made for the kernels: the runtime must not depend on it (it renumbers the nodes
    /// itself, `ddc_sagc::order`).
    pub shuffle: Option<u64>,
    /// Timed frames per round of the plain runtimes.
    pub frames: usize,
    /// Timed rounds (the median round is reported).
    pub rounds: usize,
    /// Timed frames through burn.
    pub burn_frames: usize,
    /// Size of the buffer streamed for the bandwidth measurement, MiB.
    pub bandwidth_mib: usize,
    /// Frames per batch of the batched (offline) measurement.
    pub batch: usize,
    /// Instruction set of the plain loops (`None`: the best this CPU has).
    pub isa: Option<IsaLevel>,
    /// FMA iterations per thread of the peak measurement.
    pub peak_iterations: usize,
}

/// One frame at a time, f32 and bf16, must reach this fraction of its memory floor.
pub const SINGLE_FRAME_GOAL: f64 = 0.5;
/// Batched f32 frames per second asked for (a 2-core AVX2 machine).
pub const BATCHED_GOAL_FPS: f64 = 150.0;

impl Default for GeometryBenchConfig {
    /// Paper scale: 5,552 vertices, ~500 nodes; 5 rounds of 160 frames, 10 burn frames,
    /// batches of 16 frames.
    fn default() -> Self {
        let p = SynthSpec::paper();
        Self {
            rings: p.rings,
            segments: p.segments,
            nodes: p.nodes,
            shuffle: Some(1),
            frames: 160,
            rounds: 5,
            burn_frames: 10,
            bandwidth_mib: 512,
            batch: 16,
            isa: None,
            peak_iterations: 20_000_000,
        }
    }
}

/// Per-frame stage times in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageMs {
    /// Network inputs.
    pub inputs: f64,
    /// EGNet.
    pub egnet: f64,
    /// DeltaNet.
    pub deltanet: f64,
    /// Eq. 2 + 3 (`eq:vnr`, `eq:vi`).
    pub pose: f64,
}

/// What [`bench_geometry`] measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GeometryBench {
    /// Template vertices N.
    pub vertices: usize,
    /// Graph nodes K.
    pub nodes: usize,
    /// Trainable weights of EGNet and DeltaNet.
    pub parameters: usize,
    /// Frames per second, f32 weights (median round).
    pub fps: f64,
    /// Frames per second, bf16 weights (median round).
    pub fps_bf16: f64,
    /// Frames per second with f32 weights, evaluating `batch` frames per call (offline
    /// throughput: each weight read once per batch; median round).
    pub fps_batched: f64,
    /// Frames per batch of `fps_batched` and `fps_batched_bf16`.
    pub batch: usize,
    /// Frames per second of the batched run at [`Precision::Bf16Amx`] (bf16 weights and
    /// activations on AMX tiles; bf16 weights only where `isa_batched_bf16` has no `amx`).
    pub fps_batched_bf16: f64,
    /// Instruction set DeltaNet ran with in `fps_batched_bf16`.
    pub isa_batched_bf16: String,
    /// Largest per-vertex distance of the `fps_batched_bf16` frames from f32, metres.
    pub batched_bf16_max_abs_m: f64,
    /// Mean per-vertex distance of the `fps_batched_bf16` frames from f32, metres.
    pub batched_bf16_mean_abs_m: f64,
    /// Largest per-vertex distance between batched and single-frame evaluation, metres.
    pub batched_max_abs_m: f64,
    /// Mean per-vertex distance between batched and single-frame evaluation, metres.
    pub batched_mean_abs_m: f64,
    /// Frames per second with both networks run through burn (Flex, no autodiff).
    pub fps_burn: f64,
    /// Streaming read bandwidth, GB/s (best of three passes over the buffer).
    pub memory_gbs: f64,
    /// `memory_gbs / weight_bytes`: the fps at which reading the f32 weights alone saturates
    /// memory.
    pub memory_floor_fps: f64,
    /// The same for the bf16 weights.
    pub memory_floor_fps_bf16: f64,
    /// The same for f32 weights read once per batch of `batch` frames.
    pub memory_floor_fps_batched: f64,
    /// The same for bf16 weights read once per batch.
    pub memory_floor_fps_batched_bf16: f64,
    /// The CPU's model name.
    pub cpu: String,
    /// How the bench template's vertices are numbered: `"shuffled (seed S)"` or `"rings"`.
    pub vertex_order: String,
    /// `fps / memory_floor_fps`.
    pub floor_fraction: f64,
    /// `fps_bf16 / memory_floor_fps_bf16`.
    pub floor_fraction_bf16: f64,
    /// `fps_batched / memory_floor_fps_batched`.
    pub floor_fraction_batched: f64,
    /// `fps_batched_bf16 / memory_floor_fps_batched_bf16`.
    pub floor_fraction_batched_bf16: f64,
    /// Multiply-adds of both networks per frame.
    pub multiply_adds_per_frame: usize,
    /// Arithmetic throughput of `fps_batched`, GFLOP/s (one multiply-add = 2 FLOP).
    pub gflops_batched: f64,
    /// The same for `fps_batched_bf16`.
    pub gflops_batched_bf16: f64,
    /// FMA peak of this machine at `isa_batched` on every thread, measured in this run,
    /// GFLOP/s.
    pub fma_peak_gflops: f64,
    /// `gflops_batched / fma_peak_gflops`.
    pub peak_fraction_batched: f64,
    /// The single-frame goal: `fps` and `fps_bf16` each at ≥ [`SINGLE_FRAME_GOAL`] of their
    /// memory floors, in this run.
    pub meets_goal: bool,
    /// Which goals hold: `fps` and `fps_bf16` (≥ half their floors), `fps_batched`
    /// (≥ [`BATCHED_GOAL_FPS`]), `fps_batched_bf16` (≥ `fps_batched`).
    pub goals_met: Vec<String>,
    /// Kernel and bias bytes per frame, f32.
    pub weight_bytes: usize,
    /// Kernel and bias bytes per frame, bf16.
    pub weight_bytes_bf16: usize,
    /// Largest per-vertex distance bf16 vs f32 over the timed frames, metres.
    pub bf16_max_abs_m: f64,
    /// Mean per-vertex distance bf16 vs f32, metres.
    pub bf16_mean_abs_m: f64,
    /// Mean per-vertex distance of the f32 result from plain skinning (the size of the
    /// networks' deformation, for scale), metres.
    pub deformation_mean_m: f64,
    /// Stage times with f32 weights.
    pub stages_f32: StageMs,
    /// Stage times with bf16 weights.
    pub stages_bf16: StageMs,
    /// Stage times per frame of the batched run.
    pub stages_batched: StageMs,
    /// Stage times per frame of the batched bf16 run.
    pub stages_batched_bf16: StageMs,
    /// Instruction set of the plain loops of `fps`.
    pub isa: String,
    /// Instruction set of `fps_bf16`.
    pub isa_bf16: String,
    /// Instruction set of `fps_batched`.
    pub isa_batched: String,
    /// Rayon threads.
    pub threads: usize,
}

/// Streaming read bandwidth in GB/s: sums a `mib`-MiB buffer on all rayon threads, best of
/// three passes.
pub fn memory_bandwidth_gbs(mib: usize) -> f64 {
    let len = (mib.max(1) << 20) / 4;
    let buf = vec![1.0f32; len];
    let mut best = 0.0f64;
    for _ in 0..3 {
        let t = Instant::now();
        let s: f32 = buf
            .par_chunks(1 << 16)
            .map(|c| {
                // Eight accumulators so that the sum vectorises.
                let mut acc = [0f32; 8];
                for x in c.chunks_exact(8) {
                    for i in 0..8 {
                        acc[i] += x[i];
                    }
                }
                acc.iter().sum::<f32>()
            })
            .sum();
        let secs = t.elapsed().as_secs_f64();
        std::hint::black_box(s);
        best = best.max((len * 4) as f64 / secs / 1e9);
    }
    best
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

fn stage_ms(rt: &GeometryRuntime) -> StageMs {
    let s = rt.stage_times();
    let per = |d: std::time::Duration| d.as_secs_f64() * 1e3 / s.frames.max(1) as f64;
    StageMs {
        inputs: per(s.inputs),
        egnet: per(s.egnet),
        deltanet: per(s.deltanet),
        pose: per(s.pose),
    }
}

/// Median fps over `rounds` rounds of `frames` streamed frames of `motion`.
fn time_runtime(
    rt: &mut GeometryRuntime,
    motion: &[Vec<f32>],
    frames: usize,
    rounds: usize,
) -> Result<f64> {
    for f in motion.iter().take(5) {
        rt.push(f)?;
    }
    rt.reset_stage_times();
    let mut fps = Vec::new();
    for r in 0..rounds.max(1) {
        let t = Instant::now();
        for i in 0..frames.max(1) {
            rt.push(&motion[(r * frames + i) % motion.len()])?;
        }
        fps.push(frames.max(1) as f64 / t.elapsed().as_secs_f64());
    }
    Ok(median(fps))
}

/// Median fps over `rounds` rounds of `frames` frames evaluated `batch` at a time.
fn time_batched(
    rt: &mut GeometryRuntime,
    motion: &[Vec<f32>],
    frames: usize,
    rounds: usize,
    batch: usize,
) -> Result<f64> {
    let span = motion.len().saturating_sub(batch).max(1);
    rt.frames(motion, 0, batch)?;
    rt.reset_stage_times();
    let calls = frames.max(1).div_ceil(batch);
    let mut fps = Vec::new();
    for r in 0..rounds.max(1) {
        let t = Instant::now();
        for i in 0..calls {
            rt.frames(motion, (r * frames + i * batch) % span, batch)?;
        }
        fps.push((calls * batch) as f64 / t.elapsed().as_secs_f64());
    }
    Ok(median(fps))
}

fn burn_err(e: impl std::fmt::Debug) -> anyhow::Error {
    anyhow!("burn output: {e:?}")
}

/// Frames per second of the same pipeline with the networks run through burn tensors.
fn time_burn(
    character: &ddc_character::Character,
    egnet: &Sagcn,
    deltanet: &Sagcn,
    motion: &[Vec<f32>],
    frames: usize,
) -> Result<f64> {
    let device = Device::flex();
    let inputs = MotionInputs::new(character, 2, Default::default(), Default::default())?;
    let mut ws = inputs.workspace(character);
    let mut eg = vec![0.0; inputs.eg_len(character)];
    let mut delta = vec![0.0; inputs.delta_len(character)];
    let (k, n) = (character.graph.node_count(), character.vertex_count());
    let mut pose = PoseBuffers::new(character);
    let mut out = vec![Vec3::ZERO; n];
    let to_vec3 = |v: Vec<f32>, w: usize, off: usize| -> Vec<Vec3> {
        v.chunks_exact(w)
            .map(|r| Vec3::new(r[off], r[off + 1], r[off + 2]))
            .collect()
    };
    let mut run = |t: usize| -> Result<()> {
        inputs.geometry_into(character, motion, t, &mut ws, &mut eg, &mut delta)?;
        let x = Tensor::<3>::from_data(TensorData::new(eg.clone(), [1, k, eg.len() / k]), &device);
        let a = egnet
            .forward(x)?
            .into_data()
            .try_into_vec::<f32>()
            .map_err(burn_err)?;
        let x = Tensor::<3>::from_data(
            TensorData::new(delta.clone(), [1, n, delta.len() / n]),
            &device,
        );
        let d = deltanet
            .forward(x)?
            .into_data()
            .try_into_vec::<f32>()
            .map_err(burn_err)?;
        let (rot, tr, disp) = (to_vec3(a.clone(), 6, 0), to_vec3(a, 6, 3), to_vec3(d, 3, 0));
        let def = Deformation {
            rotations: &rot,
            translations: &tr,
            displacements: &disp,
        };
        character.pose_into(
            ws.raw.current(),
            Vec3::ZERO,
            Some(&def),
            Skinning::Dqs,
            &mut pose,
            &mut out,
        )?;
        Ok(())
    };
    run(0)?;
    let t = Instant::now();
    for i in 0..frames.max(1) {
        run(i % motion.len())?;
    }
    Ok(frames.max(1) as f64 / t.elapsed().as_secs_f64())
}

/// EGNet and DeltaNet (F = 2, the paper's layers) for `character` at random initialisation,
/// as burn modules on the CPU.
pub fn random_networks(character: &ddc_character::Character) -> Result<(Sagcn, Sagcn)> {
    let device = Device::flex();
    let eg_cfg = SagcnConfig::egnet(2);
    let egnet = Sagcn::from_adjacency(&eg_cfg, &egnet_adjacency(character), &device)?;
    let delta_cfg = SagcnConfig::deltanet(2);
    let deltanet = Sagcn::from_adjacency(&delta_cfg, &deltanet_adjacency(character)?, &device)?;
    Ok((egnet, deltanet))
}

/// Builds a synthetic character of the configured size with EGNet (H1 = 16, L = 8, R = 3,
/// batch norm) and DeltaNet (the same with the dense block) at random initialisation, and
/// measures fps with f32 weights, bf16 weights, in batches (f32, and bf16 on AMX tiles) and
/// through burn, the memory floors and the bf16 accuracy loss.
pub fn bench_geometry(config: &GeometryBenchConfig) -> Result<GeometryBench> {
    let spec = SynthSpec {
        rings: config.rings,
        segments: config.segments,
        nodes: config.nodes,
        shuffle: config.shuffle,
    };
    let character = synth::character(spec)?;
    let (egnet, deltanet) = random_networks(&character)?;
    let parameters = egnet.num_params() + deltanet.num_params();
    let (eg_weights, delta_weights) = (egnet.plain_weights()?, deltanet.plain_weights()?);
    let motion = synth::walk(config.frames * config.rounds.max(1) + 8);
    let batch = config.batch.max(1);
    // Four runtimes of the same networks: one frame per call at f32 and bf16, and batches.
    let runtime = |precision, capacity| -> Result<GeometryRuntime> {
        let options = RuntimeOptions {
            precision,
            isa: config.isa,
            ..RuntimeOptions::default()
        };
        let (eg, delta) = (
            NetSource::Weights(&eg_weights),
            Some(NetSource::Weights(&delta_weights)),
        );
        Ok(GeometryRuntime::new(character.clone(), eg, delta, options)?
            .with_batch_capacity(capacity))
    };
    let mut rt32 = runtime(Precision::F32, 1)?;
    let mut rt16 = runtime(Precision::Bf16, 1)?;
    let mut rtb = runtime(Precision::F32, batch)?;
    let mut rtb16 = runtime(Precision::Bf16Amx, batch)?;
    let fps = time_runtime(&mut rt32, &motion, config.frames, config.rounds)?;
    let fps_bf16 = time_runtime(&mut rt16, &motion, config.frames, config.rounds)?;
    let fps_batched = time_batched(&mut rtb, &motion, config.frames, config.rounds, batch)?;
    let fps_batched_bf16 = time_batched(&mut rtb16, &motion, config.frames, config.rounds, batch)?;
    let (stages_f32, stages_bf16) = (stage_ms(&rt32), stage_ms(&rt16));
    let (stages_batched, stages_batched_bf16) = (stage_ms(&rtb), stage_ms(&rtb16));

    // Batched against single-frame f32 evaluation of the same frames.
    let (mut batched_max, mut batched_sum) = (0f64, 0f64);
    let (mut b16_max, mut b16_sum, mut b16_count) = (0f64, 0f64, 0usize);
    let n = character.vertex_count();
    for t0 in (0..motion.len().saturating_sub(batch)).step_by(5 * batch) {
        let many = rtb.frames(&motion, t0, batch)?.to_vec();
        let many16 = rtb16.frames(&motion, t0, batch)?;
        for (j, (chunk, chunk16)) in many.chunks_exact(n).zip(many16.chunks_exact(n)).enumerate() {
            let one = rt32.frame(&motion, t0 + j)?;
            for ((p, p16), q) in chunk.iter().zip(chunk16).zip(one) {
                batched_max = batched_max.max(p.distance(*q) as f64);
                batched_sum += p.distance(*q) as f64;
                let d = p16.distance(*q) as f64;
                b16_max = b16_max.max(d);
                b16_sum += d;
                b16_count += 1;
            }
        }
    }

    // Accuracy: the same frames through both, against each other and against skinning.
    let (mut max, mut sum, mut def, mut count) = (0f64, 0f64, 0f64, 0usize);
    let mut skin_buf = PoseBuffers::new(&character);
    let mut skinned = vec![Vec3::ZERO; character.vertex_count()];
    for t in (0..motion.len()).step_by(7) {
        let a = rt32.frame(&motion, t)?;
        let b = rt16.frame(&motion, t)?;
        character.pose_into(
            &motion[t],
            Vec3::ZERO,
            None,
            Skinning::Dqs,
            &mut skin_buf,
            &mut skinned,
        )?;
        for ((p, q), s) in a.iter().zip(b).zip(&skinned) {
            let d = p.distance(*q) as f64;
            max = max.max(d);
            sum += d;
            def += p.distance(*s) as f64;
            count += 1;
        }
    }
    let fps_burn = time_burn(&character, &egnet, &deltanet, &motion, config.burn_frames)?;
    let memory_gbs = memory_bandwidth_gbs(config.bandwidth_mib);
    let (wb, wb16) = (rt32.weight_bytes(), rt16.weight_bytes());
    let memory_floor_fps = memory_gbs * 1e9 / wb as f64;
    let memory_floor_fps_bf16 = memory_gbs * 1e9 / wb16 as f64;
    let (floor_fraction, floor_fraction_bf16) =
        (fps / memory_floor_fps, fps_bf16 / memory_floor_fps_bf16);
    let floor_fraction_batched = fps_batched / (memory_floor_fps * batch as f64);
    let floor_fraction_batched_bf16 = fps_batched_bf16 / (memory_floor_fps_bf16 * batch as f64);
    let multiply_adds_per_frame = rtb.multiply_adds();
    let gflops = |fps: f64| fps * multiply_adds_per_frame as f64 * 2.0 / 1e9;
    let isa_batched = rtb.isa().to_string();
    let level = IsaLevel::from_name(&isa_batched).unwrap_or(IsaLevel::Portable);
    let fma_peak_gflops = peak::fma_peak(level, config.peak_iterations) * 2.0 / 1e9;
    let goals_met: Vec<String> = [
        ("fps", floor_fraction >= SINGLE_FRAME_GOAL),
        ("fps_bf16", floor_fraction_bf16 >= SINGLE_FRAME_GOAL),
        ("fps_batched", fps_batched >= BATCHED_GOAL_FPS),
        ("fps_batched_bf16", fps_batched_bf16 >= fps_batched),
    ]
    .iter()
    .filter(|(_, met)| *met)
    .map(|(k, _)| k.to_string())
    .collect();
    let meets_goal =
        floor_fraction >= SINGLE_FRAME_GOAL && floor_fraction_bf16 >= SINGLE_FRAME_GOAL;
    Ok(GeometryBench {
        vertices: character.vertex_count(),
        nodes: character.graph.node_count(),
        parameters,
        fps,
        fps_bf16,
        fps_batched,
        batch,
        fps_batched_bf16,
        isa_batched_bf16: rtb16.deltanet_isa().to_string(),
        batched_bf16_max_abs_m: b16_max,
        batched_bf16_mean_abs_m: b16_sum / b16_count.max(1) as f64,
        batched_max_abs_m: batched_max,
        batched_mean_abs_m: batched_sum / b16_count.max(1) as f64,
        fps_burn,
        memory_gbs,
        memory_floor_fps,
        memory_floor_fps_bf16,
        memory_floor_fps_batched: memory_floor_fps * batch as f64,
        memory_floor_fps_batched_bf16: memory_floor_fps_bf16 * batch as f64,
        cpu: peak::cpu_model(),
        vertex_order: match config.shuffle {
            Some(seed) => format!("shuffled (seed {seed})"),
            None => "rings".into(),
        },
        floor_fraction,
        floor_fraction_bf16,
        floor_fraction_batched,
        floor_fraction_batched_bf16,
        multiply_adds_per_frame,
        gflops_batched: gflops(fps_batched),
        gflops_batched_bf16: gflops(fps_batched_bf16),
        fma_peak_gflops,
        peak_fraction_batched: gflops(fps_batched) / fma_peak_gflops,
        meets_goal,
        goals_met,
        weight_bytes: wb,
        weight_bytes_bf16: wb16,
        bf16_max_abs_m: max,
        bf16_mean_abs_m: sum / count.max(1) as f64,
        deformation_mean_m: def / count.max(1) as f64,
        stages_f32,
        stages_bf16,
        stages_batched,
        stages_batched_bf16,
        isa: rt32.isa().to_string(),
        isa_bf16: rt16.isa().to_string(),
        isa_batched,
        threads: rayon::current_num_threads(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The benchmark runs end to end at a small scale (the paper-scale run is `ddc bench
    /// geometry`: minutes).
    #[test]
    fn bench_runs_at_small_scale() {
        let cfg = GeometryBenchConfig {
            rings: 10,
            segments: 10,
            nodes: 12,
            shuffle: Some(1),
            frames: 5,
            rounds: 1,
            burn_frames: 2,
            bandwidth_mib: 8,
            batch: 3,
            isa: None,
            peak_iterations: 10_000,
        };
        let b = bench_geometry(&cfg).expect("bench");
        println!("{b:?}");
        assert_eq!(b.vertices, 102);
        assert!(b.fps > 0.0 && b.fps_bf16 > 0.0 && b.fps_burn > 0.0 && b.memory_gbs > 0.0);
        assert!(b.weight_bytes_bf16 < b.weight_bytes);
        assert!(b.bf16_max_abs_m.is_finite() && b.bf16_mean_abs_m <= b.bf16_max_abs_m);
        assert!(b.fps_batched > 0.0 && b.batch == 3);
        assert!(
            b.batched_max_abs_m < 1e-5,
            "batched vs single {}",
            b.batched_max_abs_m
        );
        assert!(b.memory_floor_fps_batched > b.memory_floor_fps);
        assert!(b.fps_batched_bf16 > 0.0 && !b.isa_batched_bf16.is_empty());
        assert!(
            b.batched_bf16_max_abs_m < 1e-3,
            "batched bf16 vs f32 {} m",
            b.batched_bf16_max_abs_m
        );
        assert!(b.batched_bf16_mean_abs_m <= b.batched_bf16_max_abs_m);
        for name in &b.goals_met {
            let known = ["fps", "fps_bf16", "fps_batched", "fps_batched_bf16"];
            assert!(known.contains(&name.as_str()), "{name}");
        }
        let fraction = b.fps / b.memory_floor_fps;
        assert!(
            (b.floor_fraction - fraction).abs() < 1e-9 * fraction,
            "{b:?}"
        );
        assert!(b.multiply_adds_per_frame > b.parameters / 2, "{b:?}");
        assert!(
            b.fma_peak_gflops > 0.1 && b.peak_fraction_batched > 0.0,
            "{b:?}"
        );
        assert!(!b.cpu.is_empty() && !b.isa_batched.is_empty() && !b.isa_bf16.is_empty());
    }
}
