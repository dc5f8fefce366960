//! The ablation baselines: shapes, the Chebyshev filter against a dense computation, gradients
//! against finite differences, burnpack round trips, and a tiny fit.

use burn::module::Param;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use ddc_learn::baselines::{ChebConv, ChebGraph, ChebNet, ChebNetConfig, FcNet, FcNetConfig};
use ddc_learn::sagc::mesh::grid_adjacency;
use ddc_testkit::{assert_slices_close, Tol};
use std::path::PathBuf;
use std::sync::Arc;

/// A scratch directory removed on drop (no dev-dependency needed).
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("ddc-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&p).expect("temp dir");
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn data<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32 tensor")
}

fn small_cheb(input: usize, output: usize) -> ChebNetConfig {
    ChebNetConfig {
        input,
        hidden: 8,
        output,
        blocks: 2,
        ..ChebNetConfig::default()
    }
}

#[test]
fn shapes_of_both_baselines() {
    let device = Device::flex();
    let adj = grid_adjacency(5, 4);
    let x = Tensor::<3>::random([2, 20, 9], Distribution::Normal(0.0, 1.0), &device);
    let mut cfg = ChebNetConfig::deltanet(2);
    cfg.hidden = 8;
    let net = ChebNet::from_adjacency(&cfg, &adj, &device).expect("chebnet");
    assert_eq!(net.forward(x.clone()).expect("forward").dims(), [2, 20, 3]);
    let eg = ChebNet::from_adjacency(&ChebNetConfig::egnet(2), &adj, &device).expect("egnet");
    let xe = Tensor::<3>::random([3, 20, 18], Distribution::Normal(0.0, 1.0), &device);
    assert_eq!(eg.forward(xe).expect("forward").dims(), [3, 20, 6]);
    // Wrong node count or width is an error, not a panic.
    assert!(net.forward(Tensor::zeros([1, 19, 9], &device)).is_err());
    assert!(net.forward(Tensor::zeros([1, 20, 8], &device)).is_err());

    let mut fc = FcNetConfig::egnet(21, 30);
    fc.width = 32;
    let fcnet = FcNet::new(&fc, &device).expect("fc");
    assert_eq!(fcnet.layers.len(), 19, "the paper's depth");
    let y = fcnet
        .forward(Tensor::zeros([4, 21], &device))
        .expect("forward");
    assert_eq!(y.dims(), [4, 30, 6]);
    let fd = FcNet::new(&FcNetConfig::deltanet(21, 50), &device).expect("fc delta");
    assert_eq!(
        fd.forward(Tensor::zeros([1, 21], &device))
            .expect("fwd")
            .dims(),
        [1, 50, 3]
    );
    assert!(fcnet.forward(Tensor::zeros([1, 20], &device)).is_err());
    assert!(FcNet::new(&FcNetConfig { layers: 0, ..fc }, &device).is_err());
    assert!(ChebNet::from_adjacency(&ChebNetConfig { order: 0, ..cfg }, &adj, &device).is_err());
    assert!(
        ChebGraph::from_adjacency(&[vec![3]], 10).is_err(),
        "out-of-range neighbour"
    );
}

#[test]
fn lambda_max_of_known_spectra() {
    // Odd cycle C5: normalised-Laplacian eigenvalues 1 − cos(2πk/5), largest 1 + cos(π/5).
    let c5: Vec<Vec<u32>> = (0..5u32).map(|i| vec![(i + 1) % 5, (i + 4) % 5]).collect();
    let g = ChebGraph::from_adjacency(&c5, 200).expect("graph");
    let want = 1.0 + (std::f32::consts::PI / 5.0).cos();
    assert!(
        (g.lambda_max() - want).abs() < 1e-4,
        "C5: {} vs {want}",
        g.lambda_max()
    );
    // Complete graph K4: eigenvalues 0 and n/(n−1).
    let k4: Vec<Vec<u32>> = (0..4u32)
        .map(|i| (0..4).filter(|&j| j != i).collect())
        .collect();
    let g = ChebGraph::from_adjacency(&k4, 200).expect("graph");
    assert!(
        (g.lambda_max() - 4.0 / 3.0).abs() < 1e-4,
        "K4: {}",
        g.lambda_max()
    );
    // No edges: λ_max falls back to 2, L̃ = −I.
    let g = ChebGraph::from_adjacency(&[vec![], vec![]], 10).expect("graph");
    assert_eq!(g.lambda_max(), 2.0);
    assert_eq!(g.dense(), vec![-1.0, 0.0, 0.0, -1.0]);
}

/// The scaled Laplacian and the whole layer against a dense f64 computation from scratch.
#[test]
fn chebyshev_layer_matches_dense_reference() {
    let (nx, ny, fin, fout, order, batch) = (4, 3, 3, 2, 4, 2);
    let adj = grid_adjacency(nx, ny);
    let n = adj.len();
    let graph = Arc::new(ChebGraph::from_adjacency(&adj, 300).expect("graph"));
    let lambda = graph.lambda_max() as f64;
    // Dense L̃ = 2(I − D^{-1/2} A D^{-1/2})/λ − I.
    let mut lt = vec![0f64; n * n];
    for k in 0..n {
        lt[k * n + k] = 2.0 / lambda - 1.0;
        for &l in &adj[k] {
            let v = 1.0 / ((adj[k].len() * adj[l as usize].len()) as f64).sqrt();
            lt[k * n + l as usize] = -2.0 * v / lambda;
        }
    }
    let got_lt = graph.dense();
    let lt32: Vec<f32> = lt.iter().map(|&v| v as f32).collect();
    assert_slices_close("L̃", &got_lt, &lt32, Tol::new(1e-5, 1e-5));

    let device = Device::flex();
    let mut layer = ChebConv::new(graph.clone(), order, fin, fout, 1.0, &device).expect("layer");
    let bias = Tensor::<1>::random([fout], Distribution::Normal(0.0, 1.0), &device);
    layer.bias = Param::from_tensor(bias);
    let x = Tensor::<3>::random([batch, n, fin], Distribution::Normal(0.0, 1.0), &device);
    let y = data(layer.forward(x.clone()).expect("forward"));
    let (xv, w, b) = (data(x), data(layer.weights.val()), data(layer.bias.val()));
    let mut want = vec![0f32; batch * n * fout];
    for bb in 0..batch {
        // T_k as [N, H] in f64 by the recurrence on the dense matrix.
        let t0: Vec<f64> = xv[bb * n * fin..(bb + 1) * n * fin]
            .iter()
            .map(|&v| v as f64)
            .collect();
        let matvec = |t: &[f64]| -> Vec<f64> {
            let mut o = vec![0f64; n * fin];
            for k in 0..n {
                for j in 0..n {
                    for f in 0..fin {
                        o[k * fin + f] += lt[k * n + j] * t[j * fin + f];
                    }
                }
            }
            o
        };
        let mut terms = vec![t0.clone(), matvec(&t0)];
        while terms.len() < order {
            let m = matvec(&terms[terms.len() - 1]);
            let p = &terms[terms.len() - 2];
            terms.push(m.iter().zip(p).map(|(a, b)| 2.0 * a - b).collect());
        }
        for k in 0..n {
            for o in 0..fout {
                let mut s = b[o] as f64;
                for (kk, t) in terms.iter().enumerate().take(order) {
                    for f in 0..fin {
                        s += t[k * fin + f] * w[(kk * fin + f) * fout + o] as f64;
                    }
                }
                want[(bb * n + k) * fout + o] = s as f32;
            }
        }
    }
    assert_slices_close("Chebyshev layer vs dense", &y, &want, Tol::new(1e-4, 1e-4));

    // The plain-slice L̃x agrees with the dense matrix too.
    let xs: Vec<f32> = (0..n * 2).map(|i| (i as f32 * 0.37).sin()).collect();
    let mut ys = vec![0f32; n * 2];
    graph.apply(&xs, 2, &mut ys).expect("apply");
    let mut wd = vec![0f32; n * 2];
    for k in 0..n {
        for j in 0..n {
            for f in 0..2 {
                wd[k * 2 + f] += lt32[k * n + j] * xs[j * 2 + f];
            }
        }
    }
    assert_slices_close("L̃x on slices", &ys, &wd, Tol::new(1e-5, 1e-5));
    assert!(graph.apply(&xs[1..], 2, &mut ys).is_err());
}

/// Central differences of L = Σ y·g against autodiff, for a few input and weight entries.
#[test]
fn gradients_match_finite_differences() {
    let device = Device::flex().autodiff();
    let adj = grid_adjacency(4, 3);
    let n = adj.len();
    let mut cfg = small_cheb(3, 2);
    cfg.batch_norm = false;
    cfg.dense_block = true;
    cfg.output_gain = 1.0;
    let net = ChebNet::from_adjacency(&cfg, &adj, &device).expect("net");
    let x = Tensor::<3>::random([2, n, 3], Distribution::Normal(0.0, 1.0), &device);
    let g = Tensor::<3>::random([2, n, 2], Distribution::Normal(0.0, 1.0), &device);
    let loss = |net: &ChebNet, x: Tensor<3>| -> f64 {
        let y = net.forward(x).expect("forward");
        (y * g.clone()).sum().into_scalar::<f32>() as f64
    };
    let xg = x.clone().require_grad();
    let y = net.forward(xg.clone()).expect("forward");
    let grads = (y * g.clone()).sum().backward();
    let gx = data(xg.grad(&grads).expect("dL/dx"));
    let gw = data(net.input.weights.grad(&grads).expect("dL/dW_input"));
    let gb = data(net.after[0].conv2.bias.grad(&grads).expect("dL/db"));
    let gd = data(
        net.dense
            .as_ref()
            .expect("dense")
            .weight
            .grad(&grads)
            .expect("dL/dW_dense"),
    );

    let eps = 1e-2f32;
    let xv = data(x.clone());
    for &i in &[0usize, 7, 20, 41] {
        let shifted = |s: f32| {
            let mut v = xv.clone();
            v[i] += s;
            Tensor::<3>::from_data(TensorData::new(v, [2, n, 3]), &device)
        };
        let fd = (loss(&net, shifted(eps)) - loss(&net, shifted(-eps))) / (2.0 * eps as f64);
        assert_slices_close(
            &format!("dL/dx[{i}]"),
            &[gx[i]],
            &[fd as f32],
            Tol::new(2e-2, 2e-2),
        );
    }
    // Weight entries: perturb the parameter tensor and rebuild the layer.
    let w = data(net.input.weights.val());
    let wdims = net.input.weights.dims();
    for &i in &[0usize, 5, w.len() - 1] {
        let with = |s: f32| {
            let mut v = w.clone();
            v[i] += s;
            let mut m = net.clone();
            m.input.weights =
                Param::from_tensor(Tensor::from_data(TensorData::new(v, wdims), &device));
            loss(&m, x.clone())
        };
        let fd = (with(eps) - with(-eps)) / (2.0 * eps as f64);
        assert_slices_close(
            &format!("dL/dW_input[{i}]"),
            &[gw[i]],
            &[fd as f32],
            Tol::new(2e-2, 2e-2),
        );
    }
    assert!(
        gb.iter().all(|v| v.is_finite()) && gb.iter().any(|v| *v != 0.0),
        "bias grads {gb:?}"
    );
    assert!(gd.iter().any(|v| *v != 0.0), "dense block gets no gradient");

    // The FC baseline too: input entries.
    let fc = FcNet::new(
        &FcNetConfig {
            width: 8,
            output_gain: 1.0,
            ..FcNetConfig::egnet(5, 3)
        },
        &device,
    )
    .expect("fc");
    let xf = Tensor::<2>::random([2, 5], Distribution::Normal(0.0, 1.0), &device);
    let gf = Tensor::<3>::random([2, 3, 6], Distribution::Normal(0.0, 1.0), &device);
    let floss = |x: Tensor<2>| {
        (fc.forward(x).expect("fc") * gf.clone())
            .sum()
            .into_scalar::<f32>() as f64
    };
    let xr = xf.clone().require_grad();
    let grads = (fc.forward(xr.clone()).expect("fc") * gf.clone())
        .sum()
        .backward();
    let gxf = data(xr.grad(&grads).expect("dL/dx fc"));
    let gl0 = data(fc.layers[0].weight.grad(&grads).expect("dL/dW0"));
    assert!(
        gl0.iter().any(|v| *v != 0.0),
        "first FC layer gets no gradient through 19 layers"
    );
    let xfv = data(xf);
    for i in [0usize, 3, 9] {
        let sh = |s: f32| {
            let mut v = xfv.clone();
            v[i] += s;
            Tensor::<2>::from_data(TensorData::new(v, [2, 5]), &device)
        };
        let fd = (floss(sh(eps)) - floss(sh(-eps))) / (2.0 * eps as f64);
        assert_slices_close(
            &format!("FC dL/dx[{i}]"),
            &[gxf[i]],
            &[fd as f32],
            Tol::new(2e-2, 2e-2),
        );
    }
}

#[test]
fn save_load_round_trip() {
    let device = Device::flex();
    let dir = TempDir::new("baselines-roundtrip");
    let adj = grid_adjacency(4, 4);
    let cfg = ChebNetConfig {
        dense_block: true,
        ..small_cheb(6, 3)
    };
    let a = ChebNet::from_adjacency(&cfg, &adj, &device).expect("a");
    let path = dir.0.join("cheb.bpk");
    a.save(&path).expect("save");
    let b = ChebNet::from_adjacency(&cfg, &adj, &device)
        .expect("b")
        .load(&path)
        .expect("load");
    let x = Tensor::<3>::random([2, 16, 6], Distribution::Normal(0.0, 1.0), &device);
    let (ya, yb) = (
        data(a.forward(x.clone()).expect("a")),
        data(b.forward(x).expect("b")),
    );
    assert_slices_close("ChebNet reloaded", &yb, &ya, Tol::EXACT);

    let fcfg = FcNetConfig {
        width: 16,
        ..FcNetConfig::deltanet(7, 10)
    };
    let fa = FcNet::new(&fcfg, &device).expect("fa");
    let fpath = dir.0.join("fc.bpk");
    fa.save(&fpath).expect("save");
    let fb = FcNet::new(&fcfg, &device)
        .expect("fb")
        .load(&fpath)
        .expect("load");
    let x = Tensor::<2>::random([3, 7], Distribution::Normal(0.0, 1.0), &device);
    let (ya, yb) = (
        data(fa.forward(x.clone()).expect("a")),
        data(fb.forward(x).expect("b")),
    );
    assert_slices_close("FcNet reloaded", &yb, &ya, Tol::EXACT);
    // A checkpoint of another shape is an error.
    let other = FcNet::new(&FcNetConfig { width: 8, ..fcfg }, &device).expect("other");
    assert!(other.load(&fpath).is_err());
    assert!(FcNet::new(&fcfg, &device)
        .expect("c")
        .load(&dir.0.join("missing.bpk"))
        .is_err());
}

/// A few dozen Adam steps lower the MSE to a fixed random target.
#[test]
fn tiny_fit_lowers_the_loss() {
    let device = Device::flex().autodiff();
    let adj = grid_adjacency(4, 3);
    let n = adj.len();
    let x = Tensor::<3>::random([4, n, 3], Distribution::Normal(0.0, 1.0), &device);
    let target = Tensor::<3>::random([4, n, 2], Distribution::Normal(0.0, 0.5), &device);
    let mut net = ChebNet::from_adjacency(&small_cheb(3, 2), &adj, &device).expect("net");
    let mut optim = AdamConfig::new().init();
    let mse = |net: &ChebNet| {
        (net.forward(x.clone()).expect("fwd") - target.clone())
            .powi_scalar(2)
            .mean()
    };
    let first = mse(&net).into_scalar::<f32>();
    for _ in 0..40 {
        let loss = mse(&net);
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(1e-2, net, grads);
    }
    let last = mse(&net).into_scalar::<f32>();
    assert!(last < 0.7 * first, "ChebNet MSE {first} → {last}");

    let xf = Tensor::<2>::random([8, 5], Distribution::Normal(0.0, 1.0), &device);
    // One target for every sample: a deep unnormalised FC net at initialisation maps all
    // inputs to nearly the same output, so per-sample random targets plateau at their mean.
    let tf =
        Tensor::<3>::random([1, 4, 3], Distribution::Normal(0.0, 0.5), &device).expand([8, 4, 3]);
    let mut fc = FcNet::new(
        &FcNetConfig {
            width: 16,
            ..FcNetConfig::deltanet(5, 4)
        },
        &device,
    )
    .expect("fc");
    let mut optim = AdamConfig::new().init();
    let mse = |fc: &FcNet| {
        (fc.forward(xf.clone()).expect("fwd") - tf.clone())
            .powi_scalar(2)
            .mean()
    };
    let first = mse(&fc).into_scalar::<f32>();
    for _ in 0..40 {
        let grads = GradientsParams::from_grads(mse(&fc).backward(), &fc);
        fc = optim.step(1e-2, fc, grads);
    }
    let last = mse(&fc).into_scalar::<f32>();
    assert!(last < 0.7 * first, "FcNet MSE {first} → {last}");
}
