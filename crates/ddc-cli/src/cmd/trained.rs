//! The trained character shared by `ddc pose`, `ddc animate` and `ddc export`: a run (its
//! capture — `--data` overrides the one it names —, the plain weights of its newest
//! checkpoints, the fitted lighting) or a bundle written by `ddc export --format bundle`
//! ([`Trained`]), and the runtime that poses it. Also the motion that drives it: a clip of the
//! character's own DOFs as is, any other rig retargeted.

use super::motion_arg::{extension, match_dofs, read_motion};
use anyhow::{bail, Context, Result};
use ddc_character::retarget::{self, JointMap, RetargetOptions, SourceClip};
use ddc_character::Character;
use ddc_core::{Camera, Motion};
use ddc_formats::{bvh, gltf_import};
use ddc_runtime::bundle::{Bundle, Standardisation};
use ddc_runtime::{GeometryRuntime, NetSource, RuntimeOptions, TexturedRuntime};
use ddc_train::capture::Capture;
use ddc_train::pipeline::{
    latest_lighting, open_training_capture, run_capture_dir, trained_standardisation,
    trained_texnet, trained_weights, TrainedWeights,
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

    /// The run's trained character as a [`Bundle`]: the character, the networks' plain
    /// weights, the runtime settings, the training cameras with their fitted lighting, the
    /// input standardisations and the run's configuration. Named after the capture's
    /// character file.
    pub fn bundle(&self) -> Result<Bundle> {
        let (egnet, deltanet) = trained_standardisation(&self.run)?;
        let cameras: Vec<Camera> = self
            .capture
            .cameras()
            .iter()
            .map(|c| c.camera.clone())
            .collect();
        let lighting = match &self.lighting {
            Some(rows) if rows.len() == cameras.len() => Some(rows.clone()),
            Some(rows) => bail!(
                "{}: the light checkpoint has {} rows for {} training cameras",
                self.run.root().display(),
                rows.len(),
                cameras.len()
            ),
            None => None,
        };
        let character_file = &self.capture.layout().character;
        let name = character_file
            .file_stem()
            .map_or_else(|| "character".into(), |s| s.to_string_lossy().into_owned());
        Ok(Bundle {
            name,
            character: self.weights.character.clone(),
            egnet: self.weights.egnet.clone(),
            deltanet: self.weights.deltanet.clone(),
            texnet: trained_texnet(&self.run)?,
            options: self.options,
            fps: self.fps(),
            cameras,
            lighting,
            standardisation: Standardisation { egnet, deltanet },
            config: Some(self.run.config().to_toml_string()?),
        })
    }
}

/// A trained character to drive: a run folder or a bundle.
#[allow(clippy::large_enum_variant)]
pub enum Trained {
    /// A run folder and its capture.
    Run(TrainedRun),
    /// What a bundle file holds.
    Bundle(Bundle),
}

impl Trained {
    /// Reads the bundle at `path`.
    pub fn open_bundle(path: &Path) -> Result<Trained> {
        Ok(Trained::Bundle(Bundle::read(path)?))
    }

    /// The character (template, skeleton, graph, texture).
    pub fn character(&self) -> &Character {
        match self {
            Trained::Run(r) => &r.weights.character,
            Trained::Bundle(bundle) => &bundle.character,
        }
    }

    /// A runtime posing its networks on its character.
    pub fn runtime(&self) -> Result<GeometryRuntime> {
        match self {
            Trained::Run(r) => r.runtime(),
            Trained::Bundle(bundle) => Ok(bundle.runtime()?),
        }
    }

    /// Frames before the current one in the motion window.
    pub fn frames_before(&self) -> usize {
        match self {
            Trained::Run(r) => r.options.frames_before,
            Trained::Bundle(bundle) => bundle.options.frames_before,
        }
    }

    /// Frames per second of the training motions.
    pub fn fps(&self) -> f32 {
        match self {
            Trained::Run(r) => r.fps(),
            Trained::Bundle(bundle) => bundle.fps,
        }
    }

    /// `EGNet` or `EGNet + DeltaNet`, for messages.
    pub fn networks(&self) -> &'static str {
        match self {
            Trained::Run(r) => r.networks(),
            Trained::Bundle(bundle) => match bundle.deltanet {
                Some(_) => "EGNet + DeltaNet",
                None => "EGNet (the bundle has no DeltaNet)",
            },
        }
    }

    /// The training cameras at training resolution, in the order of [`Self::lighting`].
    pub fn cameras(&self) -> Vec<Camera> {
        match self {
            Trained::Run(r) => r
                .capture
                .cameras()
                .iter()
                .map(|c| c.camera.clone())
                .collect(),
            Trained::Bundle(bundle) => bundle.cameras.clone(),
        }
    }

    /// The fitted lighting, one row of 27 SH coefficients per training camera.
    pub fn lighting(&self) -> Option<&[[f32; 27]]> {
        match self {
            Trained::Run(r) => r.lighting.as_deref(),
            Trained::Bundle(bundle) => bundle.lighting.as_deref(),
        }
    }

    /// Geometry and TexNet together when a dynamic texture was trained (a run's `tex`
    /// checkpoint, a bundle's `texnet`) on DeltaNet's geometry; `None` otherwise.
    pub fn textured_runtime(&self) -> Result<Option<TexturedRuntime>> {
        match self {
            Trained::Run(r) => {
                let (Some(w), Some(_)) = (trained_texnet(&r.run)?, &r.weights.deltanet) else {
                    return Ok(None);
                };
                Ok(TexturedRuntime::with_texnet(r.runtime()?, &w)?)
            }
            Trained::Bundle(bundle) => Ok(bundle.textured_runtime()?),
        }
    }

    /// The capture folder an output must stay out of (none for a bundle).
    pub fn capture_dir(&self) -> Option<&Path> {
        match self {
            Trained::Run(r) => Some(&r.data),
            Trained::Bundle(_) => None,
        }
    }
}

/// The DOF frames `[F][D]` of `spec` for `run`'s character: a `.motion`, or a glTF clip that
/// names the character's DOFs, as is; a BVH or any other glTF clip retargeted (built-in joint
/// maps, `map` laid over them) at the training motions' frame rate, the report on stderr.
pub fn drive_motion(
    run: &Trained,
    spec: &str,
    map: Option<&Path>,
    bvh_scale: f32,
) -> Result<Motion> {
    motion_for_skeleton(&run.character().skeleton, run.fps(), spec, map, bvh_scale)
}

/// [`drive_motion`] for any `skeleton`, retargeted clips resampled at `fps` (`ddc synth
/// --character` films a clip of another rig this way).
pub fn motion_for_skeleton(
    skeleton: &ddc_core::Skeleton,
    fps: f32,
    spec: &str,
    map: Option<&Path>,
    bvh_scale: f32,
) -> Result<Motion> {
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
                    return own_dofs(skeleton, own);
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
        _ => return own_dofs(skeleton, read_motion(spec, bvh_scale)?),
    };
    let options = RetargetOptions {
        centre: true,
        ..retarget_options(&source, skeleton, map, fps)?
    };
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

/// Retargeting of `source` onto `skeleton` at `fps` with ground contact: the built-in joint
/// map between the detected rigs, with the TOML file `map` laid over it when given (over an
/// empty map when no built-in one fits).
pub fn retarget_options(
    source: &SourceClip,
    skeleton: &ddc_core::Skeleton,
    map: Option<&Path>,
    fps: f32,
) -> Result<RetargetOptions> {
    let mut options = RetargetOptions {
        fps: Some(fps),
        feet: true,
        ..RetargetOptions::default()
    };
    if let Some(path) = map {
        let mut m = retarget::built_in_map(source, skeleton).unwrap_or_else(|_| JointMap {
            origin: "no built-in map".into(),
            ..JointMap::default()
        });
        m.override_with_file(path)?;
        options.map = Some(m);
    }
    Ok(options)
}

fn own_dofs(skeleton: &ddc_core::Skeleton, motion: Motion) -> Result<Motion> {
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
    run: &Trained,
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

/// The arguments `ddc animate` and `ddc export` share: the trained character (a run and its
/// capture, or a bundle), and the motion that drives it (retargeted when it is of another rig).
#[derive(clap::Args)]
pub struct DriveArgs {
    /// A run folder written by `ddc train`.
    #[arg(long, required_unless_present = "bundle", conflicts_with = "bundle")]
    pub run: Option<PathBuf>,
    /// A bundle written by `ddc export --format bundle` (`FILE.ddcb`), instead of `--run`.
    #[arg(long)]
    pub bundle: Option<PathBuf>,
    /// The run's capture folder (default: the one the run was trained on).
    #[arg(long, conflicts_with = "bundle")]
    pub data: Option<PathBuf>,
    /// `FILE.motion`, `FILE.bvh`, or `FILE.glb[#CLIP]`; other rigs are retargeted (required,
    /// except by `ddc export --format bundle`).
    #[arg(long)]
    pub motion: Option<String>,
    /// A TOML joint map (`[joints] "source" = "bone"`) laid over the built-in maps.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Metres per BVH unit (retargeting is scale-free; only `.bvh` poses read it).
    #[arg(long, default_value_t = ddc_formats::bvh::CENTIMETRES, value_parser = super::checks::bvh_scale)]
    pub bvh_scale: f32,
}

impl DriveArgs {
    /// [`TrainedRun::open`] of `--run` on `--data`, or the bundle of `--bundle`.
    pub fn open(&self) -> Result<Trained> {
        match (&self.run, &self.bundle) {
            (_, Some(b)) => Trained::open_bundle(b),
            (Some(r), None) => Ok(Trained::Run(TrainedRun::open(r, self.data.as_deref())?)),
            (None, None) => bail!("give --run RUN or --bundle FILE.ddcb"),
        }
    }

    /// `--motion`, which `what` (e.g. `--format obj`) needs.
    pub fn motion_spec(&self, what: &str) -> Result<&str> {
        match &self.motion {
            Some(m) => Ok(m),
            None => bail!("{what} needs --motion FILE (a .motion, .bvh or .glb[#CLIP] to drive the character)"),
        }
    }

    /// [`drive_motion`] of `--motion` (with `--map`, `--bvh-scale`) for `run`; `what` names
    /// the command in the error when `--motion` is missing.
    pub fn motion(&self, run: &Trained, what: &str) -> Result<Motion> {
        let spec = self.motion_spec(what)?;
        drive_motion(run, spec, self.map.as_deref(), self.bvh_scale)
    }

    /// The files an output must not replace: the motion (and a bundle).
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut files = match &self.motion {
            Some(m) => super::checks::pose_inputs(None, m),
            None => Vec::new(),
        };
        files.extend(self.bundle.iter().cloned());
        files
    }
}
