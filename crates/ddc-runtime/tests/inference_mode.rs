//! The runtime's posed vertices equal the burn modules' inference-mode forward followed by the
//! burn model's Eq. 2–3 (`eq:vnr`, `eq:vi`) posing with the same DQS, on the same frames, within
//! 1e-5 m: for one frame at a time (`push`, `frame`) and for a batch of 16 (`frames`).
//!
//! The networks first run a few training-mode forwards on an autodiff device, so that batch
//! norm's running statistics are no longer their initial values (with the initial zeros and
//! ones, inference and training mode could not be told apart); DeltaNet gets batch norm here
//! too, so that the dense block's is covered. The reference side is the burn modules after
//! `Module::valid` (plain device, batch norm on running statistics) and
//! `ddc_learn::model::TensorCharacter` (Eq. 2–3, `eq:vnr`, `eq:vi`, on tensors) with
//! `PoseTransforms::from_dofs(…, Skinning::Dqs)`, the posing training uses.

use burn::module::{Module, Param};
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use ddc_character::{Character, Skinning};
use ddc_learn::model::{PoseTransforms, TensorCharacter};
use ddc_learn::nets::{split_egnet_output, Sagcn, SagcnConfig};
use ddc_motion::MotionInputs;
use ddc_runtime::synth::{self, SynthSpec};
use ddc_runtime::{deltanet_adjacency, egnet_adjacency, GeometryRuntime, NetSource};
use ddc_runtime::{RuntimeOptions, SagcnWeights};
use ddc_testkit::{assert_vec3s_close, Tol};
use glam::Vec3;

const SPEC: SynthSpec = SynthSpec {
    rings: 12,
    segments: 10,
    nodes: 20,
    shuffle: None,
};

/// Largest per-vertex distance the comparison allows, metres.
const TOL_M: f32 = 1e-5;

fn random<const D: usize>(
    p: &Param<Tensor<D>>,
    mean: f64,
    std: f64,
    d: &Device,
) -> Param<Tensor<D>> {
    Param::from_tensor(Tensor::random(p.dims(), Distribution::Normal(mean, std), d))
}

/// `cfg` on `adjacency` with non-zero biases and batch-norm γ, β, after three training-mode
/// forwards on an autodiff device.
fn trained(cfg: &SagcnConfig, adjacency: &[Vec<u32>]) -> Sagcn {
    let device = Device::flex().autodiff();
    let mut net = Sagcn::from_adjacency(cfg, adjacency, &device).expect("network");
    net.input.bias = random(&net.input.bias, 0.0, 0.1, &device);
    net.output.bias = random(&net.output.bias, 0.0, 0.05, &device);
    let blocks = net.before.iter_mut().chain(net.after.iter_mut());
    for b in blocks {
        b.conv2.bias = random(&b.conv2.bias, 0.0, 0.1, &device);
        for bn in [&mut b.bn1, &mut b.bn2].into_iter().flatten() {
            bn.gamma = random(&bn.gamma, 1.0, 0.2, &device);
            bn.beta = random(&bn.beta, 0.0, 0.2, &device);
        }
    }
    if let Some(bn) = net.dense.as_mut().and_then(|d| d.bn.as_mut()) {
        bn.gamma = random(&bn.gamma, 1.0, 0.2, &device);
        bn.beta = random(&bn.beta, 0.0, 0.2, &device);
    }
    let n = adjacency.len();
    for _ in 0..3 {
        let x = Tensor::<3>::random([4, n, cfg.input], Distribution::Normal(0.3, 1.5), &device);
        let _ = net.forward(x).expect("training-mode forward");
    }
    net
}

/// Checks that the exported running statistics moved away from the initial zeros and ones.
fn assert_statistics_moved(what: &str, w: &SagcnWeights) {
    let bn = w.before[0].bn1.as_ref().expect("batch norm");
    let moved = bn.running_mean.iter().any(|m| m.abs() > 1e-3)
        && bn.running_var.iter().any(|v| (v - 1.0).abs() > 1e-3);
    assert!(
        moved,
        "{what}: running statistics at their initial values: {bn:?}"
    );
}

/// The reference vertices `[B][N]` of frames `ts` of `motion`.
fn reference(
    c: &Character,
    (eg, delta): (&Sagcn, &Sagcn),
    motion: &[Vec<f32>],
    ts: &[usize],
) -> Vec<Vec<Vec3>> {
    let device = Device::flex();
    let inputs = MotionInputs::new(c, 2, Default::default(), Default::default()).expect("inputs");
    let (k, n, b) = (c.graph.node_count(), c.vertex_count(), ts.len());
    let (mut m_eg, mut m_delta) = (Vec::new(), Vec::new());
    for &t in ts {
        let (mi, md) = inputs.geometry(c, motion, t).expect("features");
        m_eg.extend(mi);
        m_delta.extend(md);
    }
    let x = Tensor::<3>::from_data(TensorData::new(m_eg, [b, k, 18]), &device);
    let (a, t) = split_egnet_output(eg.forward(x).expect("EGNet"));
    let x = Tensor::<3>::from_data(TensorData::new(m_delta, [b, n, 9]), &device);
    let d = delta.forward(x).expect("DeltaNet");
    let model = TensorCharacter::new(c, &device).expect("tensor character");
    let dofs: Vec<&[f32]> = ts.iter().map(|&t| motion[t].as_slice()).collect();
    let z = vec![Vec3::ZERO; b];
    let pose = PoseTransforms::from_dofs(c, &dofs, &z, Skinning::Dqs, &device).expect("pose");
    let v = model.forward(a, t, Some(d), &pose).expect("Eq. 2-3");
    let v = v.into_data().try_into_vec::<f32>().expect("f32");
    v.chunks_exact(n * 3)
        .map(|f| {
            f.chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect()
        })
        .collect()
}

/// Asserts every vertex within [`TOL_M`] (ddc-testkit names the vertex and both positions)
/// and returns the largest distance, for the printed summary.
fn assert_within(what: &str, got: &[Vec3], want: &[Vec3]) -> f32 {
    assert_vec3s_close(what, got, want, Tol::abs(f64::from(TOL_M)));
    got.iter()
        .zip(want)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f32::max)
}

#[test]
fn runtime_equals_burn_inference_mode_for_batches_of_1_and_16() {
    let c = synth::character(SPEC).expect("character");
    let eg_cfg = SagcnConfig {
        output_gain: 0.5,
        ..SagcnConfig::egnet(2)
    };
    let d_cfg = SagcnConfig {
        output_gain: 0.5,
        batch_norm: true,
        ..SagcnConfig::deltanet(2)
    };
    let eg = trained(&eg_cfg, &egnet_adjacency(&c));
    let delta = trained(&d_cfg, &deltanet_adjacency(&c).expect("adjacency"));
    // What a checkpoint writes: the plain weights of the trained modules.
    let (we, wd) = (
        eg.plain_weights().expect("EGNet weights"),
        delta.plain_weights().expect("DeltaNet weights"),
    );
    assert_statistics_moved("EGNet", &we);
    assert_statistics_moved("DeltaNet", &wd);
    let (eg, delta) = (eg.valid(), delta.valid());
    let motion = synth::walk(24);
    let runtime = |capacity| {
        GeometryRuntime::new(
            c.clone(),
            NetSource::Weights(&we),
            Some(NetSource::Weights(&wd)),
            RuntimeOptions::default(),
        )
        .expect("runtime")
        .with_batch_capacity(capacity)
    };
    let mut worst = 0f32;
    // Batch of 1: streaming and offline, every frame (the first ones with a padded window).
    let ts: Vec<usize> = (0..motion.len()).collect();
    let want = reference(&c, (&eg, &delta), &motion, &ts);
    let mut one = runtime(1);
    for (&t, want) in ts.iter().zip(&want) {
        let pushed = one.push(&motion[t]).expect("push").to_vec();
        worst = worst.max(assert_within(&format!("push, frame {t}"), &pushed, want));
        let offline = one.frame(&motion, t).expect("frame");
        worst = worst.max(assert_within(&format!("frame {t}"), offline, want));
    }
    // Batches of 16, against one burn forward of the same 16 frames.
    let mut many = runtime(16);
    let n = c.vertex_count();
    for t0 in [0, 8] {
        let ts: Vec<usize> = (t0..t0 + 16).collect();
        let want = reference(&c, (&eg, &delta), &motion, &ts);
        let got = many.frames(&motion, t0, 16).expect("frames");
        for (j, want) in want.iter().enumerate() {
            let what = format!("frame {} of the batch at {t0}", t0 + j);
            worst = worst.max(assert_within(&what, &got[j * n..(j + 1) * n], want));
        }
    }
    println!("largest distance runtime vs burn inference mode: {worst:.3e} m");
}
