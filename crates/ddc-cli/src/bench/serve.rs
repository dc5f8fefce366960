//! `ddc bench serve`, [`bench_serve`]: the viewer server's pose round trip (p50, p99) and
//! streamed frames per second on loopback, beside the runtime's own frames per second measured
//! in the same run on the same model, at the `demo` preset's scale: the studio's demo character
//! (~2,000 vertices) with EGNet and DeltaNet at random initialisation (the training stages'
//! architecture and output gain), so that no trained run is needed.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Result};
use burn::tensor::Device;
use ddc_character::{Character, CharacterParts, GraphParams};
use ddc_learn::nets::{Sagcn, SagcnConfig};
use ddc_runtime::{deltanet_adjacency, egnet_adjacency, RuntimeOptions, SagcnWeights};
use ddc_serve::client::{stream_frames, HttpClient};
use ddc_serve::{Model, MotionClip, PoseInput, ServeOptions};
use ddc_studio::Preset;
use serde::{Deserialize, Serialize};

/// Settings of [`bench_serve`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ServeBenchConfig {
    /// Character preset (`demo`).
    pub preset: String,
    /// Timed pose requests (each of JSON and binary), one connection, one after another.
    pub requests: usize,
    /// Frames streamed (unthrottled) for the stream's frames per second.
    pub stream_frames: usize,
    /// Frames the runtime evaluates directly for its own frames per second.
    pub runtime_frames: usize,
    /// Runtimes of the server.
    pub workers: usize,
}

impl Default for ServeBenchConfig {
    /// Demo scale: 400 requests of each kind, 400 streamed and 400 direct frames, 2 workers.
    fn default() -> Self {
        Self {
            preset: "demo".into(),
            requests: 400,
            stream_frames: 400,
            runtime_frames: 400,
            workers: 2,
        }
    }
}

/// What [`bench_serve`] measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ServeBench {
    /// Preset of the character.
    pub preset: String,
    /// Template vertices N.
    pub vertices: usize,
    /// Graph nodes K.
    pub nodes: usize,
    /// DOFs D.
    pub dofs: usize,
    /// Timed requests per kind.
    pub requests: usize,
    /// Binary pose round trip (`Accept: application/octet-stream`, what the page uses), median,
    /// milliseconds.
    pub pose_p50_ms: f64,
    /// Binary pose round trip, 99th percentile, ms.
    pub pose_p99_ms: f64,
    /// JSON pose round trip, median, ms.
    pub pose_json_p50_ms: f64,
    /// JSON pose round trip, 99th percentile, ms.
    pub pose_json_p99_ms: f64,
    /// The same still poses evaluated by the runtime directly, median, ms.
    pub runtime_pose_p50_ms: f64,
    /// `pose_p50_ms / runtime_pose_p50_ms`: the server's overhead on a pose.
    pub pose_overhead_ratio: f64,
    /// Frames per second received over the WebSocket (`rate=0`: unthrottled).
    pub stream_fps: f64,
    /// Frames per second of the runtime on the same motion frames (their windows), directly.
    pub runtime_fps: f64,
    /// `runtime_fps / stream_fps`: the server's overhead on streaming (1 = none).
    pub stream_overhead_ratio: f64,
    /// Bytes per streamed frame.
    pub stream_frame_bytes: usize,
    /// Runtimes of the server.
    pub workers: usize,
    /// Rayon threads.
    pub threads: usize,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

/// The studio character of `preset` as a capture's character is loaded (its embedded graph
/// built by `ddc_character::load`'s rule), and the preset repertoire's first two motions.
pub fn studio_character(preset: Preset) -> Result<(Character, Vec<MotionClip>)> {
    let s = ddc_studio::procedural_character(preset, 1);
    // The graph a capture's character is loaded with (`ddc_character::load`).
    let graph_params = GraphParams::for_vertex_count(s.mesh.vertex_count());
    let character = Character::new(CharacterParts {
        mesh: s.mesh,
        skeleton: s.skeleton,
        skin: s.skin,
        rest_pose: s.rest_dofs,
        graph: None,
        graph_params,
        segmentation: Some(s.segmentation),
        texture: Some(s.texture),
    })?;
    let rig = ddc_studio::rig::build_rig();
    let motions: Vec<MotionClip> = ddc_studio::dataset::library_motions(preset, &rig, 1)
        .into_iter()
        .take(2)
        .map(|m| MotionClip {
            name: m.name,
            split: m.split.name().to_string(),
            fps: ddc_serve::model::DEFAULT_FPS,
            frames: m.motion.frames,
        })
        .collect();
    if motions.is_empty() {
        bail!("the {} repertoire has no motion", preset.name());
    }
    Ok((character, motions))
}

/// EGNet and DeltaNet for `character` at random initialisation with the output gain the
/// stages start from (1e-3: a deformation near skinning), as plain weights.
pub fn studio_networks(character: &Character) -> Result<(SagcnWeights, SagcnWeights)> {
    let device = Device::flex();
    let gain = |c: SagcnConfig| SagcnConfig {
        output_gain: 1e-3,
        ..c
    };
    let eg = Sagcn::from_adjacency(
        &gain(SagcnConfig::egnet(2)),
        &egnet_adjacency(character),
        &device,
    )?;
    let delta = Sagcn::from_adjacency(
        &gain(SagcnConfig::deltanet(2)),
        &deltanet_adjacency(character)?,
        &device,
    )?;
    Ok((eg.plain_weights()?, delta.plain_weights()?))
}

/// The studio character of `preset` with random networks, as the viewer's model.
fn studio_model(preset: Preset) -> Result<Model> {
    let (character, motions) = studio_character(preset)?;
    let (eg, delta) = studio_networks(&character)?;
    Ok(Model::new(
        character,
        eg,
        Some(delta),
        RuntimeOptions::default(),
        motions,
    )?)
}

/// Starts a server of the `config.preset` model on an ephemeral loopback port and measures
/// pose round trips (binary and JSON), the unthrottled stream, and the runtime alone on the
/// same poses and frames.
pub fn bench_serve(config: &ServeBenchConfig) -> Result<ServeBench> {
    let preset = Preset::parse(&config.preset)
        .ok_or_else(|| anyhow!("unknown preset {:?}", config.preset))?;
    let model = Arc::new(studio_model(preset)?);
    let clip = model.motions()[0].clone();
    let t_len = clip.frames.len();
    let n = model.character().vertex_count();

    // The runtime alone: still poses, and the motion's frames with their windows.
    let mut rt = model.runtime()?;
    let still = |i: usize| clip.frames[i % t_len].clone();
    let mut runtime_pose = Vec::new();
    for i in 0..config.requests.max(1) {
        let input = PoseInput::Dofs(still(i));
        let t = Instant::now();
        std::hint::black_box(model.pose(&mut rt, &input)?);
        runtime_pose.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let frames = config.runtime_frames.max(1);
    let t = Instant::now();
    for i in 0..frames {
        let input = PoseInput::Motion {
            motion: 0,
            frame: i % t_len,
        };
        std::hint::black_box(model.pose(&mut rt, &input)?);
    }
    let runtime_fps = frames as f64 / t.elapsed().as_secs_f64();

    let options = ServeOptions {
        addr: "127.0.0.1:0".parse()?,
        workers: config.workers.max(1),
        ..ServeOptions::default()
    };
    let server = ddc_serve::spawn(Arc::clone(&model), options)?;
    let mut client = HttpClient::new(server.addr(), Duration::from_secs(30));
    let mut time = |accept: &str, i: usize| -> Result<f64> {
        let body = serde_json::json!({ "dofs": still(i) }).to_string();
        let t = Instant::now();
        let r = client.request("POST", "/api/pose", &[("accept", accept)], body.as_bytes())?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        if r.status != 200 {
            bail!("pose request {i}: status {}", r.status);
        }
        Ok(ms)
    };
    for i in 0..10 {
        time(ddc_serve::api::BINARY, i)?;
    }
    let (mut binary, mut json) = (Vec::new(), Vec::new());
    for i in 0..config.requests.max(1) {
        binary.push(time(ddc_serve::api::BINARY, i)?);
        json.push(time("application/json", i)?);
    }
    let k = config.stream_frames.max(1);
    let path = format!(
        "/api/stream?motion={}&rate=0&frames={k}",
        clip.name.replace(' ', "%20")
    );
    let s = stream_frames(server.addr(), &path, k, Duration::from_secs(30))?;
    if s.frames.len() != k {
        bail!("the stream sent {} of {k} frames", s.frames.len());
    }
    // Frames per second after the first frame arrived (the upgrade is not streaming).
    let stream_fps = (k.saturating_sub(1)).max(1) as f64 / s.seconds.max(1e-9);
    server.shutdown()?;

    let (binary, json, runtime_pose) = (sorted(binary), sorted(json), sorted(runtime_pose));
    let runtime_pose_p50_ms = percentile(&runtime_pose, 0.5);
    let pose_p50_ms = percentile(&binary, 0.5);
    Ok(ServeBench {
        preset: preset.name().into(),
        vertices: n,
        nodes: model.character().graph.node_count(),
        dofs: model.dofs().len(),
        requests: config.requests.max(1),
        pose_p50_ms,
        pose_p99_ms: percentile(&binary, 0.99),
        pose_json_p50_ms: percentile(&json, 0.5),
        pose_json_p99_ms: percentile(&json, 0.99),
        runtime_pose_p50_ms,
        pose_overhead_ratio: pose_p50_ms / runtime_pose_p50_ms.max(1e-9),
        stream_fps,
        runtime_fps,
        stream_overhead_ratio: runtime_fps / stream_fps.max(1e-9),
        stream_frame_bytes: s.message_bytes,
        workers: config.workers.max(1),
        threads: rayon::current_num_threads(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The benchmark runs end to end at the tiny preset with few requests.
    #[test]
    fn bench_runs_at_tiny_scale() {
        let cfg = ServeBenchConfig {
            preset: "tiny".into(),
            requests: 5,
            stream_frames: 5,
            runtime_frames: 5,
            workers: 1,
        };
        let b = bench_serve(&cfg).expect("bench");
        println!("{b:?}");
        assert!(b.vertices > 0 && b.dofs > 0);
        assert!(b.pose_p50_ms > 0.0 && b.pose_p99_ms >= b.pose_p50_ms);
        assert!(b.pose_json_p99_ms >= b.pose_json_p50_ms);
        assert!(b.stream_fps > 0.0 && b.runtime_fps > 0.0);
        assert_eq!(b.stream_frame_bytes, 4 + 12 * b.vertices);
    }
}
