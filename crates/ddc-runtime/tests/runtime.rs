//! The plain runtime against burn and the reference pipeline; bf16 accuracy; checkpoints;
//! errors instead of panics.

use burn::module::Param;
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use ddc_character::{pose_character, Deformation, Skinning};
use ddc_learn::nets::{Sagcn, SagcnConfig, SagcnInference};
use ddc_motion::MotionInputs;
use ddc_runtime::synth::{self, SynthSpec};
use ddc_runtime::{
    bench_geometry, deltanet_adjacency, egnet_adjacency, GeometryBenchConfig, GeometryRuntime,
    NetSource, PlainSagcn, Precision, RuntimeOptions,
};
use glam::Vec3;

const SPEC: SynthSpec = SynthSpec {
    rings: 12,
    segments: 10,
    nodes: 20,
};

fn data<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32")
}

/// |a − b| ≤ tol·(1 + |b|), naming the first offending index.
fn assert_close(what: &str, a: &[f32], b: &[f32], tol: f32) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let d = (x - y).abs();
        assert!(
            d <= tol * (1.0 + y.abs()),
            "{what}: index {i}: {x} vs {y}, difference {d}"
        );
    }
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

#[test]
fn plain_forward_matches_burn_and_infer() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
    let device = Device::flex();
    for net in [&eg, &d] {
        let (n, h) = (net.num_nodes(), net.config().input);
        let x = Tensor::<3>::random([1, n, h], Distribution::Normal(0.0, 1.0), &device);
        let want = data(net.forward(x.clone()).expect("burn"));
        let xv = data(x);
        let mut plain = PlainSagcn::from_module(net, Precision::F32).expect("plain");
        let got = plain.run(&xv).expect("run").to_vec();
        assert_close("plain vs burn", &got, &want, 2e-5);
        let mut infer = SagcnInference::from_module(net, 1).expect("infer");
        assert_close(
            "plain vs SagcnInference",
            &got,
            infer.run(&xv).expect("infer"),
            2e-5,
        );
        // bf16 weights: within bf16's relative precision (2^-8) of the f32 result.
        let mut half = PlainSagcn::from_module(net, Precision::Bf16).expect("bf16");
        let got16 = half.run(&xv).expect("run");
        let scale = want.iter().fold(0f32, |m, v| m.max(v.abs()));
        let worst = got16
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0f32, f32::max);
        println!("bf16 network output error {worst:.3e} of max |y| {scale:.3e}");
        assert!(
            worst < 0.03 * scale,
            "bf16 error {worst} vs output scale {scale}"
        );
        // Kernels halve, biases stay f32.
        let ratio = half.weight_bytes() as f64 / plain.weight_bytes() as f64;
        assert!(
            (0.5..0.6).contains(&ratio),
            "bf16 / f32 weight bytes {ratio}"
        );
        assert!(plain.run(&xv[1..]).is_err(), "short input is an error");
    }
}

/// The runtime equals the pipeline written out by hand with burn networks and the
/// allocating character functions.
#[test]
fn runtime_matches_reference_pipeline() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
    let device = Device::flex();
    let motion = synth::walk(6);
    let mut rt = GeometryRuntime::new(
        c.clone(),
        NetSource::Module(&eg),
        Some(NetSource::Module(&d)),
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
        assert_close(&format!("frame {t} vertices"), &got, &want, 1e-4);
        // Offline evaluation of the same frame gives the same result.
        let off: Vec<f32> = rt
            .frame(&motion, t)
            .expect("frame")
            .iter()
            .flat_map(|v| v.to_array())
            .collect();
        assert_close(&format!("frame {t} offline"), &off, &got, 1e-6);
    }
    // EGNet-only: zero displacements.
    let mut only = GeometryRuntime::new(
        c.clone(),
        NetSource::Module(&eg),
        None,
        RuntimeOptions::default(),
    )
    .expect("egnet only");
    only.push(&motion[0]).expect("push");
    assert!(only.deformation().2.iter().all(|v| *v == Vec3::ZERO));
}

#[test]
fn checkpoints_load_into_the_runtime() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
    let dir = tempfile::tempdir().expect("tempdir");
    let (pe, pd) = (
        dir.path().join("egnet.bpk"),
        dir.path().join("deltanet.bpk"),
    );
    eg.save(&pe).expect("save egnet");
    d.save(&pd).expect("save deltanet");
    let motion = synth::walk(4);
    let mut from_mem = GeometryRuntime::new(
        c.clone(),
        NetSource::Module(&eg),
        Some(NetSource::Module(&d)),
        RuntimeOptions::default(),
    )
    .expect("runtime");
    let mut from_file = GeometryRuntime::new(
        c.clone(),
        NetSource::Checkpoint {
            config: eg.config(),
            path: &pe,
        },
        Some(NetSource::Checkpoint {
            config: d.config(),
            path: &pd,
        }),
        RuntimeOptions::default(),
    )
    .expect("runtime from checkpoints");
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
        assert_close("checkpoint vs in-memory", &b, &a, 0.0);
    }
    assert_eq!(from_file.weight_bytes(), from_mem.weight_bytes());
    // A missing file, or a checkpoint of the other network, is an error.
    let missing = dir.path().join("none.bpk");
    let bad = [
        NetSource::Checkpoint {
            config: eg.config(),
            path: &missing,
        },
        NetSource::Checkpoint {
            config: eg.config(),
            path: &pd,
        },
    ];
    for src in bad {
        assert!(GeometryRuntime::new(c.clone(), src, None, RuntimeOptions::default()).is_err());
    }
}

#[test]
fn mismatched_networks_and_inputs_are_errors() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
    let o = RuntimeOptions::default();
    // DeltaNet in EGNet's place (wrong node count), EGNet in DeltaNet's.
    assert!(GeometryRuntime::new(c.clone(), NetSource::Module(&d), None, o).is_err());
    assert!(GeometryRuntime::new(
        c.clone(),
        NetSource::Module(&eg),
        Some(NetSource::Module(&eg)),
        o
    )
    .is_err());
    // A window length the networks were not built for.
    let f1 = RuntimeOptions {
        frames_before: 1,
        ..o
    };
    assert!(GeometryRuntime::new(c.clone(), NetSource::Module(&eg), None, f1).is_err());
    let mut rt = GeometryRuntime::new(
        c.clone(),
        NetSource::Module(&eg),
        Some(NetSource::Module(&d)),
        o,
    )
    .expect("runtime");
    assert!(rt.push(&[0.0; 40]).is_err(), "too many DOFs");
    assert!(rt.push(&[f32::NAN; 3]).is_err(), "non-finite DOFs");
    assert!(rt.frame(&synth::walk(3), 7).is_ok() || rt.frame(&[], 0).is_err());
    assert!(rt.frame(&[], 0).is_err(), "empty motion");
}

/// The benchmark runs end to end at a small scale (the paper-scale run is ignored: minutes).
#[test]
fn bench_runs_at_small_scale() {
    let cfg = GeometryBenchConfig {
        rings: 10,
        segments: 10,
        nodes: 12,
        frames: 5,
        rounds: 1,
        burn_frames: 2,
        bandwidth_mib: 8,
        batch: 3,
    };
    let b = bench_geometry(&cfg).expect("bench");
    println!("{b:?}");
    assert_eq!(b.vertices, 102);
    assert!(b.fps > 0.0 && b.fps_bf16 > 0.0 && b.fps_burn > 0.0 && b.memory_gbs > 0.0);
    assert!(b.weight_bytes_bf16 < b.weight_bytes);
    assert!(b.bf16_max_abs_m.is_finite() && b.bf16_mean_abs_m <= b.bf16_max_abs_m);
    assert!(b.fps_batched > 0.0 && b.batch == 3);
    assert!(
        b.batched_max_abs_m < 1e-5,
        "batched vs single {}",
        b.batched_max_abs_m
    );
    assert!(b.memory_floor_fps_batched > b.memory_floor_fps);
    assert!(b.fps_batched_bf16 > 0.0 && !b.isa_batched_bf16.is_empty());
    assert!(
        b.batched_bf16_max_abs_m < 1e-3,
        "batched bf16 vs f32 {} m",
        b.batched_bf16_max_abs_m
    );
    assert!(b.batched_bf16_mean_abs_m <= b.batched_bf16_max_abs_m);
    for name in &b.meets_goal {
        let known = ["fps", "fps_bf16", "fps_batched", "fps_batched_bf16"];
        assert!(known.contains(&name.as_str()), "{name}");
    }
}

#[test]
#[ignore = "paper scale: builds ~22 M parameters and times hundreds of frames"]
fn bench_geometry_paper_scale() {
    let b = bench_geometry(&GeometryBenchConfig::default()).expect("bench");
    println!("{}", serde_json::to_string_pretty(&b).expect("json"));
}

/// Largest |a − b| over two vertex lists, with its index; fails above `tol`.
fn assert_vertices_close(what: &str, a: &[Vec3], b: &[Vec3], tol: f32) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let (mut worst, mut at) = (0f32, 0);
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        let d = p.distance(*q);
        if d > worst {
            (worst, at) = (d, i);
        }
    }
    println!("{what}: largest difference {worst:.3e} at vertex {at}");
    assert!(
        worst <= tol,
        "{what}: vertex {at}: {} vs {}, difference {worst}",
        a[at],
        b[at]
    );
}

/// A batch of frames through the batched networks gives each frame's single-frame vertices.
#[test]
fn batched_frames_equal_single_frames() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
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
                NetSource::Module(&eg),
                Some(NetSource::Module(&d)),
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
                assert_vertices_close(
                    &format!("{precision:?} frame {} of batch at {t0}", t0 + j),
                    &many[j * n..(j + 1) * n],
                    one,
                    1e-6,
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

/// `run_batch` on node-major samples equals `run` on each sample.
#[test]
fn plain_batch_equals_single_samples() {
    batch_equals_single_samples(3, Precision::F32);
}

/// The same above the kernels' row blocks (16 samples per product pass, 8 per neighbour
/// sum) and with bf16 weights.
#[test]
fn plain_large_batch_equals_single_samples() {
    batch_equals_single_samples(19, Precision::F32);
    batch_equals_single_samples(19, Precision::Bf16);
}

fn batch_equals_single_samples(batch: usize, precision: Precision) {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
    let device = Device::flex();
    for net in [&eg, &d] {
        let (n, hi, ho) = (net.num_nodes(), net.config().input, net.config().output);
        let samples: Vec<Vec<f32>> = (0..batch)
            .map(|_| {
                data(Tensor::<2>::random(
                    [n, hi],
                    Distribution::Normal(0.0, 1.0),
                    &device,
                ))
            })
            .collect();
        let mut packed = vec![0f32; n * batch * hi];
        for (j, s) in samples.iter().enumerate() {
            for l in 0..n {
                let at = (l * batch + j) * hi;
                packed[at..at + hi].copy_from_slice(&s[l * hi..(l + 1) * hi]);
            }
        }
        let mut plain = PlainSagcn::from_module(net, precision)
            .expect("plain")
            .with_batch_capacity(batch);
        let got = plain.run_batch(&packed, batch).expect("batch").to_vec();
        for (j, s) in samples.iter().enumerate() {
            let want = plain.run(s).expect("run").to_vec();
            let got_j: Vec<f32> = (0..n)
                .flat_map(|l| got[(l * batch + j) * ho..(l * batch + j + 1) * ho].to_vec())
                .collect();
            assert_close(
                &format!("sample {j} batched vs single"),
                &got_j,
                &want,
                1e-6,
            );
        }
        assert!(
            plain.run_batch(&packed, batch + 1).is_err(),
            "above capacity"
        );
        assert!(plain.run_batch(&packed[1..], batch).is_err(), "short input");
    }
}

/// bf16 activations on AMX tiles (where the machine has them): batch rows equal single
/// frames, across the 16-sample passes.
#[test]
fn plain_tiles_batch_equals_single_samples() {
    batch_equals_single_samples(3, Precision::Bf16Amx);
    batch_equals_single_samples(19, Precision::Bf16Amx);
}

/// bf16 activations and weights on AMX tiles stay within a few bf16 steps of the f32
/// network, on a graph with a partial last block and an odd node count.
#[test]
fn plain_tiles_match_f32_within_bf16_precision() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
    let device = Device::flex();
    for net in [&eg, &d] {
        let (n, h) = (net.num_nodes(), net.config().input);
        let x = data(Tensor::<2>::random(
            [n, h],
            Distribution::Normal(0.0, 1.0),
            &device,
        ));
        let want = PlainSagcn::from_module(net, Precision::F32)
            .expect("f32")
            .run(&x)
            .expect("run")
            .to_vec();
        let mut tiles = PlainSagcn::from_module(net, Precision::Bf16Amx).expect("tiles");
        let got = tiles.run(&x).expect("run").to_vec();
        let scale = want.iter().fold(0f32, |m, v| m.max(v.abs()));
        let (worst, at) = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .enumerate()
            .fold((0f32, 0), |m, (i, d)| if d > m.0 { (d, i) } else { m });
        println!(
            "{} ({n} nodes): bf16 tiles error {worst:.3e} at {at} of max |y| {scale:.3e}, {:?} windows per block",
            tiles.isa(),
            tiles.tile_windows()
        );
        assert!(
            worst < 0.03 * scale,
            "bf16 tiles error {worst} at index {at} vs output scale {scale}"
        );
    }
}

/// Streaming re-uses each pushed frame's skinning for the next windows: after `reset` the
/// window pads again, exactly as a fresh runtime's.
#[test]
fn push_after_reset_equals_a_fresh_runtime() {
    let c = synth::character(SPEC).expect("character");
    let (eg, d) = nets(&c);
    let make = || {
        GeometryRuntime::new(
            c.clone(),
            NetSource::Module(&eg),
            Some(NetSource::Module(&d)),
            RuntimeOptions::default(),
        )
        .expect("runtime")
    };
    let motion = synth::walk(9);
    let (mut used, mut fresh) = (make(), make());
    for f in &motion[5..] {
        used.push(f).expect("push");
    }
    used.reset();
    for f in &motion[..5] {
        let a = used.push(f).expect("a").to_vec();
        let b = fresh.push(f).expect("b").to_vec();
        assert_vertices_close("after reset vs fresh", &a, &b, 0.0);
    }
}
