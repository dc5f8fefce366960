//! `window-oracle`: the run's EGNet (same architecture and inputs M_eg as its stage `eg`)
//! trained *supervised* on the `graph-fit`s ([`crate::graph_fit`]) of every training-motion
//! frame: the best a window model of this size predicts from the motion window alone.
//!
//! [`Oracle::build`] fits the embedded graph to the ground truth of every frame of the
//! capture's training and test motions (test-motion fits only give the `graph-fit` rows; they
//! never train anything), then trains a fresh EGNet (seeded by the run's seed) on the
//! training-motion frames: M_eg of each frame's motion window exactly as stage `eg` builds it
//! (`ddc_train::pipeline::frame_inputs`), and the loss
//!
//! ```text
//! L = mean over the batch, vertices and axes of (Eq. 2(EGNet(M_eg)) − Eq. 2(fit))²
//! ```
//!
//! on the deformed canonical vertices (Eq. 2, `eq:vnr`, D = 0): the squared distance to the
//! fitted mesh in metres², independent of the frame's pose because DQS moves each vertex
//! rigidly, and blind to how the fit parametrises its rotations. Fixed schedule
//! ([`OracleOptions`]): Adam, batches of random training frames drawn from a generator
//! seeded by the run's seed and the step, the learning rate decaying by a cosine from
//! `learning_rate` to `final_learning_rate`. The trained network is exported as plain weights
//! (batch norm with its running statistics) and evaluated through `ddc-runtime` like `eg`.
//!
//! Nothing here writes where training reads: [`Oracle::save`] writes under the run's
//! `eval/window-oracle/` folder ([`ORACLE_DIR`]).

use crate::error::EvalError;
use crate::eval::Geometries;
use crate::rows::Method;
use ddc_character::Character;
use ddc_runtime::{GeometryRuntime, NetSource, RuntimeOptions};
use std::sync::Mutex;
use crate::graph_fit::{GraphFit, GraphFitOptions, GraphFitter};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use ddc_core::glam::Vec3;
use ddc_core::rng::SplitMix64;
use ddc_groundtruth::GroundTruth;
use ddc_learn::model::TensorCharacter;
use ddc_learn::nets::{split_egnet_output, Sagcn};
use ddc_sagc::SagcnWeights;
use ddc_train::capture::{Capture, LoadOptions, Split};
use ddc_train::pipeline::stage_loop::name_salt;
use ddc_train::pipeline::{eg_config, frame_inputs, motion_inputs, open_training_capture};
use ddc_train::run::RunDir;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Where [`Oracle::save`] writes inside a run folder: `eval/window-oracle`.
pub const ORACLE_DIR: &str = "eval/window-oracle";

/// The window oracle's training schedule and the graph fit it learns from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OracleOptions {
    /// Adam steps.
    pub steps: u64,
    /// Frames per step.
    pub batch_size: usize,
    /// Learning rate of the first step.
    pub learning_rate: f64,
    /// Learning rate of the last step (cosine decay in between).
    pub final_learning_rate: f64,
    /// How each frame's graph fit is computed.
    pub graph_fit: GraphFitOptions,
}

impl Default for OracleOptions {
    fn default() -> Self {
        OracleOptions {
            steps: 3000,
            batch_size: 8,
            learning_rate: 1e-3,
            final_learning_rate: 1e-5,
            graph_fit: GraphFitOptions::default(),
        }
    }
}

impl OracleOptions {
    /// The learning rate of step `s` (0-based): `learning_rate` at 0, `final_learning_rate`
    /// at the last step, a cosine between.
    pub fn learning_rate_at(&self, s: u64) -> f64 {
        let span = self.steps.saturating_sub(1).max(1) as f64;
        let x = (s as f64 / span).clamp(0.0, 1.0);
        let (a, b) = (self.learning_rate, self.final_learning_rate);
        b + (a - b) * 0.5 * (1.0 + (std::f64::consts::PI * x).cos())
    }
}

/// What [`Oracle::build`] is doing, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OracleProgress {
    /// `"graph-fit"` (fitting frames) or `"window-oracle"` (training steps).
    pub phase: &'static str,
    /// Frames fitted or steps taken.
    pub done: u64,
    /// Of how many.
    pub total: u64,
    /// Training: the step's root-mean-square vertex distance to the fits, mm.
    pub rms_mm: Option<f64>,
}

/// What building the oracle did and measured.
#[derive(Debug, Clone, PartialEq)]
pub struct OracleSummary {
    /// Frames fitted (training and test motions).
    pub fitted_frames: usize,
    /// Wall time of the fits, seconds.
    pub fit_seconds: f64,
    /// Mean over the training frames of the fits' RMS distance to the ground truth, mm.
    pub fit_rms_mm: f64,
    /// Training frames the network learned from.
    pub train_frames: usize,
    /// The schedule.
    pub options: OracleOptions,
    /// Wall time of the training, seconds.
    pub train_seconds: f64,
    /// (last step of the window, mean RMS mm of the window) over twenty equal windows of
    /// steps: the loss curve.
    pub curve: Vec<(u64, f64)>,
    /// Mean RMS (mm) of the last tenth of the steps over that of the tenth before: near 1
    /// when the loss has plateaued.
    pub plateau_ratio: f64,
}

/// The graph fits of a capture's frames and the window oracle trained on them.
pub struct Oracle {
    fitter: GraphFitter,
    fits: HashMap<(String, i64), GraphFit>,
    egnet: SagcnWeights,
    summary: OracleSummary,
}

/// The frames a fit is made for: motion name, frame id, DOFs `[D]`.
type FrameKey = (String, i64, Vec<f32>);

/// Every frame of `capture` as (motion name, frame id, DOFs).
fn frame_keys(capture: &Capture) -> Vec<FrameKey> {
    capture
        .frames()
        .iter()
        .map(|r| {
            let m = &capture.motions()[r.motion];
            let dofs = m.motion.frames.get(r.row).cloned().unwrap_or_default();
            (m.name.clone(), r.frame_id, dofs)
        })
        .collect()
}

impl Oracle {
    /// Fits the graph to every ground-truth frame of the capture's training and test motions
    /// and trains the window oracle on the training ones (see the module docs); `progress` is
    /// called after each block of fits and each step. Errors: a capture without
    /// `groundTruth/`, a run without training frames, what the networks reject.
    pub fn build(
        data: &Path,
        run: &RunDir,
        options: &OracleOptions,
        progress: &mut dyn FnMut(&OracleProgress),
    ) -> Result<Oracle, EvalError> {
        let train = open_training_capture(data, run)?;
        let character = train.load_character(&ddc_character::load::LoadOptions::default())?;
        let fitter = GraphFitter::new(&character, options.graph_fit)?;
        let test_options = LoadOptions {
            frames: Split::Test,
            resolution: Some(run.config().data.resolution),
            cache_dir: Some(run.cache_dir()),
            ..LoadOptions::default()
        };
        let test = Capture::open(data, &test_options).ok();
        let mut keys = frame_keys(&train);
        let train_count = keys.len();
        keys.extend(test.as_ref().map(frame_keys).unwrap_or_default());
        let mut names: Vec<&str> = keys.iter().map(|k| k.0.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        let truth = GroundTruth::load(data, &names)?.ok_or_else(|| {
            EvalError::Invalid(format!(
                "{}: the oracle needs the capture's ground truth (groundTruth/)",
                data.display()
            ))
        })?;
        let t0 = Instant::now();
        let mut fits = HashMap::new();
        let mut train_rms = Vec::new();
        let total = keys.len() as u64;
        for (b, block) in keys.chunks(32).enumerate() {
            let fitted = block
                .par_iter()
                .map(|(name, id, dofs)| match truth.positions(name, *id) {
                    Some(x) => fitter.fit(dofs, x).map(Some),
                    None => Ok(None),
                })
                .collect::<Result<Vec<_>, EvalError>>()?;
            for (i, (key, fit)) in block.iter().zip(fitted).enumerate() {
                let Some(fit) = fit else { continue };
                if b * 32 + i < train_count {
                    train_rms.push(fit.rms_m * 1e3);
                }
                fits.insert((key.0.clone(), key.1), fit);
            }
            progress(&OracleProgress {
                phase: "graph-fit",
                done: (b * 32 + block.len()) as u64,
                total,
                rms_mm: None,
            });
        }
        let fit_seconds = t0.elapsed().as_secs_f64();
        let train_keys = &keys[..train_count];
        let (egnet, trained) = train_oracle(&fitter, &fits, &train, train_keys, run, options, progress)?;
        let summary = OracleSummary {
            fitted_frames: fits.len(),
            fit_seconds,
            fit_rms_mm: train_rms.iter().sum::<f64>() / train_rms.len().max(1) as f64,
            train_frames: trained.frames,
            options: *options,
            train_seconds: trained.seconds,
            curve: curve(&trained.rms, 20),
            plateau_ratio: plateau_ratio(&trained.rms),
        };
        Ok(Oracle {
            fitter,
            fits,
            egnet,
            summary,
        })
    }

    /// The graph fit of frame `frame_id` of motion `motion`, where it was fitted.
    pub fn fit(&self, motion: &str, frame_id: i64) -> Option<&GraphFit> {
        self.fits.get(&(motion.to_string(), frame_id))
    }

    /// The fitter (character and options).
    pub fn fitter(&self) -> &GraphFitter {
        &self.fitter
    }

    /// The trained window oracle's plain weights (an EGNet, as a checkpoint stores it).
    pub fn egnet(&self) -> &SagcnWeights {
        &self.egnet
    }

    /// What building it did and measured.
    pub fn summary(&self) -> &OracleSummary {
        &self.summary
    }

    /// Writes the oracle's EGNet (`egnet.safetensors`) into `<run>/eval/window-oracle/`
    /// (created) and returns the folder. Nothing reads it back: it is for inspection (e.g.
    /// `ddc pose` with these weights).
    pub fn save(&self, run: &RunDir) -> Result<PathBuf, EvalError> {
        let dir = run.root().join(ORACLE_DIR);
        std::fs::create_dir_all(&dir).map_err(|e| EvalError::Io {
            path: dir.display().to_string(),
            message: e.to_string(),
        })?;
        let path = dir.join("egnet.safetensors");
        self.egnet.save(&path).map_err(|e| EvalError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Ok(dir)
    }
}

/// What training the window oracle measured.
struct Trained {
    /// Training frames with a fit.
    frames: usize,
    /// Wall time, seconds.
    seconds: f64,
    /// Each step's RMS vertex distance to the fits, mm.
    rms: Vec<f64>,
}

/// Trains the window oracle on the fitted frames among `keys` (the frames of `train`, in its
/// frame order); returns its plain weights.
fn train_oracle(
    fitter: &GraphFitter,
    fits: &HashMap<(String, i64), GraphFit>,
    train: &Capture,
    keys: &[FrameKey],
    run: &RunDir,
    options: &OracleOptions,
    progress: &mut dyn FnMut(&OracleProgress),
) -> Result<(SagcnWeights, Trained), EvalError> {
    let character = fitter.character();
    let inputs = motion_inputs(character)?;
    let mut features = Vec::new();
    let mut targets = Vec::new();
    for (f, key) in keys.iter().enumerate() {
        let Some(fit) = fits.get(&(key.0.clone(), key.1)) else {
            continue;
        };
        let (sample, _) = frame_inputs(train, &inputs, character, f)?;
        features.push(sample.features);
        let y = fitter.canonical(fit)?;
        targets.push(y.iter().flat_map(|v| v.to_array()).collect::<Vec<f32>>());
    }
    if features.is_empty() {
        return Err(EvalError::Invalid(
            "the oracle has no training frame with ground truth".into(),
        ));
    }
    let config = eg_config(run.config()).net;
    let device = Device::flex().autodiff();
    let seed = run.config().seed ^ name_salt("window-oracle");
    device.seed(seed);
    let adjacency = ddc_runtime::egnet_adjacency(character);
    let mut net = Sagcn::from_adjacency(&config, &adjacency, &device)?;
    let model = TensorCharacter::new(character, &device)?;
    let mut optim = AdamConfig::new().init();
    let (k, h, n) = (
        character.graph.node_count(),
        config.input,
        character.vertex_count(),
    );
    let b = options.batch_size.max(1);
    let t0 = Instant::now();
    let mut rms = Vec::with_capacity(options.steps as usize);
    for s in 0..options.steps {
        let mut rng = SplitMix64::for_stream(seed, s);
        let frames: Vec<usize> = (0..b).map(|_| rng.below(features.len())).collect();
        let x: Vec<f32> = frames.iter().flat_map(|&f| features[f].iter().copied()).collect();
        let y: Vec<f32> = frames.iter().flat_map(|&f| targets[f].iter().copied()).collect();
        let x = Tensor::from_data(TensorData::new(x, [b, k, h]), &device);
        let y = Tensor::from_data(TensorData::new(y, [b, n, 3]), &device);
        let (a, t) = split_egnet_output(net.forward(x)?);
        let loss = (model.deform(a, t, None)? - y).square().mean();
        let value = loss
            .clone()
            .into_data()
            .try_into_vec::<f32>()
            .ok()
            .and_then(|v| v.first().copied())
            .unwrap_or(f32::NAN);
        if !value.is_finite() {
            return Err(EvalError::Invalid(format!(
                "window oracle: non-finite loss at step {}",
                s + 1
            )));
        }
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(options.learning_rate_at(s), net, grads);
        // The mean over axes of a squared distance: RMS distance = √(3 · mean).
        let r = (3.0 * f64::from(value)).sqrt() * 1e3;
        rms.push(r);
        progress(&OracleProgress {
            phase: "window-oracle",
            done: s + 1,
            total: options.steps,
            rms_mm: Some(r),
        });
    }
    let trained = Trained {
        frames: features.len(),
        seconds: t0.elapsed().as_secs_f64(),
        rms,
    };
    Ok((net.plain_weights()?, trained))
}

/// Mean of the last tenth of `rms` over the mean of the tenth before (NaN under 20 values).
fn plateau_ratio(rms: &[f64]) -> f64 {
    let tenth = rms.len() / 10;
    if tenth == 0 {
        return f64::NAN;
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let end = rms.len();
    mean(&rms[end - tenth..]) / mean(&rms[end - 2 * tenth..end - tenth])
}

/// Means of `values` over `windows` equal consecutive windows: (last index + 1, mean).
fn curve(values: &[f64], windows: usize) -> Vec<(u64, f64)> {
    let w = values.len().div_ceil(windows.max(1)).max(1);
    values
        .chunks(w)
        .enumerate()
        .map(|(i, c)| {
            let end = (i * w + c.len()) as u64;
            (end, c.iter().sum::<f64>() / c.len() as f64)
        })
        .collect()
}

/// The oracle's methods in the evaluation: its fits, and its EGNet in one runtime per rayon
/// thread (posed like `eg`: plain weights, batch norm with its running statistics).
pub(crate) struct OracleRuns<'a> {
    oracle: &'a Oracle,
    runtimes: Vec<Mutex<GeometryRuntime>>,
}

impl<'a> OracleRuns<'a> {
    /// Runtimes of the oracle's EGNet for `character`, one per rayon thread.
    pub(crate) fn new(oracle: &'a Oracle, character: &Character) -> Result<Self, EvalError> {
        let runtimes = (0..rayon::current_num_threads().max(1))
            .map(|_| {
                GeometryRuntime::new(
                    character.clone(),
                    NetSource::Weights(&oracle.egnet),
                    None,
                    RuntimeOptions::default(),
                )
                .map(Mutex::new)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(OracleRuns { oracle, runtimes })
    }

    /// Appends the `graph-fit` geometry `[N]` of frame `frame_id` of motion `name` (where it
    /// has ground truth `truth: [N]`; the oracle's fit, or one made now for a frame it did not
    /// fit) and the `window-oracle` geometry of row `row` of `motion: [T][D]`.
    pub(crate) fn push(
        &self,
        name: &str,
        frame_id: i64,
        truth: Option<&[Vec3]>,
        motion: &[Vec<f32>],
        row: usize,
        out: &mut Geometries,
    ) -> Result<(), EvalError> {
        let dofs = motion.get(row).ok_or_else(|| {
            EvalError::Invalid(format!("{name}: motion row {row} of {}", motion.len()))
        })?;
        if let Some(truth) = truth {
            let fitter = &self.oracle.fitter;
            let posed = match self.oracle.fit(name, frame_id) {
                Some(fit) => fitter.pose(dofs, fit)?,
                None => fitter.pose(dofs, &fitter.fit(dofs, truth)?)?,
            };
            out.push((Method::GraphFit, posed));
        }
        let slot = rayon::current_thread_index().unwrap_or(0) % self.runtimes.len();
        let mut rt = self.runtimes[slot]
            .lock()
            .map_err(|_| EvalError::Invalid("a runtime panicked".into()))?;
        out.push((Method::WindowOracle, rt.frame(motion, row)?.to_vec()));
        Ok(())
    }
}
