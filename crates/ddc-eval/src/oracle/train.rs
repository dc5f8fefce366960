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
use ddc_sagc::{InputStandardisation, PlainSagcn, Precision, SagcnWeights};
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
    let standard = InputStandardisation::of(&features, h).map_err(NetError::from)?;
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
    let folded = standard
        .fold(&trained, net.input.topology())
        .map_err(NetError::from)?;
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
    standard: &InputStandardisation,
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
