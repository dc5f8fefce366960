//! [`GeometryRuntime`]: one frame of geometry inference with every buffer preallocated; the
//! batched offline path in `batch`, the networks' construction from plain weights in `nets`.

mod batch;
mod memo;
mod nets;

use std::time::{Duration, Instant};

use ddc_character::{Character, Deformation, PoseBuffers, Skinning};
use ddc_motion::{FeatureConfig, InputWorkspace, MotionInputs, NormaliseConfig, PosedFrame};
use glam::Vec3;
use serde::{Deserialize, Serialize};

use ddc_sagc::{IsaLevel, PlainSagcn, Precision};

use crate::{Result, RuntimeError};
use batch::FrameSlot;
use memo::PosedMemo;
use nets::{build, Expected};
pub use nets::{deltanet_adjacency, egnet_adjacency, NetSource};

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
    /// Skinning of the final pose (Eq. 3, `eq:vi`).
    #[serde(skip)]
    pub skinning: Skinning,
    /// Instruction set of the networks' loops: `None` for the best this CPU has, or a lower
    /// level (benchmarks and tests of each path); a level this CPU lacks is an error.
    #[serde(skip)]
    pub isa: Option<IsaLevel>,
}

impl Default for RuntimeOptions {
    fn default() -> Self {
        Self {
            precision: Precision::F32,
            frames_before: ddc_motion::DEFAULT_FRAMES_BEFORE,
            features: FeatureConfig::default(),
            normalise: NormaliseConfig::default(),
            skinning: Skinning::Dqs,
            isa: None,
        }
    }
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
    /// Eq. 2 + Eq. 3 (`eq:vnr`, `eq:vi`).
    pub pose: Duration,
}

/// Motion window → network inputs → EGNet + DeltaNet → Eq. 2 + 3 (`eq:vnr`, `eq:vi`) → posed
/// vertices `[N]`.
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
    /// Recent raw frames, posed, for [`Self::frame`] and [`Self::push`] (empty where the inputs
    /// cannot re-use them).
    memo: PosedMemo,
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
        let eg = build(egnet, eg_shape, adjacency, options.precision, options.isa)?;
        let delta = match deltanet {
            Some(src) => {
                let shape = Expected {
                    net: "DeltaNet",
                    nodes: ("template vertices N", n),
                    input: ("input features 3(F+1)", 3 * (f + 1)),
                    output: 3,
                };
                let adjacency = || deltanet_adjacency(&character);
                Some(build(
                    src,
                    shape,
                    adjacency,
                    options.precision,
                    options.isa,
                )?)
            }
            None => None,
        };
        let ws = inputs.workspace(&character);
        let memo_rows = if inputs.reuses_posed_frames() && f < MAX_WINDOW {
            1 + f
        } else {
            0
        };
        let memo = PosedMemo::new(&character, memo_rows, ws.raw.dof_count());
        Ok(Self {
            ws,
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
            memo,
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
        self.evaluate_window()
    }

    /// Offline: evaluates frame `t` of `frames: [T][≤ D]` (window with first-frame padding).
    pub fn frame(&mut self, frames: &[Vec<f32>], t: usize) -> Result<&[Vec3]> {
        self.ws.raw.fill(frames, t)?;
        self.evaluate_window()
    }

    /// The raw window in `ws.raw`, each of its frames posed once and re-used by the next
    /// windows (`memo`) where the inputs allow it.
    fn evaluate_window(&mut self) -> Result<&[Vec3]> {
        if self.memo.is_empty() {
            return self.evaluate();
        }
        let t0 = Instant::now();
        let count = self.ws.raw.frame_count();
        let mut slots = [0usize; MAX_WINDOW];
        self.memo.begin();
        for (f, slot) in slots[..count].iter_mut().enumerate() {
            let dofs = self.ws.raw.frame(f).unwrap_or(&[]);
            *slot = self.memo.slot(&self.inputs, &self.character, dofs)?;
        }
        let mut rows = [self.memo.frame(0); MAX_WINDOW];
        for (row, &slot) in rows.iter_mut().zip(&slots[..count]) {
            *row = self.memo.frame(slot);
        }
        self.inputs.geometry_from_posed_into(
            &self.character,
            &mut self.ws,
            &rows[..count],
            &mut self.eg_in,
            &mut self.delta_in,
        )?;
        self.evaluate_networks(t0)
    }

    /// Empties the streaming window (the next push pads it again).
    pub fn reset(&mut self) {
        self.ws.raw.reset();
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
        // The networks are independent: EGNet (500 nodes, too small to split well over the
        // threads) runs beside DeltaNet, as in a batch; each stage time is its own, the two
        // overlap.
        let (egnet, deltanet) = (&mut self.egnet, &mut self.deltanet);
        let (eg_in, delta_in) = (&self.eg_in, &self.delta_in);
        let (rotations, translations) = (&mut self.rotations, &mut self.translations);
        let displacements = &mut self.displacements;
        let (eg_time, delta_time) = rayon::join(
            || -> Result<Duration> {
                let eg = egnet.run(eg_in)?;
                for ((row, a), t) in eg.chunks_exact(6).zip(rotations).zip(translations) {
                    *a = Vec3::new(row[0], row[1], row[2]);
                    *t = Vec3::new(row[3], row[4], row[5]);
                }
                Ok(t1.elapsed())
            },
            || -> Result<Duration> {
                let Some(d) = deltanet else {
                    return Ok(Duration::ZERO);
                };
                let out = d.run(delta_in)?;
                for (row, v) in out.chunks_exact(3).zip(displacements) {
                    *v = Vec3::new(row[0], row[1], row[2]);
                }
                Ok(t1.elapsed())
            },
        );
        let (eg_time, delta_time) = (eg_time?, delta_time?);
        let t3 = Instant::now();
        let mut vertices = std::mem::take(&mut self.vertices);
        let posed = self.pose_current(true, &mut vertices);
        self.vertices = vertices;
        posed?;
        let t4 = Instant::now();
        let s = &mut self.times;
        s.frames += 1;
        s.inputs += t1 - t0;
        s.egnet += eg_time;
        s.deltanet += delta_time;
        s.pose += t4 - t3;
        Ok(&self.vertices)
    }

    /// The last frame evaluated by [`Self::frame`] or [`Self::push`] posed with EGNet's
    /// deformation alone, without DeltaNet's displacements, into `out: [N]`: the coarse
    /// geometry of the same network pass as [`Self::vertices`] (the evaluation's `eg` row
    /// without running EGNet a second time).
    pub fn coarse_vertices_into(&mut self, out: &mut Vec<Vec3>) -> Result<()> {
        out.resize(self.vertices.len(), Vec3::ZERO);
        self.pose_current(false, out)
    }

    /// Poses the current frame of the window with the last network outputs A, T (and D
    /// where `with_displacements` and DeltaNet exists) into `out: [N]`.
    fn pose_current(&mut self, with_displacements: bool, out: &mut [Vec3]) -> Result<()> {
        let deformation = Deformation {
            rotations: &self.rotations,
            translations: &self.translations,
            displacements: if with_displacements && self.deltanet.is_some() {
                &self.displacements
            } else {
                &[]
            },
        };
        // θ, α, z of Eq. 1 (`eq:character`) are the unnormalised current frame (the root
        // translation is DOFs).
        self.character.pose_into(
            self.ws.raw.current(),
            Vec3::ZERO,
            Some(&deformation),
            self.skinning,
            &mut self.pose,
            out,
        )?;
        Ok(())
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

    /// Multiply-adds of both networks per frame ([`PlainSagcn::multiply_adds`]).
    pub fn multiply_adds(&self) -> usize {
        self.egnet.multiply_adds() + self.deltanet.as_ref().map_or(0, PlainSagcn::multiply_adds)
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
