//! SAGCN / EGNet / DeltaNet: shapes, fused ≡ composed, burnpack round trip, plain weights
//! (export, import, the plain evaluator against the burn forward in inference mode), configs
//! through serde.

use burn::module::Module;
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use ddc_learn::nets::{split_egnet_output, NetError, Sagcn, SagcnConfig};
use ddc_learn::sagc::mesh::grid_adjacency;
use ddc_learn::sagc::SagcImpl;
use ddc_sagc::{PlainSagcn, Precision};
use ddc_testkit::{assert_slices_close, Tol};

fn data(t: Tensor<3>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().unwrap_or_default()
}

/// A small config so that tests stay fast: 4 blocks, R = 2.
fn small(mut c: SagcnConfig) -> SagcnConfig {
    c.blocks = 4;
    c.rings = 2;
    c
}

#[test]
fn egnet_and_deltanet_shapes() {
    let device = Device::flex();
    let adj = grid_adjacency(5, 4);
    let eg = Sagcn::from_adjacency(&small(SagcnConfig::egnet(2)), &adj, &device).expect("egnet");
    assert_eq!(eg.config().input, 18);
    let x = Tensor::<3>::random([2, 20, 18], Distribution::Normal(0.0, 1.0), &device);
    let y = eg.forward(x).expect("forward");
    assert_eq!(y.dims(), [2, 20, 6]);
    let (a, t) = split_egnet_output(y);
    assert_eq!((a.dims(), t.dims()), ([2, 20, 3], [2, 20, 3]));

    let dc = small(SagcnConfig::deltanet(2));
    assert!(dc.dense_block && !dc.batch_norm);
    let delta = Sagcn::from_adjacency(&dc, &adj, &device).expect("deltanet");
    assert!(delta.dense.is_some());
    let x = Tensor::<3>::random([1, 20, 9], Distribution::Normal(0.0, 1.0), &device);
    assert_eq!(delta.forward(x).expect("forward").dims(), [1, 20, 3]);
}

#[test]
fn paper_defaults() {
    let c = SagcnConfig::default();
    assert_eq!((c.hidden, c.blocks, c.rings), (16, 8, 3));
    let eg = SagcnConfig::egnet(2);
    assert_eq!((eg.input, eg.output, eg.dense_block), (18, 6, false));
    let dn = SagcnConfig::deltanet(2);
    assert_eq!((dn.input, dn.output, dn.dense_block), (9, 3, true));
    // Every number goes through serde; missing fields take the defaults.
    let back: SagcnConfig =
        serde_json::from_str(&serde_json::to_string(&dn).expect("json")).expect("parse");
    assert_eq!(back, dn);
    let partial: SagcnConfig = serde_json::from_str(r#"{"blocks": 2}"#).expect("partial");
    assert_eq!((partial.blocks, partial.hidden), (2, 16));
}

#[test]
fn fused_and_composed_networks_agree_with_gradients() {
    let device = Device::flex().autodiff();
    let adj = grid_adjacency(5, 4);
    let mut cfg = small(SagcnConfig::deltanet(1));
    cfg.batch_norm = true;
    let fast = Sagcn::from_adjacency(&cfg, &adj, &device).expect("net");
    let slow = fast.clone().with_impl(SagcImpl::Composed);
    let x = Tensor::<3>::random([2, 20, 6], Distribution::Normal(0.0, 1.0), &device).require_grad();
    let run = |net: &Sagcn| {
        let y = net.forward(x.clone()).expect("forward");
        let grads = (y.clone() * y.clone()).sum().backward();
        let gx = x.grad(&grads).map(data).unwrap_or_default();
        let gk = net.before[0]
            .conv1
            .kernels
            .grad(&grads)
            .map(data)
            .unwrap_or_default();
        (data(y), gx, gk)
    };
    let (yf, gxf, gkf) = run(&fast);
    let (yc, gxc, gkc) = run(&slow);
    assert!(!gxf.is_empty() && !gkf.is_empty(), "no gradients");
    assert_slices_close("y", &yf, &yc, Tol::new(1e-4, 1e-4));
    assert_slices_close("dL/dx", &gxf, &gxc, Tol::new(1e-4, 1e-4));
    assert_slices_close("dL/dK (block 0)", &gkf, &gkc, Tol::new(1e-4, 1e-4));
}

#[test]
fn burnpack_round_trip() {
    let device = Device::flex();
    let adj = grid_adjacency(4, 4);
    let cfg = small(SagcnConfig::egnet(2));
    let net = Sagcn::from_adjacency(&cfg, &adj, &device).expect("net");
    let dir = std::env::temp_dir().join(format!("ddc-nets-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("egnet.bpk");
    net.save(&path).expect("save");
    let fresh = Sagcn::from_adjacency(&cfg, &adj, &device).expect("fresh");
    let x = Tensor::<3>::random([1, 16, 18], Distribution::Normal(0.0, 1.0), &device);
    let before = data(fresh.forward(x.clone()).expect("forward"));
    let loaded = fresh.load(&path).expect("load");
    let want = data(net.forward(x.clone()).expect("forward"));
    let got = data(loaded.forward(x).expect("forward"));
    assert_slices_close("loaded vs saved", &got, &want, Tol::EXACT);
    assert!(
        before != want,
        "a fresh network should differ before loading"
    );
    let missing = Sagcn::from_adjacency(&cfg, &adj, &device)
        .expect("net")
        .load(&dir.join("absent.bpk"));
    assert!(matches!(missing, Err(NetError::Checkpoint { .. })));
    std::fs::remove_dir_all(&dir).ok();
}

/// Node-major `[N, B, H]` rows of batch-major `[B, N, H]` values.
fn node_major(x: &[f32], b: usize, n: usize, h: usize) -> Vec<f32> {
    let mut out = vec![0f32; x.len()];
    for j in 0..b {
        for l in 0..n {
            let (src, dst) = ((j * n + l) * h, (l * b + j) * h);
            out[dst..dst + h].copy_from_slice(&x[src..src + h]);
        }
    }
    out
}

/// A few training-mode forwards on an autodiff device, so that batch norm's running statistics
/// leave their initial values (otherwise inference and training mode could not be told apart).
fn trained(cfg: &SagcnConfig, adj: &[Vec<u32>]) -> Sagcn {
    let device = Device::flex().autodiff();
    let net = Sagcn::from_adjacency(cfg, adj, &device).expect("net");
    let n = adj.len();
    for _ in 0..3 {
        let x = Tensor::<3>::random([2, n, cfg.input], Distribution::Normal(0.5, 2.0), &device);
        let _ = net.forward(x).expect("training-mode forward");
    }
    net
}

#[test]
fn plain_evaluator_matches_burn_inference_forward() {
    for cfg in [
        small(SagcnConfig::egnet(2)),
        small(SagcnConfig::deltanet(2)),
        SagcnConfig {
            batch_norm: true,
            ..small(SagcnConfig::deltanet(2))
        },
    ] {
        let adj = grid_adjacency(6, 5);
        let net = trained(&cfg, &adj);
        let weights = net.plain_weights().expect("export");
        if cfg.batch_norm {
            let bn = weights.before[0].bn1.as_ref().expect("bn");
            assert!(
                bn.running_mean.iter().any(|m| m.abs() > 1e-3),
                "running mean still at its initial zeros: {:?}",
                bn.running_mean
            );
        }
        // Inference mode: no autodiff, batch norm with the running statistics.
        let valid = net.valid();
        let device = Device::flex();
        let (b, n) = (2, 30);
        let input: Vec<f32> = (0..b * n * cfg.input)
            .map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0)
            .collect();
        let x = Tensor::<3>::from_data(TensorData::new(input.clone(), [b, n, cfg.input]), &device);
        let want = node_major(&data(valid.forward(x).expect("forward")), b, n, cfg.output);
        let mut plain = PlainSagcn::from_adjacency(&weights, &adj, Precision::F32)
            .expect("plain")
            .with_batch_capacity(b);
        let got = plain
            .run_batch(&node_major(&input, b, n, cfg.input), b)
            .expect("run")
            .to_vec();
        assert_slices_close(
            "plain evaluator vs burn inference mode",
            &got,
            &want,
            Tol::new(1e-5, 1e-5),
        );
        // A second call reuses the buffers and gives the same answer.
        let again = plain
            .run_batch(&node_major(&input, b, n, cfg.input), b)
            .expect("run");
        assert_slices_close("second run", again, &got, Tol::EXACT);
    }
}

#[test]
fn plain_weights_round_trip_into_a_fresh_network() {
    let cfg = small(SagcnConfig::egnet(2));
    let adj = grid_adjacency(5, 4);
    let net = trained(&cfg, &adj).valid();
    let weights = net.plain_weights().expect("export");
    let device = Device::flex();
    let fresh = Sagcn::from_adjacency(&cfg, &adj, &device).expect("fresh");
    let x = Tensor::<3>::random([2, 20, 18], Distribution::Normal(0.0, 1.0), &device);
    let before = data(fresh.forward(x.clone()).expect("forward"));
    let loaded = fresh.load_plain_weights(&weights).expect("import");
    assert_eq!(loaded.plain_weights().expect("export"), weights);
    let want = data(net.forward(x.clone()).expect("forward"));
    assert_slices_close(
        "imported vs exported",
        &data(loaded.forward(x).expect("forward")),
        &want,
        Tol::EXACT,
    );
    assert!(
        before != want,
        "a fresh network should differ before the import"
    );
    // Weights of another network are an error.
    let other = Sagcn::from_adjacency(&small(SagcnConfig::deltanet(2)), &adj, &device)
        .expect("deltanet")
        .plain_weights()
        .expect("export");
    let fresh = Sagcn::from_adjacency(&cfg, &adj, &device).expect("fresh");
    assert!(matches!(
        fresh.load_plain_weights(&other),
        Err(NetError::Config(_))
    ));
}

#[test]
fn bad_configs_are_errors() {
    let device = Device::flex();
    let adj = grid_adjacency(3, 3);
    let mut c = SagcnConfig::egnet(2);
    c.hidden = 0;
    assert!(matches!(
        Sagcn::from_adjacency(&c, &adj, &device),
        Err(NetError::Config(_))
    ));
    let net = Sagcn::from_adjacency(&small(SagcnConfig::egnet(2)), &adj, &device).expect("net");
    let wrong = Tensor::<3>::zeros([1, 9, 5], &device);
    assert!(matches!(net.forward(wrong), Err(NetError::Sagc(_))));
}
