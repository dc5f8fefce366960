//! [`Model`]: what a server shows — the character, its networks as plain weights, the runtime
//! options they were trained with and the motions to play — and the validation of pose
//! requests ([`PoseInput`]).

use std::path::Path;

use ddc_character::Character;
use ddc_core::JointKind;
use ddc_runtime::{GeometryRuntime, NetSource, RuntimeOptions, SagcnWeights};
use ddc_train::capture::{Capture, LoadOptions, MotionSplit};
use ddc_train::pipeline::{open_training_capture, run_capture_dir, trained_weights};
use ddc_train::run::RunDir;
use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::api::ApiError;
use crate::{Result, ServeError};

/// Frames per second of a motion that carries none (Skeletool's convention).
pub const DEFAULT_FPS: f32 = 25.0;

/// One motion the page can play.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionClip {
    /// Name, unique among the model's motions (the `motion` of a request).
    pub name: String,
    /// The capture split it comes from (`train`, `test`, `unseen-kind`; `custom` otherwise).
    pub split: String,
    /// Frames per second of playback.
    pub fps: f32,
    /// DOF values `[T][D]`, in the skeleton's DOF order.
    pub frames: Vec<Vec<f32>>,
}

/// One slider of the page: a DOF with its range and rest value, in DOF units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DofInfo {
    /// The skeleton's DOF name.
    pub name: String,
    /// Lower end of the slider (the DOF's limit where it has one).
    pub min: f32,
    /// Upper end of the slider.
    pub max: f32,
    /// Rest-pose value (the slider's start).
    pub value: f32,
    /// Whether the DOF drives a prismatic (translation) joint.
    pub translation: bool,
}

/// A validated pose request: what `POST /api/pose` evaluates.
#[derive(Clone, Debug, PartialEq)]
pub enum PoseInput {
    /// A DOF vector `[D]`, posed as the last frame of a window of itself repeated (a still
    /// pose: no motion history).
    Dofs(Vec<f32>),
    /// Frame `frame` of motion `motion` (an index into [`Model::motions`]), with its real
    /// window (first-frame padding at the start).
    Motion {
        /// Index into [`Model::motions`].
        motion: usize,
        /// Frame, `< T`.
        frame: usize,
    },
}

/// The JSON body of `POST /api/pose`: exactly one of `dofs` or `motion` (with `frame`,
/// default 0).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseBody {
    dofs: Option<Vec<f64>>,
    motion: Option<String>,
    frame: Option<i64>,
}

/// Everything a server needs to pose the character: see the module docs.
pub struct Model {
    character: Character,
    egnet: SagcnWeights,
    deltanet: Option<SagcnWeights>,
    options: RuntimeOptions,
    motions: Vec<MotionClip>,
    dofs: Vec<DofInfo>,
    texture_png: Option<Vec<u8>>,
}

/// The slider of DOF `d` of `character`.
fn dof_info(character: &Character, d: usize) -> DofInfo {
    let dof = &character.skeleton.dofs[d];
    let rest = character.rest_pose.get(d).copied().unwrap_or(0.0);
    let prismatic = dof.joints.iter().find(|(j, _)| {
        character
            .skeleton
            .joints
            .get(*j)
            .is_some_and(|jt| jt.kind == JointKind::Prismatic)
    });
    let (min, max) = match (dof.limits, prismatic) {
        (Some((lo, hi)), _) if lo.is_finite() && hi.is_finite() && lo < hi => (lo, hi),
        // One metre either way: the DOF's weight converts its units to metres.
        (_, Some((_, w))) if w.abs() > 1e-9 => (rest - 1.0 / w.abs(), rest + 1.0 / w.abs()),
        _ => (rest - std::f32::consts::PI, rest + std::f32::consts::PI),
    };
    DofInfo {
        name: dof.name.clone(),
        min,
        max,
        value: rest,
        translation: prismatic.is_some(),
    }
}

impl Model {
    /// A model of `character` with EGNet (and optionally DeltaNet) from plain weights,
    /// evaluated with `options` (the window length and normalisation they were trained with).
    /// Errors: weights that do not fit the character, motions whose frames do not have the
    /// skeleton's DOF count or hold non-finite values, duplicate motion names.
    pub fn new(
        character: Character,
        egnet: SagcnWeights,
        deltanet: Option<SagcnWeights>,
        options: RuntimeOptions,
        motions: Vec<MotionClip>,
    ) -> Result<Model> {
        let d = character.dof_count();
        for (i, m) in motions.iter().enumerate() {
            if m.name.is_empty() || motions[..i].iter().any(|o| o.name == m.name) {
                return Err(ServeError::Invalid(format!(
                    "motion {i}: the name {:?} is empty or used twice",
                    m.name
                )));
            }
            if m.frames.is_empty() {
                return Err(ServeError::Invalid(format!("motion {}: no frames", m.name)));
            }
            if let Some((t, f)) = m.frames.iter().enumerate().find(|(_, f)| f.len() != d) {
                return Err(ServeError::Invalid(format!(
                    "motion {}: frame {t} has {} DOFs, the skeleton {d}",
                    m.name,
                    f.len()
                )));
            }
            if let Some(t) = m
                .frames
                .iter()
                .position(|f| f.iter().any(|v| !v.is_finite()))
            {
                return Err(ServeError::Invalid(format!(
                    "motion {}: frame {t} holds a non-finite DOF value",
                    m.name
                )));
            }
            if !(m.fps.is_finite() && m.fps > 0.0) {
                return Err(ServeError::Invalid(format!(
                    "motion {}: fps {} is not positive",
                    m.name, m.fps
                )));
            }
        }
        let texture_png = match &character.texture {
            Some(t) => Some(encode_png(t)?),
            None => None,
        };
        let dofs = (0..d).map(|i| dof_info(&character, i)).collect();
        let model = Model {
            character,
            egnet,
            deltanet,
            options,
            motions,
            dofs,
            texture_png,
        };
        // Fail here, not on the first request, when the weights do not fit.
        model.runtime()?;
        Ok(model)
    }

    /// The trained character of the run folder `run` (its newest `eg` and, where there is
    /// one, `delta` checkpoint), with the capture's motions of every split: the run's
    /// capture, or `data` when given. Errors name the folder: no `eg` checkpoint, a run that
    /// names no capture, unreadable files.
    pub fn from_run(run: &Path, data: Option<&Path>) -> Result<Model> {
        let run = RunDir::open(run)?;
        let data = run_capture_dir(&run, data)?;
        let capture = open_training_capture(&data, &run)?;
        let Some(weights) = trained_weights(&capture, &run)? else {
            return Err(ServeError::Invalid(format!(
                "{}: no eg checkpoint (train stage eg first)",
                run.root().display()
            )));
        };
        let options = RuntimeOptions {
            normalise: run.config().inputs.normalise(),
            ..RuntimeOptions::default()
        };
        let motions = capture_motions(&data, &capture)?;
        Model::new(
            weights.character,
            weights.egnet,
            weights.deltanet,
            options,
            motions,
        )
    }

    /// The trained character of the bundle `path` (`ddc export --format bundle`), without
    /// motions (the viewer's sliders pose it). Errors name the file and the part of it.
    pub fn from_bundle(path: &Path) -> Result<Model> {
        let b = ddc_runtime::Bundle::read(path)?;
        Model::new(b.character, b.egnet, b.deltanet, b.options, Vec::new())
    }

    /// A fresh runtime of the model's networks (the pool holds a few).
    pub fn runtime(&self) -> Result<GeometryRuntime> {
        Ok(GeometryRuntime::new(
            self.character.clone(),
            NetSource::Weights(&self.egnet),
            self.deltanet.as_ref().map(NetSource::Weights),
            self.options,
        )?)
    }

    /// The character (template, skeleton, graph, texture).
    pub fn character(&self) -> &Character {
        &self.character
    }

    /// The motions to play.
    pub fn motions(&self) -> &[MotionClip] {
        &self.motions
    }

    /// One slider per DOF, in skeleton order.
    pub fn dofs(&self) -> &[DofInfo] {
        &self.dofs
    }

    /// The runtime options.
    pub fn options(&self) -> &RuntimeOptions {
        &self.options
    }

    /// Whether DeltaNet's displacements are part of the pose.
    pub fn has_deltanet(&self) -> bool {
        self.deltanet.is_some()
    }

    /// The static texture as a PNG file, when the character has one.
    pub fn texture_png(&self) -> Option<&[u8]> {
        self.texture_png.as_deref()
    }

    /// The motion named `name`.
    pub fn motion_index(&self, name: &str) -> Option<usize> {
        self.motions.iter().position(|m| m.name == name)
    }

    /// Checks a pose request body (JSON, see [`crate::api`]) against the skeleton and the
    /// motions: malformed JSON → 400; neither or both of `dofs` and `motion`, a DOF count
    /// other than D, a non-finite value, a frame out of range → 422; an unknown motion → 404.
    pub fn parse_pose(&self, body: &[u8]) -> Result<PoseInput, ApiError> {
        let body: PoseBody = serde_json::from_slice(body)
            .map_err(|e| ApiError::bad_request(format!("malformed pose request: {e}")))?;
        match (body.dofs, body.motion) {
            (Some(dofs), None) => {
                if body.frame.is_some() {
                    return Err(ApiError::unprocessable(
                        "\"frame\" goes with \"motion\", not with \"dofs\"",
                    ));
                }
                self.check_dofs(&dofs).map(PoseInput::Dofs)
            }
            (None, Some(name)) => {
                let motion = self
                    .motion_index(&name)
                    .ok_or_else(|| ApiError::not_found(format!("no motion named {name:?}")))?;
                let frame = self.check_frame(motion, body.frame.unwrap_or(0))?;
                Ok(PoseInput::Motion { motion, frame })
            }
            _ => Err(ApiError::unprocessable(
                "give exactly one of \"dofs\" (a DOF vector) or \"motion\" (a motion name)",
            )),
        }
    }

    /// `dofs` as `f32` when there are D of them, all finite.
    pub fn check_dofs(&self, dofs: &[f64]) -> Result<Vec<f32>, ApiError> {
        let d = self.character.dof_count();
        if dofs.len() != d {
            return Err(ApiError::unprocessable(format!(
                "\"dofs\" has {} values, the skeleton has {d} DOFs",
                dofs.len()
            )));
        }
        let out: Vec<f32> = dofs.iter().map(|&v| v as f32).collect();
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            return Err(ApiError::unprocessable(format!(
                "\"dofs\"[{i}] ({}, DOF {}) is not a finite f32",
                dofs[i], self.dofs[i].name
            )));
        }
        Ok(out)
    }

    /// `frame` when it is a frame of motion `motion`.
    pub fn check_frame(&self, motion: usize, frame: i64) -> Result<usize, ApiError> {
        let m = &self.motions[motion];
        match usize::try_from(frame) {
            Ok(f) if f < m.frames.len() => Ok(f),
            _ => Err(ApiError::unprocessable(format!(
                "frame {frame} out of range: motion {:?} has {} frames",
                m.name,
                m.frames.len()
            ))),
        }
    }

    /// Evaluates `input` on `runtime` (one of [`Self::runtime`]'s): the posed, deformed
    /// vertices `[N]`.
    pub fn pose<'r>(
        &self,
        runtime: &'r mut GeometryRuntime,
        input: &PoseInput,
    ) -> Result<&'r [Vec3]> {
        match input {
            PoseInput::Dofs(dofs) => {
                let window = vec![dofs.clone(); self.options.frames_before + 1];
                Ok(runtime.frame(&window, window.len() - 1)?)
            }
            PoseInput::Motion { motion, frame } => {
                let clip = self.motions.get(*motion).ok_or_else(|| {
                    ServeError::Invalid(format!("motion index {motion} out of range"))
                })?;
                Ok(runtime.frame(&clip.frames, *frame)?)
            }
        }
    }
}

/// `image` as a PNG file in memory.
fn encode_png(image: &image::RgbImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| ServeError::Invalid(format!("encoding the texture as PNG: {e}")))?;
    Ok(out.into_inner())
}

/// Every motion of the capture at `root`: the training split of `train` (already open), then
/// the held-out splits where the capture has a manifest.
fn capture_motions(root: &Path, train: &Capture) -> Result<Vec<MotionClip>> {
    let fps = |m: &ddc_core::Motion| {
        let manifest = train.manifest().map_or(0.0, |m| m.fps);
        [m.fps, manifest, DEFAULT_FPS]
            .into_iter()
            .find(|f| f.is_finite() && *f > 0.0)
            .unwrap_or(DEFAULT_FPS)
    };
    let clip = |split: MotionSplit, m: &ddc_train::capture::CaptureMotion| MotionClip {
        name: m.name.clone(),
        split: split.name().to_string(),
        fps: fps(&m.motion),
        frames: m.motion.frames.clone(),
    };
    let mut out: Vec<MotionClip> = train
        .motions()
        .iter()
        .map(|m| clip(MotionSplit::Train, m))
        .collect();
    let Some(manifest) = train.manifest() else {
        return Ok(out);
    };
    for split in [MotionSplit::Test, MotionSplit::UnseenKind] {
        if !manifest.motions.iter().any(|m| m.split == split.name()) {
            continue;
        }
        let options = LoadOptions {
            frames: split,
            verify_files: false,
            ..LoadOptions::default()
        };
        let held_out = Capture::open(root, &options)?;
        for m in held_out.motions() {
            if !out.iter().any(|o| o.name == m.name) {
                out.push(clip(split, m));
            }
        }
    }
    Ok(out)
}
