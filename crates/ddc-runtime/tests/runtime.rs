//! The plain runtime against burn and the reference pipeline; weight files; batches against
//! single frames; errors instead of panics. (The plain evaluator's own tests, every precision
//! and instruction set, are in ddc-sagc; the inference-mode equality with burn for batches of
//! 1 and 16 in `inference_mode.rs`.)

use burn::module::Param;
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use ddc_character::{pose_character, Deformation, Skinning};
use ddc_learn::nets::{Sagcn, SagcnConfig};
use ddc_motion::{MotionError, MotionInputs};
use ddc_runtime::synth::{self, SynthSpec};
use ddc_runtime::{
    deltanet_adjacency, egnet_adjacency, GeometryRuntime, NetSource, PlainSagcn, Precision,
    RuntimeError, RuntimeOptions, SagcnWeights,
};
use ddc_testkit::{assert_slices_close, assert_vec3s_close, Tol};
use glam::Vec3;

const SPEC: SynthSpec = SynthSpec {
    rings: 12,
    segments: 10,
    nodes: 20,
    shuffle: None,
};

fn data<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32")
}

fn random_bias(p: &Param<Tensor<2>>, device: &Device) -> Param<Tensor<2>> {
    Param::from_tensor(Tensor::random(
        p.dims(),
        Distribution::Normal(0.0, 0.1),
        device,
    ))
}

/// EGNet and DeltaNet on `c` with visible outputs: non-zero biases, output gain 1.
fn nets(c: &ddc_character::Character) -> (Sagcn, Sagcn) {
    let device = Device::flex();
    let eg_cfg = SagcnConfig {
        output_gain: 0.5,
        ..SagcnConfig::egnet(2)
    };
    let mut eg = Sagcn::from_adjacency(&eg_cfg, &egnet_adjacency(c), &device).expect("egnet");
    let d_cfg = SagcnConfig {
        output_gain: 0.5,
        ..SagcnConfig::deltanet(2)
    };
    let adj = deltanet_adjacency(c).expect("adjacency");
    let mut d = Sagcn::from_adjacency(&d_cfg, &adj, &device).expect("deltanet");
    eg.input.bias = random_bias(&eg.input.bias, &device);
    eg.output.bias = random_bias(&eg.output.bias, &device);
    eg.after[0].conv2.bias = random_bias(&eg.after[0].conv2.bias, &device);
    d.input.bias = random_bias(&d.input.bias, &device);
    if let Some(dense) = &mut d.dense {
        dense.conv.bias = random_bias(&dense.conv.bias, &device);
    }
    (eg, d)
}

/// The plain weights of [`nets`].
fn weights(c: &ddc_character::Character) -> (SagcnWeights, SagcnWeights) {
    let (eg, d) = nets(c);
    (
        eg.plain_weights().expect("egnet weights"),
        d.plain_weights().expect("deltanet weights"),
    )
}

/// The plain evaluator built from exported weights over the character's rebuilt graph equals
/// the burn forward (fresh networks on a plain device: batch norm in inference mode).
#[test]
fn plain_forward_matches_burn() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
    let device = Device::flex();
    let adjacency = [
        egnet_adjacency(&c),
        deltanet_adjacency(&c).expect("adjacency"),
    ];
    for (net, adj) in [&eg, &d].into_iter().zip(&adjacency) {
        let (n, h) = (net.num_nodes(), net.config().input);
        let x = Tensor::<3>::random([1, n, h], Distribution::Normal(0.0, 1.0), &device);
        let want = data(net.forward(x.clone()).expect("burn"));
        let xv = data(x);
        let w = net.plain_weights().expect("weights");
        let mut plain = PlainSagcn::from_adjacency(&w, adj, Precision::F32).expect("plain");
        let got = plain.run(&xv).expect("run").to_vec();
        assert_slices_close("plain vs burn", &got, &want, Tol::new(2e-5, 2e-5));
        assert!(plain.run(&xv[1..]).is_err(), "short input is an error");
    }
}

/// The runtime equals the pipeline written out by hand with burn networks and the
/// allocating character functions.
#[test]
fn runtime_matches_reference_pipeline() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
    let (we, wd) = (
        eg.plain_weights().expect("egnet"),
        d.plain_weights().expect("deltanet"),
    );
    let device = Device::flex();
    let motion = synth::walk(6);
    let mut rt = GeometryRuntime::new(
        c.clone(),
        NetSource::Weights(&we),
        Some(NetSource::Weights(&wd)),
        RuntimeOptions::default(),
    )
    .expect("runtime");
    let inputs = MotionInputs::new(&c, 2, Default::default(), Default::default()).expect("inputs");
    let (k, n) = (c.graph.node_count(), c.vertex_count());
    for (t, f) in motion.iter().enumerate() {
        let got: Vec<f32> = rt
            .push(f)
            .expect("push")
            .iter()
            .flat_map(|v| v.to_array())
            .collect();
        let (mi, md) = inputs.geometry(&c, &motion, t).expect("features");
        let a = data(
            eg.forward(Tensor::from_data(TensorData::new(mi, [1, k, 18]), &device))
                .expect("eg"),
        );
        let dd = data(
            d.forward(Tensor::from_data(TensorData::new(md, [1, n, 9]), &device))
                .expect("d"),
        );
        let v3 = |v: &[f32], w: usize, o: usize| -> Vec<Vec3> {
            v.chunks_exact(w)
                .map(|r| Vec3::new(r[o], r[o + 1], r[o + 2]))
                .collect()
        };
        let (rot, tr, disp) = (v3(&a, 6, 0), v3(&a, 6, 3), v3(&dd, 3, 0));
        let def = Deformation {
            rotations: &rot,
            translations: &tr,
            displacements: &disp,
        };
        let want = pose_character(&c, f, Vec3::ZERO, Some(&def), Skinning::Dqs).expect("pose");
        let want: Vec<f32> = want.iter().flat_map(|v| v.to_array()).collect();
        assert_slices_close(
            &format!("frame {t} vertices"),
            &got,
            &want,
            Tol::new(1e-4, 1e-4),
        );
        // Offline evaluation of the same frame gives the same result.
        let off: Vec<f32> = rt
            .frame(&motion, t)
            .expect("frame")
            .iter()
            .flat_map(|v| v.to_array())
            .collect();
        assert_slices_close(
            &format!("frame {t} offline"),
            &off,
            &got,
            Tol::new(1e-6, 1e-6),
        );
    }
    // EGNet-only: zero displacements.
    let mut only = GeometryRuntime::new(
        c.clone(),
        NetSource::Weights(&we),
        None,
        RuntimeOptions::default(),
    )
    .expect("egnet only");
    only.push(&motion[0]).expect("push");
    assert!(only.deformation().2.iter().all(|v| *v == Vec3::ZERO));
}

#[test]
fn weight_files_load_into_the_runtime() {
    let c = synth::character(SPEC).expect("character");
    let (we, wd) = weights(&c);
    let dir = tempfile::tempdir().expect("tempdir");
    let (pe, pd) = (
        dir.path().join("egnet.safetensors"),
        dir.path().join("deltanet.safetensors"),
    );
    we.save(&pe).expect("save egnet");
    wd.save(&pd).expect("save deltanet");
    let motion = synth::walk(4);
    let mut from_mem = GeometryRuntime::new(
        c.clone(),
        NetSource::Weights(&we),
        Some(NetSource::Weights(&wd)),
        RuntimeOptions::default(),
    )
    .expect("runtime");
    let mut from_file = GeometryRuntime::new(
        c.clone(),
        NetSource::File(&pe),
        Some(NetSource::File(&pd)),
        RuntimeOptions::default(),
    )
    .expect("runtime from files");
    for f in &motion {
        let a: Vec<f32> = from_mem
            .push(f)
            .expect("a")
            .iter()
            .flat_map(|v| v.to_array())
            .collect();
        let b: Vec<f32> = from_file
            .push(f)
            .expect("b")
            .iter()
            .flat_map(|v| v.to_array())
            .collect();
        assert_slices_close("file vs in-memory", &b, &a, Tol::new(0.0, 0.0));
    }
    assert_eq!(from_file.weight_bytes(), from_mem.weight_bytes());
    // A missing file, or the other network's file, is an error naming it.
    let missing = dir.path().join("none.safetensors");
    let e = GeometryRuntime::new(
        c.clone(),
        NetSource::File(&missing),
        None,
        Default::default(),
    )
    .err()
    .expect("missing file");
    assert!(matches!(e, RuntimeError::Weights(_)), "{e}");
    assert!(e.to_string().contains("none.safetensors"), "{e}");
    let e = GeometryRuntime::new(c.clone(), NetSource::File(&pd), None, Default::default())
        .err()
        .expect("DeltaNet's file as EGNet");
    assert!(
        matches!(
            &e,
            RuntimeError::Mismatch {
                net: "EGNet",
                what: "graph nodes K",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("deltanet.safetensors"), "{e}");
}

#[test]
fn mismatched_networks_and_inputs_are_errors() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = weights(&c);
    let o = RuntimeOptions::default();
    let mismatch = |r: Result<GeometryRuntime, RuntimeError>, what: &str| match r {
        Err(RuntimeError::Mismatch { what: w, .. }) if w == what => {}
        Err(e) => panic!("expected a mismatch of {what}, got {e}"),
        Ok(_) => panic!("expected a mismatch of {what}, got a runtime"),
    };
    // DeltaNet in EGNet's place (wrong node count), EGNet in DeltaNet's.
    let r = GeometryRuntime::new(c.clone(), NetSource::Weights(&d), None, o);
    mismatch(r, "graph nodes K");
    let r = GeometryRuntime::new(
        c.clone(),
        NetSource::Weights(&eg),
        Some(NetSource::Weights(&eg)),
        o,
    );
    mismatch(r, "template vertices N");
    // A window length the networks were not built for.
    let f1 = RuntimeOptions {
        frames_before: 1,
        ..o
    };
    let r = GeometryRuntime::new(c.clone(), NetSource::Weights(&eg), None, f1);
    mismatch(r, "input features 6(F+1)");
    let mut rt = GeometryRuntime::new(
        c.clone(),
        NetSource::Weights(&eg),
        Some(NetSource::Weights(&d)),
        o,
    )
    .expect("runtime");
    assert!(rt.push(&[0.0; 40]).is_err(), "too many DOFs");
    assert!(rt.push(&[f32::NAN; 3]).is_err(), "non-finite DOFs");
    let motion = synth::walk(3);
    assert!(rt.frame(&motion, 2).is_ok(), "the last frame of the motion");
    assert!(
        matches!(
            rt.frame(&motion, 7),
            Err(RuntimeError::Motion(MotionError::IndexOutOfRange {
                index: 7,
                ..
            }))
        ),
        "a frame past the end of the motion"
    );
    assert!(rt.frame(&[], 0).is_err(), "empty motion");
}

/// `coarse_vertices_into` after a frame of EGNet + DeltaNet is that frame of an EGNet-only
/// runtime (the evaluation's `eg` row from the `eg+delta` pass), and differs from the fine
/// vertices by DeltaNet's displacements.
#[test]
fn coarse_vertices_equal_an_egnet_only_runtime() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = weights(&c);
    let motion = synth::walk(6);
    let new = |delta: bool| {
        GeometryRuntime::new(
            c.clone(),
            NetSource::Weights(&eg),
            delta.then_some(NetSource::Weights(&d)),
            RuntimeOptions::default(),
        )
        .expect("runtime")
    };
    let (mut both, mut coarse_only) = (new(true), new(false));
    let mut coarse = Vec::new();
    for t in 0..motion.len() {
        let fine = both.frame(&motion, t).expect("frame").to_vec();
        both.coarse_vertices_into(&mut coarse).expect("coarse");
        let want = coarse_only.frame(&motion, t).expect("egnet only");
        assert_vec3s_close(&format!("frame {t}: coarse"), &coarse, want, Tol::EXACT);
        let moved = fine
            .iter()
            .zip(&coarse)
            .map(|(a, b)| a.distance(*b))
            .fold(0f32, f32::max);
        assert!(
            moved > 1e-4,
            "frame {t}: DeltaNet moved no vertex ({moved})"
        );
    }
}

/// A batch of frames through the batched networks gives each frame's single-frame vertices.
#[test]
fn batched_frames_equal_single_frames() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = weights(&c);
    let motion = synth::walk(14);
    let n = c.vertex_count();
    for precision in [Precision::F32, Precision::Bf16] {
        let options = RuntimeOptions {
            precision,
            ..RuntimeOptions::default()
        };
        let new = || {
            GeometryRuntime::new(
                c.clone(),
                NetSource::Weights(&eg),
                Some(NetSource::Weights(&d)),
                options,
            )
            .expect("runtime")
        };
        let mut single = new();
        let mut batched = new().with_batch_capacity(5);
        assert_eq!(batched.batch_capacity(), 5);
        // Full batches and a partial one, including the padded first frames.
        for (t0, count) in [(0, 5), (5, 5), (10, 3), (2, 1)] {
            let many = batched.frames(&motion, t0, count).expect("batch").to_vec();
            assert_eq!(many.len(), count * n);
            for j in 0..count {
                let one = single.frame(&motion, t0 + j).expect("frame");
                assert_vec3s_close(
                    &format!("{precision:?} frame {} of batch at {t0}", t0 + j),
                    &many[j * n..(j + 1) * n],
                    one,
                    Tol::abs(1e-6),
                );
            }
        }
        assert!(batched.frames(&motion, 0, 6).is_err(), "above capacity");
        assert!(batched.frames(&motion, 0, 0).is_err(), "empty batch");
        assert!(single.frames(&motion, 0, 2).is_err(), "capacity 1");
        assert!(
            single.frames(&motion, 0, 1).is_ok(),
            "capacity 1 runs one frame"
        );
    }
}

/// The runtime of `c` with EGNet `eg` and DeltaNet `d`, default options.
fn runtime(c: &ddc_character::Character, eg: &SagcnWeights, d: &SagcnWeights) -> GeometryRuntime {
    GeometryRuntime::new(
        c.clone(),
        NetSource::Weights(eg),
        Some(NetSource::Weights(d)),
        RuntimeOptions::default(),
    )
    .expect("runtime")
}

/// Streaming re-uses each pushed frame's skinning for the next windows: after `reset` the
/// window pads again, exactly as a fresh runtime's.
#[test]
fn push_after_reset_equals_a_fresh_runtime() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = weights(&c);
    let make = || runtime(&c, &eg, &d);
    let motion = synth::walk(9);
    let (mut used, mut fresh) = (make(), make());
    for f in &motion[5..] {
        used.push(f).expect("push");
    }
    used.reset();
    for f in &motion[..5] {
        let a = used.push(f).expect("a").to_vec();
        let b = fresh.push(f).expect("b").to_vec();
        assert_vec3s_close("after reset vs fresh", &a, &b, Tol::abs(0.0));
    }
}

/// `frame` poses each raw frame of its window once and re-uses it for the next windows: a
/// frame is bit-identical whatever was evaluated before (in order, backwards, jumping, on a
/// fresh runtime), and equals streaming the same poses with `push`; a shuffled template
/// (vertex order with no locality) runs as well.
#[test]
fn frames_do_not_depend_on_what_was_evaluated_before() {
    for shuffle in [None, Some(3)] {
        let c = synth::character(SynthSpec { shuffle, ..SPEC }).expect("character");
        let (eg, d) = weights(&c);
        let make = || runtime(&c, &eg, &d);
        let motion = synth::walk(12);
        let mut streamed = make();
        let pushed: Vec<Vec<Vec3>> = motion
            .iter()
            .map(|f| streamed.push(f).expect("push").to_vec())
            .collect();
        let mut used = make();
        for t in (0..motion.len())
            .chain((0..motion.len()).rev())
            .chain([7, 2, 11, 3])
        {
            let a = used.frame(&motion, t).expect("frame").to_vec();
            let b = make().frame(&motion, t).expect("fresh").to_vec();
            let what = format!("frame {t} (shuffle {shuffle:?})");
            assert_vec3s_close(
                &format!("{what} after others vs fresh"),
                &a,
                &b,
                Tol::abs(0.0),
            );
            assert_vec3s_close(&format!("{what} vs pushed"), &a, &pushed[t], Tol::abs(0.0));
        }
    }
}
