//! [`GeometryRuntime`]: one frame of geometry inference with every buffer preallocated.

use std::path::Path;
use std::time::{Duration, Instant};

use ddc_character::{Character, Deformation, PoseBuffers, Skinning};
use ddc_motion::{
    window_frame_indices, FeatureConfig, InputWorkspace, MotionInputs, NormaliseConfig, PosedFrame,
};
use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use ddc_sagc::{PlainSagcn, Precision, SagcnWeights};

use crate::{Result, RuntimeError};

/// Options of a [`GeometryRuntime`]; the default is the paper's (F = 2, DQS, f32 weights).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RuntimeOptions {
    /// Weight storage of both networks.
    pub precision: Precision,
    /// Frames before the current one, F.
    pub frames_before: usize,
    /// Feature options of the network inputs (must match training).
    #[serde(skip)]
    pub features: FeatureConfig,
    /// Normalisation of the window (must match training).
    pub normalise: NormaliseConfig,
    /// Skinning of the final pose (Eq. 3).
    #[serde(skip)]
    pub skinning: Skinning,
}

impl Default for RuntimeOptions {
    fn default() -> Self {
        Self {
            precision: Precision::F32,
            frames_before: ddc_motion::DEFAULT_FRAMES_BEFORE,
            features: FeatureConfig::default(),
            normalise: NormaliseConfig::default(),
            skinning: Skinning::Dqs,
        }
    }
}

/// Where a network's weights come from: plain [`SagcnWeights`] (e.g. exported from a trained
/// burn module), in memory or in the `.safetensors` file [`SagcnWeights::save`] wrote. The
/// network's graph is rebuilt from the character (its R-ring neighbourhoods with the weights'
/// R); the weights' node count and feature sizes must fit it.
#[derive(Clone, Copy, Debug)]
pub enum NetSource<'a> {
    /// In-memory weights.
    Weights(&'a SagcnWeights),
    /// A `.safetensors` file written by [`SagcnWeights::save`].
    File(&'a Path),
}

/// Adjacency EGNet convolves over: the embedded graph's edges, `[K]` neighbour lists.
pub fn egnet_adjacency(character: &Character) -> Vec<Vec<u32>> {
    let a = &character.graph.neighbors;
    (0..a.len()).map(|k| a.neighbors(k).to_vec()).collect()
}

/// Adjacency DeltaNet convolves over: the template mesh's edges, `[N]` neighbour lists.
pub fn deltanet_adjacency(character: &Character) -> Result<Vec<Vec<u32>>> {
    let a = ddc_character::Adjacency::from_mesh(&character.mesh)?;
    Ok((0..a.len()).map(|i| a.neighbors(i).to_vec()).collect())
}

/// Wall time spent in each stage since the last [`GeometryRuntime::reset_stage_times`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Frames evaluated.
    pub frames: u64,
    /// Normalisation and M_eg / M_delta.
    pub inputs: Duration,
    /// EGNet.
    pub egnet: Duration,
    /// DeltaNet (in [`GeometryRuntime::frames`] it runs beside EGNet: the two overlap).
    pub deltanet: Duration,
    /// Eq. 2 + Eq. 3.
    pub pose: Duration,
}

/// Motion window → network inputs → EGNet + DeltaNet → Eq. 2 + 3 → posed vertices `[N]`.
///
/// Streaming use: [`Self::push`] one DOF vector per frame (the first pushed pose pads the
/// window). Offline: [`Self::frame`] with a whole motion. Neither allocates when called from
/// a rayon worker thread (run the frame loop inside `ThreadPool::install` or `rayon::scope`):
/// from any other thread, each of rayon's parallel loops (here and in ddc-character /
/// ddc-motion) goes through rayon's global injector queue, which allocates one block per 63
/// jobs (measured: ~0.7 allocations per frame).
///
/// Offline throughput: [`Self::frames`] evaluates a batch of consecutive frames (up to
/// [`Self::with_batch_capacity`]) with each network weight read once per batch instead of once
/// per frame, with the same per-frame results and, likewise, no allocation.
pub struct GeometryRuntime {
    character: Character,
    inputs: MotionInputs,
    ws: InputWorkspace,
    eg_in: Vec<f32>,
    delta_in: Vec<f32>,
    eg_batch: Vec<f32>,
    delta_batch: Vec<f32>,
    batch_vertices: Vec<Vec3>,
    /// Per-frame scratch of a batch, so that the frames' inputs and posing run in parallel.
    slots: Vec<FrameSlot>,
    /// Raw frames posed once for the windows of a batch (`[capacity + F]`); empty where the
    /// inputs cannot re-use posed frames.
    posed: Vec<PosedFrame>,
    /// Streaming: the last F + 1 pushed frames, posed (a ring).
    ring: Vec<PosedFrame>,
    /// Frames pushed since the last reset (the ring's write position).
    pushed: usize,
    egnet: PlainSagcn,
    deltanet: Option<PlainSagcn>,
    rotations: Vec<Vec3>,
    translations: Vec<Vec3>,
    displacements: Vec<Vec3>,
    pose: PoseBuffers,
    vertices: Vec<Vec3>,
    skinning: Skinning,
    times: StageTimes,
}

/// One frame's inputs, network outputs and posing scratch in a batch.
#[derive(Clone)]
struct FrameSlot {
    ws: InputWorkspace,
    eg_in: Vec<f32>,
    delta_in: Vec<f32>,
    rotations: Vec<Vec3>,
    translations: Vec<Vec3>,
    displacements: Vec<Vec3>,
    pose: PoseBuffers,
}

/// `count` posed-frame buffers where `inputs` re-uses posed frames, else none.
fn reusable(inputs: &MotionInputs, character: &Character, count: usize) -> Vec<PosedFrame> {
    if inputs.reuses_posed_frames() {
        vec![PosedFrame::new(character); count]
    } else {
        Vec::new()
    }
}

/// At most this many frames per window use posed frames (a fixed array of references: no
/// allocation); longer windows are posed directly.
const MAX_WINDOW: usize = 8;

/// Writes sample `j`'s rows `src: [nodes, width]` into the node-major batch
/// `dst: [nodes, batch, width]`.
fn interleave(src: &[f32], width: usize, batch: usize, j: usize, dst: &mut [f32]) {
    if width == 0 {
        return;
    }
    for (l, row) in src.chunks_exact(width).enumerate() {
        let at = (l * batch + j) * width;
        dst[at..at + width].copy_from_slice(row);
    }
}

/// What a network must look like in the runtime: its name, node count and feature sizes.
struct Expected {
    net: &'static str,
    nodes: (&'static str, usize),
    input: (&'static str, usize),
    output: usize,
}

/// The plain network of `src` over the ring graph of `adjacency`, after checking that the
/// weights fit `expected` (each mismatch an error naming the network and where its weights
/// came from).
fn build(
    src: NetSource<'_>,
    expected: Expected,
    adjacency: impl FnOnce() -> Result<Vec<Vec<u32>>>,
    precision: Precision,
) -> Result<PlainSagcn> {
    let loaded;
    let (weights, origin) = match src {
        NetSource::Weights(w) => (w, "in-memory weights".to_string()),
        NetSource::File(path) => {
            loaded = SagcnWeights::load(path)?;
            (&loaded, path.display().to_string())
        }
    };
    let fits = |what: &'static str, want: usize, got: usize| -> Result<()> {
        if want == got {
            return Ok(());
        }
        Err(RuntimeError::Mismatch {
            net: expected.net,
            origin: origin.clone(),
            what,
            expected: want,
            got,
        })
    };
    fits(expected.nodes.0, expected.nodes.1, weights.nodes)?;
    fits(expected.input.0, expected.input.1, weights.input)?;
    fits("output features", expected.output, weights.output)?;
    Ok(PlainSagcn::from_adjacency(
        weights,
        &adjacency()?,
        precision,
    )?)
}

impl GeometryRuntime {
    /// Builds EGNet (`[K, 6(F+1)]` → `[K, 6]`) and optionally DeltaNet (`[N, 3(F+1)]` →
    /// `[N, 3]`) for `character` from their plain weights; without DeltaNet the displacements
    /// are zero (EGNet-only). Errors: weights that do not fit the character or the window
    /// length (node count, feature sizes), unreadable weight files.
    pub fn new(
        character: Character,
        egnet: NetSource<'_>,
        deltanet: Option<NetSource<'_>>,
        options: RuntimeOptions,
    ) -> Result<Self> {
        let f = options.frames_before;
        let inputs = MotionInputs::new(&character, f, options.features, options.normalise)?;
        let (k, n) = (character.graph.node_count(), character.vertex_count());
        let eg_shape = Expected {
            net: "EGNet",
            nodes: ("graph nodes K", k),
            input: ("input features 6(F+1)", 6 * (f + 1)),
            output: 6,
        };
        let adjacency = || Ok(egnet_adjacency(&character));
        let eg = build(egnet, eg_shape, adjacency, options.precision)?;
        let delta = match deltanet {
            Some(src) => {
                let shape = Expected {
                    net: "DeltaNet",
                    nodes: ("template vertices N", n),
                    input: ("input features 3(F+1)", 3 * (f + 1)),
                    output: 3,
                };
                let adjacency = || deltanet_adjacency(&character);
                Some(build(src, shape, adjacency, options.precision)?)
            }
            None => None,
        };
        Ok(Self {
            ws: inputs.workspace(&character),
            eg_in: vec![0.0; inputs.eg_len(&character)],
            delta_in: vec![0.0; inputs.delta_len(&character)],
            eg_batch: vec![0.0; inputs.eg_len(&character)],
            delta_batch: vec![0.0; inputs.delta_len(&character)],
            batch_vertices: vec![Vec3::ZERO; n],
            slots: vec![FrameSlot {
                ws: inputs.workspace(&character),
                eg_in: vec![0.0; inputs.eg_len(&character)],
                delta_in: vec![0.0; inputs.delta_len(&character)],
                rotations: vec![Vec3::ZERO; k],
                translations: vec![Vec3::ZERO; k],
                displacements: vec![Vec3::ZERO; n],
                pose: PoseBuffers::new(&character),
            }],
            posed: reusable(&inputs, &character, 1 + f),
            ring: reusable(&inputs, &character, 1 + f),
            pushed: 0,
            inputs,
            egnet: eg,
            deltanet: delta,
            rotations: vec![Vec3::ZERO; k],
            translations: vec![Vec3::ZERO; k],
            displacements: vec![Vec3::ZERO; n],
            pose: PoseBuffers::new(&character),
            vertices: vec![Vec3::ZERO; n],
            skinning: options.skinning,
            character,
            times: StageTimes::default(),
        })
    }

    /// Streaming: appends the current pose `dofs: [≤ D]` and evaluates the frame. Each pose
    /// is skinned once and re-used by the next F windows (`ddc_motion::posed`).
    pub fn push(&mut self, dofs: &[f32]) -> Result<&[Vec3]> {
        self.ws.push(dofs)?;
        let frames = self.ring.len();
        if frames == 0 || frames > MAX_WINDOW {
            return self.evaluate();
        }
        let t0 = Instant::now();
        self.inputs
            .pose_frame_into(&self.character, dofs, &mut self.ring[self.pushed % frames])?;
        self.pushed += 1;
        // Window row f holds push max(pushed − frames + f, 0): the first push pads the window.
        let mut rows = [&self.ring[0]; MAX_WINDOW];
        for (f, row) in rows[..frames].iter_mut().enumerate() {
            let i = (self.pushed + f).saturating_sub(frames);
            *row = &self.ring[i % frames];
        }
        self.inputs.geometry_from_posed_into(
            &self.character,
            &mut self.ws,
            &rows[..frames],
            &mut self.eg_in,
            &mut self.delta_in,
        )?;
        self.evaluate_networks(t0)
    }

    /// Offline: evaluates frame `t` of `frames: [T][≤ D]` (window with first-frame padding).
    pub fn frame(&mut self, frames: &[Vec<f32>], t: usize) -> Result<&[Vec3]> {
        self.ws.raw.fill(frames, t)?;
        self.evaluate()
    }

    /// Allocates the buffers for [`Self::frames`] batches of up to `capacity` frames (≥ 1).
    pub fn with_batch_capacity(mut self, capacity: usize) -> Self {
        let c = capacity.max(1);
        self.egnet = self.egnet.with_batch_capacity(c);
        self.deltanet = self.deltanet.map(|d| d.with_batch_capacity(c));
        self.eg_batch.resize(self.eg_in.len() * c, 0.0);
        self.delta_batch.resize(self.delta_in.len() * c, 0.0);
        self.batch_vertices
            .resize(self.character.vertex_count() * c, Vec3::ZERO);
        let slot = self.slots[0].clone();
        self.slots.resize(c, slot);
        if let Some(p) = self.posed.first().cloned() {
            self.posed.resize(c + self.inputs.frames_before(), p);
        }
        self
    }

    /// The largest batch [`Self::frames`] accepts (1 unless [`Self::with_batch_capacity`]).
    pub fn batch_capacity(&self) -> usize {
        self.egnet.batch_capacity()
    }

    /// Offline, batched: evaluates frames `t0 .. t0 + count` of `frames: [T][≤ D]` (each with
    /// its own window, first-frame padding as in [`Self::frame`]) and returns their vertices,
    /// frame after frame, `[count · N]`, valid until the next call. Both networks run once for
    /// the batch (node-major `[nodes, count, features]`), so each weight is read once per batch
    /// rather than once per frame; the per-frame results equal [`Self::frame`]'s. Allocates
    /// nothing. [`Self::vertices`], [`Self::deformation`] and the streaming window are not
    /// updated by it; the frames' inputs and posing run in parallel (one scratch per frame).
    pub fn frames(&mut self, frames: &[Vec<f32>], t0: usize, count: usize) -> Result<&[Vec3]> {
        let capacity = self.batch_capacity();
        if count == 0 || count > capacity {
            return Err(RuntimeError::Shape {
                what: "frames per batch (1 ..= batch capacity)",
                expected: capacity,
                got: count,
            });
        }
        let t0_time = Instant::now();
        let (k, n) = (self.rotations.len(), self.displacements.len());
        let (ge, gd) = (self.eg_in.len() / k.max(1), self.delta_in.len() / n.max(1));
        let (inputs, character) = (&self.inputs, &self.character);
        let fb = inputs.frames_before();
        if t0 + count > frames.len() {
            return Err(ddc_motion::MotionError::IndexOutOfRange {
                what: "window frame",
                index: t0 + count - 1,
                bound: frames.len(),
            }
            .into());
        }
        if !self.posed.is_empty() && fb < MAX_WINDOW {
            // Each raw frame of the batch's windows is skinned once (`ddc_motion::posed`).
            let lo = t0.saturating_sub(fb);
            self.posed[..t0 + count - lo]
                .par_iter_mut()
                .enumerate()
                .try_for_each(|(i, p)| inputs.pose_frame_into(character, &frames[lo + i], p))?;
            let posed = &self.posed;
            self.slots[..count]
                .par_iter_mut()
                .enumerate()
                .try_for_each(|(j, f)| -> Result<()> {
                    let t = t0 + j;
                    f.ws.raw.fill(frames, t)?;
                    let mut rows = [&posed[0]; MAX_WINDOW];
                    for (row, u) in rows.iter_mut().zip(window_frame_indices(t, fb)) {
                        *row = &posed[u - lo];
                    }
                    inputs.geometry_from_posed_into(
                        character,
                        &mut f.ws,
                        &rows[..fb + 1],
                        &mut f.eg_in,
                        &mut f.delta_in,
                    )?;
                    Ok(())
                })?;
        } else {
            // The frames are independent: their inputs (and below, their posing) run in
            // parallel.
            self.slots[..count]
                .par_iter_mut()
                .enumerate()
                .try_for_each(|(j, f)| -> Result<()> {
                    f.ws.raw.fill(frames, t0 + j)?;
                    inputs.geometry_from_workspace_into(
                        character,
                        &mut f.ws,
                        &mut f.eg_in,
                        &mut f.delta_in,
                    )?;
                    Ok(())
                })?;
        }
        for (j, f) in self.slots[..count].iter().enumerate() {
            interleave(&f.eg_in, ge, count, j, &mut self.eg_batch);
            interleave(&f.delta_in, gd, count, j, &mut self.delta_batch);
        }
        let t1 = Instant::now();
        // The networks are independent: EGNet (500 nodes, too small to split well over the
        // threads) runs beside DeltaNet; each stage time is its own, the two overlap.
        let (egnet, deltanet) = (&mut self.egnet, &mut self.deltanet);
        let (eg_in, delta_in) = (&self.eg_batch[..k * count * ge], &self.delta_batch);
        let (eg, delta) = rayon::join(
            || -> Result<(&[f32], Duration)> {
                let out = egnet.run_batch(eg_in, count)?;
                Ok((out, t1.elapsed()))
            },
            || -> Result<Option<(&[f32], Duration)>> {
                let Some(d) = deltanet else { return Ok(None) };
                let out = d.run_batch(&delta_in[..n * count * gd], count)?;
                Ok(Some((out, t1.elapsed())))
            },
        );
        let (eg, eg_time) = eg?;
        let delta = delta?;
        let delta_time = delta.map_or(Duration::ZERO, |(_, d)| d);
        let delta = delta.map(|(out, _)| out);
        let t3 = Instant::now();
        let skinning = self.skinning;
        self.slots[..count]
            .par_iter_mut()
            .zip(self.batch_vertices[..count * n].par_chunks_mut(n.max(1)))
            .enumerate()
            .try_for_each(|(j, (f, vertices))| -> Result<()> {
                for (i, (a, t)) in f.rotations.iter_mut().zip(&mut f.translations).enumerate() {
                    let row = &eg[(i * count + j) * 6..(i * count + j + 1) * 6];
                    *a = Vec3::new(row[0], row[1], row[2]);
                    *t = Vec3::new(row[3], row[4], row[5]);
                }
                if let Some(out) = delta {
                    for (i, v) in f.displacements.iter_mut().enumerate() {
                        let row = &out[(i * count + j) * 3..(i * count + j + 1) * 3];
                        *v = Vec3::new(row[0], row[1], row[2]);
                    }
                }
                let deformation = Deformation {
                    rotations: &f.rotations,
                    translations: &f.translations,
                    displacements: if delta.is_some() {
                        &f.displacements
                    } else {
                        &[]
                    },
                };
                character.pose_into(
                    f.ws.raw.current(),
                    Vec3::ZERO,
                    Some(&deformation),
                    skinning,
                    &mut f.pose,
                    vertices,
                )?;
                Ok(())
            })?;
        let t4 = Instant::now();
        let s = &mut self.times;
        s.frames += count as u64;
        s.inputs += t1 - t0_time;
        s.egnet += eg_time;
        s.deltanet += delta_time;
        s.pose += t4 - t3;
        Ok(&self.batch_vertices[..count * n])
    }

    /// Empties the streaming window (the next push pads it again).
    pub fn reset(&mut self) {
        self.ws.raw.reset();
        self.pushed = 0;
    }

    fn evaluate(&mut self) -> Result<&[Vec3]> {
        let t0 = Instant::now();
        self.inputs.geometry_from_workspace_into(
            &self.character,
            &mut self.ws,
            &mut self.eg_in,
            &mut self.delta_in,
        )?;
        self.evaluate_networks(t0)
    }

    /// The networks and posing of the inputs in `eg_in`, `delta_in` (built since `t0`).
    fn evaluate_networks(&mut self, t0: Instant) -> Result<&[Vec3]> {
        let t1 = Instant::now();
        let eg = self.egnet.run(&self.eg_in)?;
        for ((row, a), t) in eg
            .chunks_exact(6)
            .zip(&mut self.rotations)
            .zip(&mut self.translations)
        {
            *a = Vec3::new(row[0], row[1], row[2]);
            *t = Vec3::new(row[3], row[4], row[5]);
        }
        let t2 = Instant::now();
        if let Some(d) = &mut self.deltanet {
            let out = d.run(&self.delta_in)?;
            for (row, v) in out.chunks_exact(3).zip(&mut self.displacements) {
                *v = Vec3::new(row[0], row[1], row[2]);
            }
        }
        let t3 = Instant::now();
        let deformation = Deformation {
            rotations: &self.rotations,
            translations: &self.translations,
            displacements: if self.deltanet.is_some() {
                &self.displacements
            } else {
                &[]
            },
        };
        // θ, α, z of Eq. 1 are the unnormalised current frame (the root translation is DOFs).
        self.character.pose_into(
            self.ws.raw.current(),
            Vec3::ZERO,
            Some(&deformation),
            self.skinning,
            &mut self.pose,
            &mut self.vertices,
        )?;
        let t4 = Instant::now();
        let s = &mut self.times;
        s.frames += 1;
        s.inputs += t1 - t0;
        s.egnet += t2 - t1;
        s.deltanet += t3 - t2;
        s.pose += t4 - t3;
        Ok(&self.vertices)
    }

    /// The vertices of the last evaluated frame `[N]`.
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// The last network outputs: A `[K]`, T `[K]`, D `[N]` (zero without DeltaNet).
    pub fn deformation(&self) -> (&[Vec3], &[Vec3], &[Vec3]) {
        (&self.rotations, &self.translations, &self.displacements)
    }

    /// The last network inputs M_eg `[K, 6(F+1)]` and M_delta `[N, 3(F+1)]`.
    pub fn network_inputs(&self) -> (&[f32], &[f32]) {
        (&self.eg_in, &self.delta_in)
    }

    /// The character.
    pub fn character(&self) -> &Character {
        &self.character
    }

    /// Kernel and bias bytes both networks read per frame.
    pub fn weight_bytes(&self) -> usize {
        self.egnet.weight_bytes() + self.deltanet.as_ref().map_or(0, PlainSagcn::weight_bytes)
    }

    /// The instruction set of the network loops (EGNet's).
    pub fn isa(&self) -> &'static str {
        self.egnet.isa()
    }

    /// The instruction set of DeltaNet's loops (EGNet's without DeltaNet): `"avx512+amx"`
    /// where its 16 → 16 layers run on tiles.
    pub fn deltanet_isa(&self) -> &'static str {
        self.deltanet.as_ref().unwrap_or(&self.egnet).isa()
    }

    /// Mean AMX tile products per block of 16 nodes for EGNet and DeltaNet, where a network
    /// runs on tiles ([`Precision::Bf16Amx`] on a machine with AMX).
    pub fn tile_windows(&self) -> (Option<f64>, Option<f64>) {
        (
            self.egnet.tile_windows(),
            self.deltanet.as_ref().and_then(PlainSagcn::tile_windows),
        )
    }

    /// Accumulated stage times.
    pub fn stage_times(&self) -> StageTimes {
        self.times
    }

    /// Zeroes the stage times.
    pub fn reset_stage_times(&mut self) {
        self.times = StageTimes::default();
    }

    /// Checks that `dofs` fits the character (for callers that validate up front).
    pub fn check_dofs(&self, dofs: &[f32]) -> Result<()> {
        if dofs.len() > self.character.dof_count() {
            return Err(RuntimeError::Shape {
                what: "DOFs per frame (≤ D)",
                expected: self.character.dof_count(),
                got: dofs.len(),
            });
        }
        Ok(())
    }
}
