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
//! L = mean over the batch and the vertices of ‖Eq. 2(EGNet(M_eg)) − Eq. 2(fit)‖²
//! ```
//!
//! on the deformed canonical vertices (Eq. 2, `eq:vnr`, D = 0): the squared distance to the
//! fitted mesh in metres², independent of the frame's pose because DQS moves each vertex
//! rigidly, and blind to how the fit parametrises its rotations. Fixed schedule
//! ([`OracleOptions`]): Adam, batches of random training frames drawn from a generator
//! seeded by the run's seed and the step, the learning rate decaying by a cosine from
//! `learning_rate` to `final_learning_rate`. For the optimiser the inputs are standardised
//! per node and feature over the training frames (a node's features move little from frame
//! to frame against their size: on the tiny capture, 600 steps unstandardised ended at
//! 10.3 / 13.1 mm RMS to the fits on the training / test motions, standardised at
//! 7.8 / 10.6); since SAGC's kernels belong to the source node, the standardisation folds
//! exactly into the first layer's kernels and biases, so the exported network is an EGNet of
//! the same architecture on the same raw M_eg (checked on a training frame,
//! [`OracleSummary::fold_max_abs`]). It is exported as plain weights (batch norm with its
//! running statistics) and evaluated through `ddc-runtime` like `eg`.
//!
//! Nothing here writes where training reads: [`Oracle::save`] writes under the run's
//! `eval/window-oracle/` folder ([`ORACLE_DIR`]).

mod runs;
mod train;

pub(crate) use runs::OracleRuns;

use crate::error::EvalError;
use crate::graph_fit::{GraphFit, GraphFitOptions, GraphFitter};
use ddc_groundtruth::GroundTruth;
use ddc_sagc::SagcnWeights;
use ddc_train::capture::{Capture, LoadOptions, MotionSplit};
use ddc_train::pipeline::{open_training_capture, run_capture_options};
use ddc_train::run::RunDir;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use train::{plateau_ratio, train_oracle, window_rms_mm};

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

/// The fixed schedule: 4000 Adam steps of 8 frames, learning rate 1e-2 → 1e-4 (cosine). On
/// the tiny capture (360 training frames) the RMS distance to the fits, training / test
/// motions, was 7.8 / 10.6 mm after 600 steps, 6.2 / 9.4 after 2000 and 5.3 / 8.9 after 4000,
/// whose last tenth of steps has the loss of the tenth before (ratio 1.006).
impl Default for OracleOptions {
    fn default() -> Self {
        OracleOptions {
            steps: 4000,
            batch_size: 8,
            learning_rate: 1e-2,
            final_learning_rate: 1e-4,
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
    /// Largest output difference between the exported network on raw M_eg and the trained
    /// one on standardised M_eg (the check of folding the standardisation into the first
    /// layer; ~1e-6).
    pub fold_max_abs: f64,
    /// The trained window oracle's RMS vertex distance to the fits over the training frames
    /// (exported network, inference mode), mm.
    pub train_window_rms_mm: Option<f64>,
    /// The same over the test-motion frames (never trained on), mm.
    pub test_window_rms_mm: Option<f64>,
}

/// The graph fits of a capture's frames and the window oracle trained on them.
pub struct Oracle {
    fitter: GraphFitter,
    fits: HashMap<(String, i64), GraphFit>,
    egnet: SagcnWeights,
    summary: OracleSummary,
}

/// The frames a fit is made for: motion name, frame id, DOFs `[D]`.
pub(super) type FrameKey = (String, i64, Vec<f32>);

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
            frames: MotionSplit::Test,
            ..run_capture_options(run)
        };
        let test = match Capture::open(data, &test_options) {
            Ok(c) => Some(c),
            Err(e) if e.is_no_such_split() => None,
            Err(e) => return Err(e.into()),
        };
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
        let (egnet, trained) =
            train_oracle(&fitter, &fits, &train, train_keys, run, options, progress)?;
        let window_rms = |capture: &Capture, keys: &[FrameKey]| {
            window_rms_mm(&egnet, &fitter, &fits, capture, keys, &run.config().inputs)
        };
        let train_window_rms_mm = window_rms(&train, train_keys)?;
        let test_window_rms_mm = match &test {
            Some(t) => window_rms(t, &keys[train_count..])?,
            None => None,
        };
        let summary = OracleSummary {
            fitted_frames: fits.len(),
            fit_seconds,
            fit_rms_mm: train_rms.iter().sum::<f64>() / train_rms.len().max(1) as f64,
            train_frames: trained.frames,
            options: *options,
            train_seconds: trained.seconds,
            curve: curve(&trained.rms, 20),
            plateau_ratio: plateau_ratio(&trained.rms),
            fold_max_abs: trained.fold_max_abs,
            train_window_rms_mm,
            test_window_rms_mm,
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
