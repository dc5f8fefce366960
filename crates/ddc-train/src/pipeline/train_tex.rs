//! Stage `tex` on a capture: TexNet on top of the frozen, finished `eg` and `delta` stages
//! (paper Sec. 3.6, Eq. 18, `eq:lossTexture`). The geometry V_fi of every training frame is
//! computed once, through the runtime from the shipped plain weights (the geometry that the
//! evaluation and any deployment see), before the first step.

use super::stage_loop::{
    finished_checkpoint, latest_checkpoint, name_salt, restore_latest, run_loop_prefetched, Draw,
    LoopSpec, StepOutcome,
};
use super::train_eg::open_training_capture;
use super::{trained_weights, PipelineError, StageProgress, StageSummary};
use crate::capture::{Capture, Rng};
use crate::run::{Preset, RunDir, TrainConfig};
use crate::stages::{StageTex, TexConfig, TexSample, TEXNET_WEIGHTS_FILE};
use ddc_core::glam::Vec3;
use ddc_core::pool::Pool;
use ddc_render::UvAtlas;
use ddc_runtime::{GeometryRuntime, NetSource, RuntimeOptions};
use ddc_texnet::{TexNetArch, TexNetWeights};
use rayon::prelude::*;
use std::path::Path;

/// TexNet's architecture for `preset` (see [`TexNetArch`]'s constructors for the measurements
/// behind each).
pub fn texnet_arch(preset: Preset) -> TexNetArch {
    match preset {
        Preset::Tiny => TexNetArch::tiny(),
        Preset::Demo => TexNetArch::demo(),
        Preset::Paper => TexNetArch::paper(),
    }
}

/// `tex` stage configuration from the run's config: the preset's architecture, the
/// `[texnet]` learning rate and photometric weight, a one-pixel erosion of the foreground masks (the render and the
/// image disagree by about a pixel along the outline at the CPU presets' resolutions).
pub fn tex_config(config: &TrainConfig) -> TexConfig {
    TexConfig {
        arch: texnet_arch(config.preset),
        learning_rate: config.texnet.lr,
        erosion: 1,
        photometric_weight: config.texnet.weights.photometric as f32,
        seed: config.seed ^ name_salt("tex"),
    }
}

/// Builds stage `tex` and restores the newest checkpoint of `run`.
pub fn load_stage_tex(capture: &Capture, run: &RunDir) -> Result<StageTex, PipelineError> {
    let character = capture.load_character(&ddc_character::load::LoadOptions::default())?;
    let texture = character.texture.as_ref().ok_or_else(|| {
        PipelineError::Invalid("the capture's character has no static texture".into())
    })?;
    let device = super::seeded_device(run, "tex");
    let stage = StageTex::new(
        character.mesh.clone(),
        texture,
        tex_config(run.config()),
        &device,
    )?;
    restore_latest(stage, run, "tex", StageTex::load)
}

/// The frozen geometry of every frame of a capture: V_fi and its vertex normals.
pub struct FrozenGeometry {
    /// V_fi per frame (index into `Capture::frames`): `[T][N]`.
    pub vertices: Vec<Vec<Vec3>>,
    /// Unit vertex normals of V_fi: `[T][N]`.
    pub normals: Vec<Vec<Vec3>>,
}

/// V_fi of every frame of `capture` from `run`'s finished `eg` and `delta` stages, through the
/// runtime (a pool of them, each posing whole windows).
pub fn frozen_geometry(capture: &Capture, run: &RunDir) -> Result<FrozenGeometry, PipelineError> {
    finished_checkpoint(run, "delta", run.config().deltanet.iterations)?;
    let weights = trained_weights(capture, run)?
        .ok_or_else(|| PipelineError::Invalid("the run has no eg checkpoint".into()))?;
    let deltanet = weights
        .deltanet
        .as_ref()
        .ok_or_else(|| PipelineError::Invalid("the run has no delta checkpoint".into()))?;
    let normalise = run.config().inputs.normalise();
    let runtimes = Pool::new(|| {
        GeometryRuntime::new(
            weights.character.clone(),
            NetSource::Weights(&weights.egnet),
            Some(NetSource::Weights(deltanet)),
            RuntimeOptions {
                normalise,
                ..RuntimeOptions::default()
            },
        )
    });
    let mesh = &weights.character.mesh;
    let frames = (0..capture.frames().len())
        .into_par_iter()
        .map(|f| {
            let window = capture.window(f)?;
            let row = window.dofs.len() - 1;
            let v = runtimes.with(|rt| rt.frame(&window.dofs, row).map(<[Vec3]>::to_vec))??;
            let n = mesh.vertex_normals(&v);
            Ok((v, n))
        })
        .collect::<Result<Vec<_>, PipelineError>>()?;
    let (vertices, normals) = frames.into_iter().unzip();
    Ok(FrozenGeometry { vertices, normals })
}

/// TexNet's input `[3(F+1) + 6, S, S]` for frame `frame` of `capture` seen from camera
/// `camera` (an index of the capture's cameras): the normal maps of the frame's motion window
/// (oldest first) and the camera map of the frame.
pub fn tex_input(
    capture: &Capture,
    geometry: &FrozenGeometry,
    atlas: &UvAtlas,
    faces: &[[u32; 3]],
    frame: usize,
    camera_centre: Vec3,
    channels: usize,
) -> Result<Vec<f32>, PipelineError> {
    let window = capture.window(frame)?;
    let normals: Vec<&[Vec3]> = window
        .frames
        .iter()
        .map(|&f| geometry.normals[f].as_slice())
        .collect();
    let mut input = vec![0.0; channels * atlas.plane()];
    ddc_render::uvmaps::texnet_input_into(
        atlas,
        faces,
        &normals,
        &geometry.vertices[frame],
        camera_centre,
        &mut input,
    )
    .map_err(|e| PipelineError::Invalid(format!("TexNet input: {e}")))?;
    Ok(input)
}

/// Trains stage `tex` of `run` (after `delta`), resuming from the newest checkpoint; each step
/// draws `texnet.batch_size` (frame, camera) samples, each with its own camera, from an RNG
/// seeded by (run seed, stage, step).
pub fn train_tex(
    data: &Path,
    run: &RunDir,
    progress: &mut dyn FnMut(&StageProgress),
) -> Result<StageSummary, PipelineError> {
    let config = run.config().clone();
    let capture = open_training_capture(data, run)?;
    let mut stage = load_stage_tex(&capture, run)?;
    let spec = LoopSpec {
        name: "tex",
        iterations: config.texnet.iterations,
        lr: config.texnet.lr,
        lr_final_fraction: config.texnet.lr_final_fraction,
        salt: name_salt("tex"),
    };
    // A finished stage only writes its summary: no geometry to compute.
    let geometry = if stage.steps() < spec.iterations {
        frozen_geometry(&capture, run)?
    } else {
        FrozenGeometry {
            vertices: Vec::new(),
            normals: Vec::new(),
        }
    };
    let character = capture.load_character(&ddc_character::load::LoadOptions::default())?;
    let mesh = &character.mesh;
    let arch = stage.config().arch.clone();
    let atlas = UvAtlas::new(&mesh.face_uvs, &mesh.uvs, arch.size as u32);
    // Drawn on the prefetch thread: one (frame, camera) view per sample and its TexNet input.
    let draw = |rng: &mut Rng| {
        (0..config.texnet.batch_size.max(1))
            .map(|_| {
                let draw = Draw::new(&capture, rng, 1, 1)?;
                let (c, f) = draw.pairs[0];
                let centre = capture.cameras()[c].camera.center();
                let input = tex_input(
                    &capture,
                    &geometry,
                    &atlas,
                    &mesh.faces,
                    f,
                    centre,
                    arch.in_channels,
                )?;
                Ok((draw, input))
            })
            .collect::<Result<Vec<_>, PipelineError>>()
    };
    let step = |stage: &mut StageTex, drawn: Vec<(Draw, Vec<f32>)>| {
        let samples: Vec<TexSample<'_>> = drawn
            .iter()
            .map(|(draw, input)| {
                let (c, f) = draw.pairs[0];
                TexSample {
                    input,
                    vertices: &geometry.vertices[f],
                    camera: &capture.cameras()[c].camera,
                    image: &draw.views[0].image,
                    mask: &draw.views[0].mask,
                }
            })
            .collect();
        let l = stage.step(&samples)?;
        Ok(StepOutcome {
            total: l.photometric,
            terms: vec![("photometric", l.photometric)],
        })
    };
    run_loop_prefetched(run, spec, &mut stage, draw, step, progress)
}

/// TexNet's plain weights of `run`'s newest `tex` checkpoint, `None` without one.
pub fn trained_texnet(run: &RunDir) -> Result<Option<TexNetWeights>, PipelineError> {
    let Some((_, dir)) = latest_checkpoint(&run.checkpoint_dir("tex"))? else {
        return Ok(None);
    };
    let path = dir.join(TEXNET_WEIGHTS_FILE);
    TexNetWeights::load(&path)
        .map(Some)
        .map_err(|e| PipelineError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
}
