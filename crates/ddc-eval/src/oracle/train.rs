//! Training the window oracle: the training frames' inputs M_eg and fitted canonical
//! vertices, the inputs standardised per node and feature for the optimiser (and the
//! standardisation folded into the first layer afterwards, so the exported network takes
//! M_eg as stage `eg`'s does), the Adam loop.

use super::{FrameKey, OracleOptions, OracleProgress};
use crate::error::EvalError;
use crate::graph_fit::{GraphFit, GraphFitter};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use ddc_core::glam::Vec3;
use ddc_core::rng::SplitMix64;
use ddc_learn::model::TensorCharacter;
use ddc_learn::nets::{split_egnet_output, NetError, Sagcn};
use ddc_sagc::{PlainSagcn, Precision, SagcnWeights};
use ddc_train::capture::Capture;
use ddc_train::pipeline::stage_loop::name_salt;
use ddc_train::pipeline::{eg_config, frame_inputs, motion_inputs};
use ddc_train::run::{InputConfig, RunDir};
use std::collections::HashMap;
use std::time::Instant;

/// What training the window oracle measured.
pub(super) struct Trained {
    /// Training frames with a fit.
    pub frames: usize,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Each step's RMS vertex distance to the fits, mm.
    pub rms: Vec<f64>,
    /// Largest difference between the exported network on raw M_eg and the trained one on
    /// standardised M_eg (plain evaluator, first training frame): the folding's check.
    pub fold_max_abs: f64,
}

/// Per node and feature of M_eg `[K·H]`: the training frames' mean μ and spread σ.
struct Standardisation {
    mean: Vec<f32>,
    scale: Vec<f32>,
}

impl Standardisation {
    /// μ and σ of `features[f]: [K·H]` over frames f; σ = √(var + ε²) with ε one hundredth
    /// of the largest spread of that feature column over the nodes (a node whose feature
    /// barely moves is not blown up), at least 1e-6.
    fn of(features: &[Vec<f32>], h: usize) -> Standardisation {
        let len = features[0].len();
        let count = features.len() as f64;
        let mut mean = vec![0.0f64; len];
        let mut sq = vec![0.0f64; len];
        for f in features {
            for (j, &x) in f.iter().enumerate() {
                mean[j] += f64::from(x);
                sq[j] += f64::from(x) * f64::from(x);
            }
        }
        let var: Vec<f64> = (0..len)
            .map(|j| {
                let m = mean[j] / count;
                (sq[j] / count - m * m).max(0.0)
            })
            .collect();
        let mut eps = vec![0.0f64; h];
        for (j, v) in var.iter().enumerate() {
            eps[j % h] = eps[j % h].max(v.sqrt());
        }
        Standardisation {
            mean: mean.iter().map(|m| (m / count) as f32).collect(),
            scale: var
                .iter()
                .enumerate()
                .map(|(j, v)| {
                    let e = (1e-2 * eps[j % h]).max(1e-6);
                    (v + e * e).sqrt() as f32
                })
                .collect(),
        }
    }

    /// (x − μ) / σ in place.
    fn apply(&self, x: &mut [f32]) {
        for ((v, m), s) in x.iter_mut().zip(&self.mean).zip(&self.scale) {
            *v = (*v - m) / s;
        }
    }

    /// The input layer of `weights` (trained on standardised inputs) rewritten for raw ones:
    /// with f'_k = b_k + Σ_l a_kl K_l f_l (kernels per source node l),
    /// K_l ← K_l diag(1/σ_l) and b_k ← b_k − Σ_l a_kl K_l (μ_l / σ_l) = 2 b_k − f'_k(μ/σ).
    /// `first_layer_at` is f'_k of the trained layer at the input μ/σ, `[K·H']`.
    fn fold(&self, weights: &mut SagcnWeights, first_layer_at: &[f32]) {
        let layer = &mut weights.input_layer;
        let fout = layer.fout;
        for (j, chunk) in layer.kernels.chunks_exact_mut(fout).enumerate() {
            // Row (l, i) of K_lᵀ: input feature i of node l.
            chunk.iter_mut().for_each(|k| *k /= self.scale[j]);
        }
        for (b, y) in layer.bias.iter_mut().zip(first_layer_at) {
            *b = 2.0 * *b - y;
        }
    }
}

/// Trains the window oracle on the fitted frames among `keys` (the frames of `train`, in its
/// frame order); returns its plain weights (taking raw M_eg).
pub(super) fn train_oracle(
    fitter: &GraphFitter,
    fits: &HashMap<(String, i64), GraphFit>,
    train: &Capture,
    keys: &[FrameKey],
    run: &RunDir,
    options: &OracleOptions,
    progress: &mut dyn FnMut(&OracleProgress),
) -> Result<(SagcnWeights, Trained), EvalError> {
    let character = fitter.character();
    let inputs = motion_inputs(character, &run.config().inputs)?;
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
    let (k, h, n) = (
        character.graph.node_count(),
        config.input,
        character.vertex_count(),
    );
    let raw_first = features[0].clone();
    let standard = Standardisation::of(&features, h);
    features.iter_mut().for_each(|f| standard.apply(f));

    let device = Device::flex().autodiff();
    let seed = run.config().seed ^ name_salt("window-oracle");
    device.seed(seed);
    let adjacency = ddc_runtime::egnet_adjacency(character);
    let mut net = Sagcn::from_adjacency(&config, &adjacency, &device)?;
    let model = TensorCharacter::new(character, &device)?;
    let mut optim = AdamConfig::new().init();
    let b = options.batch_size.max(1);
    let t0 = Instant::now();
    let mut rms = Vec::with_capacity(options.steps as usize);
    for s in 0..options.steps {
        let mut rng = SplitMix64::for_stream(seed, s);
        let frames: Vec<usize> = (0..b).map(|_| rng.below(features.len())).collect();
        let x: Vec<f32> = frames
            .iter()
            .flat_map(|&f| features[f].iter().copied())
            .collect();
        let y: Vec<f32> = frames
            .iter()
            .flat_map(|&f| targets[f].iter().copied())
            .collect();
        let x = Tensor::from_data(TensorData::new(x, [b, k, h]), &device);
        let y = Tensor::from_data(TensorData::new(y, [b, n, 3]), &device);
        let (a, t) = split_egnet_output(net.forward(x)?);
        // Mean squared distance per vertex, metres².
        let loss = (model.deform(a, t, None)? - y).square().sum() / (b * n) as f32;
        let value = scalar(&loss);
        if !value.is_finite() {
            return Err(EvalError::Invalid(format!(
                "window oracle: non-finite loss at step {}",
                s + 1
            )));
        }
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(options.learning_rate_at(s), net, grads);
        let r = f64::from(value).sqrt() * 1e3;
        rms.push(r);
        progress(&OracleProgress {
            phase: "window-oracle",
            done: s + 1,
            total: options.steps,
            rms_mm: Some(r),
        });
    }
    let seconds = t0.elapsed().as_secs_f64();

    // Export (batch norm's running statistics), then fold the standardisation in.
    let trained = net.plain_weights()?;
    let at: Vec<f32> = standard
        .mean
        .iter()
        .zip(&standard.scale)
        .map(|(m, s)| m / s)
        .collect();
    let at = Tensor::from_data(TensorData::new(at, [1, k, h]), &device);
    let first = net.input.forward(at).map_err(NetError::from)?;
    let first = first
        .into_data()
        .try_into_vec::<f32>()
        .map_err(|e| EvalError::Invalid(format!("window oracle: first layer: {e:?}")))?;
    let mut folded = trained.clone();
    standard.fold(&mut folded, &first);
    folded.validate().map_err(NetError::from)?;
    let fold_max_abs = fold_difference(&trained, &folded, &adjacency, &raw_first, &standard)?;
    Ok((
        folded,
        Trained {
            frames: features.len(),
            seconds,
            rms,
            fold_max_abs,
        },
    ))
}

/// The largest difference of the outputs of `folded` on `raw: [K·H]` and `trained` on the
/// standardised `raw` (both by the plain evaluator).
fn fold_difference(
    trained: &SagcnWeights,
    folded: &SagcnWeights,
    adjacency: &[Vec<u32>],
    raw: &[f32],
    standard: &Standardisation,
) -> Result<f64, EvalError> {
    let plain = |w: &SagcnWeights| {
        PlainSagcn::from_adjacency(w, adjacency, Precision::F32)
            .map_err(|e| EvalError::Net(NetError::from(e)))
    };
    let mut standardised = raw.to_vec();
    standard.apply(&mut standardised);
    let mut a = plain(trained)?;
    let a = a.run(&standardised).map_err(NetError::from)?.to_vec();
    let mut b = plain(folded)?;
    let b = b.run(raw).map_err(NetError::from)?;
    Ok(a.iter()
        .zip(b)
        .map(|(x, y)| f64::from((x - y).abs()))
        .fold(0.0, f64::max))
}

/// The RMS distance (mm) between the canonical vertices (Eq. 2, `eq:vnr`) of the plain
/// network `weights` on each fitted frame's M_eg among `keys` (the frames of `capture`, in its
/// frame order) and the fit's; `None` without a fitted frame.
pub(super) fn window_rms_mm(
    weights: &SagcnWeights,
    fitter: &GraphFitter,
    fits: &HashMap<(String, i64), GraphFit>,
    capture: &Capture,
    keys: &[FrameKey],
    input_config: &InputConfig,
) -> Result<Option<f64>, EvalError> {
    let character = fitter.character();
    let inputs = motion_inputs(character, input_config)?;
    let adjacency = ddc_runtime::egnet_adjacency(character);
    let mut net = PlainSagcn::from_adjacency(weights, &adjacency, Precision::F32)
        .map_err(|e| EvalError::Net(NetError::from(e)))?;
    let (mut sum, mut count) = (0.0f64, 0usize);
    for (f, key) in keys.iter().enumerate() {
        let Some(fit) = fits.get(&(key.0.clone(), key.1)) else {
            continue;
        };
        let (sample, _) = frame_inputs(capture, &inputs, character, f)?;
        let out = net.run(&sample.features).map_err(NetError::from)?;
        let (a, t): (Vec<Vec3>, Vec<Vec3>) = out
            .chunks_exact(6)
            .map(|r| (Vec3::new(r[0], r[1], r[2]), Vec3::new(r[3], r[4], r[5])))
            .unzip();
        let predicted = fitter.canonical(&GraphFit {
            rotations: a,
            translations: t,
            rms_m: 0.0,
            iterations: 0,
            cg_iterations: 0,
        })?;
        for (p, q) in predicted.iter().zip(fitter.canonical(fit)?) {
            sum += f64::from(p.distance_squared(q));
            count += 1;
        }
    }
    Ok((count > 0).then(|| (sum / count as f64).sqrt() * 1e3))
}

/// The first value of a scalar tensor, NaN when it is none.
fn scalar(x: &Tensor<1>) -> f32 {
    x.clone()
        .into_data()
        .try_into_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(f32::NAN)
}

/// Mean of the last tenth of `rms` over the mean of the tenth before (NaN under 10 values).
pub(super) fn plateau_ratio(rms: &[f64]) -> f64 {
    let tenth = rms.len() / 10;
    if tenth == 0 {
        return f64::NAN;
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let end = rms.len();
    mean(&rms[end - tenth..]) / mean(&rms[end - 2 * tenth..end - tenth])
}
