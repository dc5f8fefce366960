//! The trained character of a run, shared by `ddc pose --run`, `ddc animate` and `ddc export`:
//! the run, its capture (`--data` overrides the one it names), the plain weights of its newest
//! checkpoints, the fitted lighting, and the runtime that poses it. Also the motion that drives
//! it: a clip of the character's own DOFs as is, any other rig retargeted.

use super::motion_arg::{extension, match_dofs, read_motion};
use anyhow::{bail, Context, Result};
use ddc_character::retarget::{self, JointMap, RetargetOptions, SourceClip};
use ddc_core::Motion;
use ddc_formats::{bvh, gltf_import};
use ddc_runtime::{GeometryRuntime, NetSource, RuntimeOptions};
use ddc_train::capture::Capture;
use ddc_train::pipeline::{
    latest_lighting, open_training_capture, run_capture_dir, trained_weights, TrainedWeights,
};
use ddc_train::run::RunDir;
use std::path::{Path, PathBuf};

/// A run's trained character, ready to pose.
pub struct TrainedRun {
    /// The run folder.
    pub run: RunDir,
    /// The capture folder it was opened on.
    pub data: PathBuf,
    /// Its training capture (training cameras, in the order of the lighting table).
    pub capture: Capture,
    /// Character and plain network weights of the newest checkpoints.
    pub weights: TrainedWeights,
    /// The light stage's 27 SH coefficients per training camera, when it has run.
    pub lighting: Option<Vec<[f32; 27]>>,
    /// The runtime settings the run was trained with.
    pub options: RuntimeOptions,
}

impl TrainedRun {
    /// Opens `run` on its capture (or `data`).
    pub fn open(run: &Path, data: Option<&Path>) -> Result<TrainedRun> {
        let run = RunDir::open(run)?;
        let data = run_capture_dir(&run, data)?;
        let capture = open_training_capture(&data, &run)?;
        let Some(weights) = trained_weights(&capture, &run)? else {
            bail!(
                "{}: no eg checkpoint (train stage eg first)",
                run.root().display()
            );
        };
        let lighting = latest_lighting(&run)?;
        let options = RuntimeOptions {
            normalise: run.config().inputs.normalise(),
            ..RuntimeOptions::default()
        };
        Ok(TrainedRun {
            run,
            data,
            capture,
            weights,
            lighting,
            options,
        })
    }

    /// A runtime posing EGNet (+ DeltaNet when the run has it) on this character.
    pub fn runtime(&self) -> Result<GeometryRuntime> {
        Ok(GeometryRuntime::new(
            self.weights.character.clone(),
            NetSource::Weights(&self.weights.egnet),
            self.weights.deltanet.as_ref().map(NetSource::Weights),
            self.options,
        )?)
    }

    /// `EGNet` or `EGNet + DeltaNet`, for messages.
    pub fn networks(&self) -> &'static str {
        if self.weights.deltanet.is_some() {
            "EGNet + DeltaNet"
        } else {
            "EGNet (no delta checkpoint)"
        }
    }

    /// Frames per second of the training motions (25 when they state none).
    pub fn fps(&self) -> f32 {
        self.capture
            .motions()
            .first()
            .map(|m| m.motion.fps)
            .filter(|f| f.is_finite() && *f > 0.0)
            .unwrap_or(25.0)
    }
}

/// The DOF frames `[F][D]` of `spec` for `run`'s character: a `.motion`, or a glTF clip that
/// names the character's DOFs, as is; a BVH or any other glTF clip retargeted (built-in joint
/// maps, `map` laid over them) at the training motions' frame rate, the report on stderr.
pub fn drive_motion(
    run: &TrainedRun,
    spec: &str,
    map: Option<&Path>,
    bvh_scale: f32,
) -> Result<Motion> {
    let skeleton = &run.weights.character.skeleton;
    let (file, clip) = match spec.rsplit_once('#') {
        Some((f, c)) => (f, Some(c)),
        None => (spec, None),
    };
    let ext = extension(Path::new(file));
    let source = match ext.as_str() {
        "bvh" => {
            let b = bvh::read_bvh(file, bvh_scale)?;
            SourceClip::from_bvh(file, &b)?
        }
        "glb" | "gltf" => {
            let own = read_motion(spec, bvh_scale)?;
            if let Some(first) = own.frames.first() {
                if match_dofs(skeleton, &own.dof_names, first).is_ok()
                    && own.dof_names.len() == skeleton.dofs.len()
                {
                    return own_dofs(run, own);
                }
            }
            let g = gltf_import::import(file)?;
            let index = match clip {
                None => 0,
                Some(c) => c
                    .parse::<usize>()
                    .ok()
                    .or_else(|| g.clips.iter().position(|(n, _)| n == c))
                    .with_context(|| format!("{file}: no clip {c:?}"))?,
            };
            SourceClip::from_gltf(file, &g, index)?
        }
        _ => return own_dofs(run, read_motion(spec, bvh_scale)?),
    };
    let mut options = RetargetOptions {
        fps: Some(run.fps()),
        centre: true,
        feet: true,
        ..RetargetOptions::default()
    };
    if let Some(path) = map {
        let mut m = retarget::built_in_map(&source, skeleton).unwrap_or_else(|_| JointMap {
            origin: "no built-in map".into(),
            ..JointMap::default()
        });
        m.override_with_file(path)?;
        options.map = Some(m);
    }
    let out = retarget::retarget(&source, skeleton, &options)?;
    let r = &out.report;
    eprintln!(
        "retargeted {file} ({} frames at {} fps) through {}: root scale {:.3}, rotation error mean {:.3} / max {:.3} rad",
        out.motion.frame_count(),
        out.motion.fps,
        r.map,
        r.scale,
        r.rotation_error_mean,
        r.rotation_error_max
    );
    if !r.unmapped_source.is_empty() {
        eprintln!(
            "warning: joints the map does not know (they drive nothing): {}",
            r.unmapped_source.join(", ")
        );
    }
    if !r.undriven_target.is_empty() {
        eprintln!(
            "warning: bones nothing drives (held at rest): {}",
            r.undriven_target.join(", ")
        );
    }
    for (dof, n) in &r.clamped {
        eprintln!("note: {dof} held at its limit in {n} frames");
    }
    Ok(out.motion)
}

fn own_dofs(run: &TrainedRun, motion: Motion) -> Result<Motion> {
    let skeleton = &run.weights.character.skeleton;
    let frames = motion
        .frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            match_dofs(skeleton, &motion.dof_names, f).with_context(|| format!("frame {i}"))
        })
        .collect::<Result<Vec<_>>>()?;
    if frames.is_empty() {
        bail!("the motion has no frames");
    }
    Ok(Motion {
        frames,
        dof_names: skeleton.dofs.iter().map(|d| d.name.clone()).collect(),
        ..motion
    })
}

/// Poses every frame of `motion` (`[F][D]`, the character's DOFs) through the runtime, calling
/// `each(frame, vertices)`.
pub fn pose_frames(
    run: &TrainedRun,
    motion: &Motion,
    mut each: impl FnMut(usize, &[ddc_core::glam::Vec3]) -> Result<()>,
) -> Result<()> {
    let mut runtime = run.runtime()?;
    for t in 0..motion.frame_count() {
        let v = runtime.frame(&motion.frames, t)?;
        each(t, v)?;
    }
    Ok(())
}

/// The arguments `ddc animate` and `ddc export` share: the run, its capture, and the motion
/// that drives it (retargeted when it is of another rig).
#[derive(clap::Args)]
pub struct DriveArgs {
    /// A run folder written by `ddc train`.
    #[arg(long)]
    pub run: PathBuf,
    /// The run's capture folder (default: the one the run was trained on).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// `FILE.motion`, `FILE.bvh`, or `FILE.glb[#CLIP]`; other rigs are retargeted.
    #[arg(long)]
    pub motion: String,
    /// A TOML joint map (`[joints] "source" = "bone"`) laid over the built-in maps.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Metres per BVH unit (retargeting is scale-free; only `.bvh` poses read it).
    #[arg(long, default_value_t = ddc_formats::bvh::CENTIMETRES, value_parser = super::checks::bvh_scale)]
    pub bvh_scale: f32,
}

impl DriveArgs {
    /// [`TrainedRun::open`] of `--run` on `--data`.
    pub fn open_run(&self) -> Result<TrainedRun> {
        TrainedRun::open(&self.run, self.data.as_deref())
    }

    /// [`drive_motion`] of `--motion` (with `--map`, `--bvh-scale`) for `run`.
    pub fn motion(&self, run: &TrainedRun) -> Result<Motion> {
        drive_motion(run, &self.motion, self.map.as_deref(), self.bvh_scale)
    }
}
