//! The burn TexNet: inference mode equals `ddc_texnet::PlainTexNet` on the same (random,
//! non-trivial) weights; output shape and range; the initial network reproduces the static
//! texture; plain weights round trip; dropout only in training; shape errors; the custom
//! convolution op (ddc-texnet's kernels) against burn's convolutions, forward and gradients.

use burn::module::Module;
use burn::nn::conv::{Conv2dConfig, ConvTranspose2dConfig};
use burn::nn::PaddingConfig2d;
use burn::tensor::Distribution;
use burn::tensor::{Device, Tensor, TensorData};
use ddc_learn::nets::texnet::{static_logit_tensor, ConvImpl, TexNet, TexNetArch, TexNetError};
use ddc_testkit::{assert_slices_close, signed_values, Tol};
use ddc_texnet::{PlainTexNet, TexNetWeights};

fn data(t: Tensor<4>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().unwrap_or_default()
}

/// 32², depth 4 (levels 16² … 2²), odd widths 5, 10, 20, 20.
fn small() -> TexNetArch {
    TexNetArch {
        in_channels: 15,
        size: 32,
        base_width: 5,
        max_width: 20,
        depth: 4,
        dropout: 0.5,
        up_dropout_blocks: 2,
    }
}

fn texture(len: usize, seed: u64) -> Vec<f32> {
    signed_values(len, seed)
        .iter()
        .map(|v| 0.5 + 0.5 * v)
        .collect()
}

fn input(arch: &TexNetArch, batch: usize, seed: u64, device: &Device) -> (Vec<f32>, Tensor<4>) {
    let v = signed_values(batch * arch.input_len(), seed);
    let (c, s) = (arch.in_channels, arch.size);
    let t = Tensor::from_data(TensorData::new(v.clone(), [batch, c, s, s]), device);
    (v, t)
}

/// burn (train = false) against the plain network for every image of a batch.
fn check_against_plain(arch: &TexNetArch, seed: u64) {
    let device = Device::flex();
    let w = TexNetWeights::random(arch, seed).expect("weights");
    let net = TexNet::from_plain(&w, &device).expect("burn net");
    let batch = 2;
    let (x, xt) = input(arch, batch, seed + 1, &device);
    let tex = texture(arch.texture_len(), seed + 2);
    let logit = static_logit_tensor(&tex, arch.size, &device).expect("logit");
    let y = data(net.forward(xt, logit, false).expect("forward"));
    assert_eq!(y.len(), batch * arch.texture_len());
    let mut plain = PlainTexNet::new(w).expect("plain net");
    for b in 0..batch {
        let mut out = vec![0.0; arch.texture_len()];
        let n = arch.input_len();
        plain
            .forward(&x[b * n..(b + 1) * n], &tex, &mut out)
            .expect("plain forward");
        let want = &y[b * out.len()..(b + 1) * out.len()];
        let what = format!(
            "{}² depth {} widths {}/{}: image {b}, plain ({}) vs burn",
            arch.size,
            arch.depth,
            arch.base_width,
            arch.max_width,
            plain.isa()
        );
        println!(
            "{what}: max diff {:e}",
            ddc_testkit::max_abs_diff(&out, want).0
        );
        assert_slices_close(&what, &out, want, Tol::abs(1e-5));
        // The outputs are far from the static texture: the comparison is not trivial.
        let moved = out
            .iter()
            .zip(&tex)
            .filter(|(o, t)| (**o - **t).abs() > 0.05)
            .count();
        assert!(moved > out.len() / 4, "{what}: only {moved} texels moved");
    }
}

#[test]
fn burn_inference_equals_the_plain_texnet_at_32() {
    check_against_plain(&small(), 3);
}

#[test]
fn burn_inference_equals_the_plain_texnet_for_demo_widths_at_64() {
    let arch = TexNetArch {
        size: 64,
        depth: 6,
        ..TexNetArch::demo()
    };
    check_against_plain(&arch, 7);
}

#[test]
fn output_has_the_texture_shape_and_lies_in_the_open_unit_interval() {
    let device = Device::flex();
    let arch = small();
    let net = TexNet::from_plain(&TexNetWeights::random(&arch, 1).unwrap(), &device).unwrap();
    let (_, x) = input(&arch, 3, 2, &device);
    let tex = texture(arch.texture_len(), 3);
    let logit = static_logit_tensor(&tex, arch.size, &device).unwrap();
    let y = net.forward(x.clone(), logit.clone(), false).unwrap();
    assert_eq!(y.dims(), [3, 3, 32, 32]);
    let v = data(y);
    for (i, p) in v.iter().enumerate() {
        assert!(*p > 0.0 && *p < 1.0, "entry {i}: {p} outside (0, 1)");
    }
    // A per-image logit [B, 3, S, S] gives the same as the broadcast [1, 3, S, S].
    let per_image = Tensor::cat(vec![logit.clone(), logit.clone(), logit], 0);
    let w = data(net.forward(x, per_image, false).unwrap());
    assert_slices_close("per-image vs broadcast logit", &w, &v, Tol::EXACT);
}

#[test]
fn initial_network_reproduces_the_static_texture() {
    let device = Device::flex();
    let arch = TexNetArch::tiny();
    let net = TexNet::new(&arch, &device).unwrap();
    let (_, x) = input(&arch, 2, 5, &device);
    let mut tex = texture(arch.texture_len(), 6);
    tex[..3].copy_from_slice(&[0.0, 1.0, 0.5]);
    let logit = static_logit_tensor(&tex, arch.size, &device).unwrap();
    let y = data(net.forward(x, logit, false).unwrap());
    for b in 0..2 {
        let got = &y[b * tex.len()..(b + 1) * tex.len()];
        assert_slices_close(
            &format!("image {b} vs static texture"),
            got,
            &tex,
            Tol::abs(1.0001e-3),
        );
    }
    // The plain network of the initial weights agrees.
    let mut plain = PlainTexNet::new(net.plain_weights().unwrap()).unwrap();
    let mut out = vec![0.0; tex.len()];
    plain
        .forward(&vec![0.3; arch.input_len()], &tex, &mut out)
        .unwrap();
    assert_slices_close(
        "plain initial vs static texture",
        &out,
        &tex,
        Tol::abs(1.0001e-3),
    );
}

#[test]
fn plain_weights_round_trip_and_name_burns_shapes() {
    let device = Device::flex();
    let arch = small();
    let w = TexNetWeights::random(&arch, 11).unwrap();
    let net = TexNet::from_plain(&w, &device).unwrap();
    assert_eq!(net.plain_weights().unwrap(), w);
    assert_eq!(
        net.up[1].conv.weight.dims(),
        [20, 5, 4, 4],
        "ConvTranspose2d: [C_in, C_out, 4, 4]"
    );
    assert_eq!(
        net.down[1].conv.weight.dims(),
        [10, 5, 4, 4],
        "Conv2d: [C_out, C_in, 4, 4]"
    );
    assert_eq!(net.num_params(), arch.parameters());
    let fresh = TexNet::new(&arch, &device)
        .unwrap()
        .plain_weights()
        .unwrap();
    assert!(
        fresh.up[0].conv.weight.iter().all(|v| *v == 0.0),
        "zero head"
    );
    assert!(fresh.down[2].conv.weight.iter().any(|v| *v != 0.0));
}

#[test]
fn dropout_runs_in_training_only_and_gradients_reach_every_block() {
    let device = Device::flex().autodiff();
    let arch = small();
    let net = TexNet::from_plain(&TexNetWeights::random(&arch, 13).unwrap(), &device).unwrap();
    let (_, x) = input(&arch, 1, 14, &device);
    let tex = texture(arch.texture_len(), 15);
    let logit = static_logit_tensor(&tex, arch.size, &device).unwrap();
    let eval = data(net.forward(x.clone(), logit.clone(), false).unwrap());
    let eval2 = data(net.forward(x.clone(), logit.clone(), false).unwrap());
    assert_slices_close("eval is deterministic", &eval2, &eval, Tol::EXACT);
    let y = net.forward(x, logit, true).unwrap();
    let train = data(y.clone());
    let (d, _) = ddc_testkit::max_abs_diff(&train, &eval);
    assert!(
        d > 1e-3,
        "training output equals eval output (max diff {d}): no dropout"
    );
    let grads = y.sum().backward();
    for (i, b) in net.down.iter().enumerate() {
        let g = b.conv.weight.grad(&grads).expect("down grad");
        let g = g.into_data().try_into_vec::<f32>().unwrap();
        assert!(g.iter().any(|v| *v != 0.0), "down.{i}: zero gradient");
    }
    let g = net.up[0].conv.weight.grad(&grads).expect("head grad");
    assert!(g
        .into_data()
        .try_into_vec::<f32>()
        .unwrap()
        .iter()
        .any(|v| *v != 0.0));
    // Biases are trained too (the first block's is not followed by a norm).
    let bias = net.down[0].conv.bias.as_ref().expect("bias");
    let g = bias.grad(&grads).expect("down.0 bias gradient");
    assert!(g
        .into_data()
        .try_into_vec::<f32>()
        .unwrap()
        .iter()
        .any(|v| *v != 0.0));
}

#[test]
fn wrong_shapes_are_typed_errors() {
    let device = Device::flex();
    let arch = small();
    let net = TexNet::new(&arch, &device).unwrap();
    let logit = Tensor::<4>::zeros([1, 3, 32, 32], &device);
    let r = net.forward(
        Tensor::zeros([1, 14, 32, 32], &device),
        logit.clone(),
        false,
    );
    assert!(
        matches!(r, Err(TexNetError::Shape { what: "input", .. })),
        "{r:?}"
    );
    let r = net.forward(
        Tensor::zeros([2, 15, 32, 32], &device),
        Tensor::zeros([3, 3, 32, 32], &device),
        false,
    );
    assert!(
        matches!(
            r,
            Err(TexNetError::Shape {
                what: "static_logit",
                ..
            })
        ),
        "{r:?}"
    );
    assert!(matches!(
        static_logit_tensor(&[0.5; 10], 32, &device),
        Err(TexNetError::Shape { .. })
    ));
    let bad = TexNetArch {
        depth: 6,
        ..small()
    };
    assert!(matches!(
        TexNet::new(&bad, &device),
        Err(TexNetError::Plain(_))
    ));
}

fn vals<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().unwrap_or_default()
}

/// One convolution through the custom op (`tex_conv`) against burn's `Conv2d` /
/// `ConvTranspose2d` with the same parameters: the output and, for the loss `Σ y · g` with a
/// random `g`, the gradients of input, weight and bias. Batches 1 and 2, odd channel counts,
/// output grids of 2, 4 (the weight gradient's portable loop) and 16 (its AVX2 loop).
#[test]
fn custom_convolutions_equal_burns_forward_and_gradients() {
    let device = Device::flex().autodiff();
    let uniform = Distribution::Uniform(-1.0, 1.0);
    // (c_in, c_out, the larger side: the down input, the up output).
    for (ci, co, side) in [(3, 5, 4), (3, 5, 8), (7, 6, 32), (15, 16, 32)] {
        for (batch, transposed) in [(1, false), (2, false), (1, true), (2, true)] {
            let (side_in, side_out) = if transposed {
                (side / 2, side)
            } else {
                (side, side / 2)
            };
            let x =
                Tensor::<4>::random([batch, ci, side_in, side_in], uniform, &device).require_grad();
            let g = Tensor::<4>::random([batch, co, side_out, side_out], uniform, &device);
            // burn's modules initialise weight and bias (both trained, non-zero).
            let (y_burn, w, b) = if transposed {
                let conv = ConvTranspose2dConfig::new([ci, co], [4, 4])
                    .with_stride([2, 2])
                    .with_padding([1, 1])
                    .init(&device);
                let (w, b) = (
                    conv.weight.val(),
                    conv.bias.as_ref().map(|b| b.val()).expect("bias"),
                );
                assert_eq!(w.dims(), [ci, co, 4, 4]);
                (conv.forward(x.clone()), w, b)
            } else {
                let conv = Conv2dConfig::new([ci, co], [4, 4])
                    .with_stride([2, 2])
                    .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                    .init(&device);
                let (w, b) = (
                    conv.weight.val(),
                    conv.bias.as_ref().map(|b| b.val()).expect("bias"),
                );
                assert_eq!(w.dims(), [co, ci, 4, 4]);
                (conv.forward(x.clone()), w, b)
            };
            let y_ours =
                ddc_learn::nets::texnet::tex_conv(x.clone(), w.clone(), b.clone(), transposed)
                    .expect("custom op");
            let what = format!(
                "{} {ci}→{co} at {side_in}², batch {batch}",
                if transposed { "up" } else { "down" }
            );
            assert_eq!(y_ours.dims(), y_burn.dims(), "{what}: output shape");
            assert_slices_close(
                &format!("{what}: forward"),
                &vals(y_ours.clone()),
                &vals(y_burn.clone()),
                Tol::new(1e-5, 1e-5),
            );
            let grads_burn = (y_burn * g.clone()).sum().backward();
            let grads_ours = (y_ours * g).sum().backward();
            // Sums of up to batch · side² products of values ≤ 1: relative to their size.
            let tol = Tol::new(1e-4, 1e-4);
            let pick = |t: &Tensor<4>, grads| vals(t.grad(grads).expect("gradient"));
            assert_slices_close(
                &format!("{what}: dx"),
                &pick(&x, &grads_ours),
                &pick(&x, &grads_burn),
                tol,
            );
            assert_slices_close(
                &format!("{what}: dW"),
                &pick(&w, &grads_ours),
                &pick(&w, &grads_burn),
                tol,
            );
            let db = |grads| vals(b.grad(grads).expect("bias gradient"));
            assert_slices_close(
                &format!("{what}: db"),
                &db(&grads_ours),
                &db(&grads_burn),
                tol,
            );
        }
    }
}

/// The whole network with the custom convolutions (the default) and with burn's: the same
/// output and L1 loss, and the same gradient for every parameter (convolution weights and
/// biases, norm γ and β), batch 2, inference mode (dropout would draw different masks).
#[test]
fn texnet_with_custom_convolutions_equals_texnet_with_burns() {
    let device = Device::flex().autodiff();
    let arch = small();
    let w = TexNetWeights::random(&arch, 17).unwrap();
    let ours = TexNet::from_plain(&w, &device).unwrap();
    assert_eq!(ours.conv_impl(), ConvImpl::Auto);
    let burns = TexNet::from_plain(&w, &device)
        .unwrap()
        .with_conv_impl(ConvImpl::Burn);
    let (_, x) = input(&arch, 2, 18, &device);
    let tex = texture(arch.texture_len(), 19);
    let logit = static_logit_tensor(&tex, arch.size, &device).unwrap();
    let target = Tensor::<4>::random([2, 3, 32, 32], Distribution::Uniform(0.0, 1.0), &device);
    let loss = |net: &TexNet| {
        let y = net.forward(x.clone(), logit.clone(), false).unwrap();
        ((y.clone() - target.clone()).abs().mean(), y)
    };
    let ((l1, y1), (l2, y2)) = (loss(&ours), loss(&burns));
    assert_slices_close("forward", &vals(y1), &vals(y2), Tol::abs(1e-5));
    assert_slices_close(
        "loss",
        &vals(l1.clone()),
        &vals(l2.clone()),
        Tol::new(1e-6, 1e-5),
    );
    let (g1, g2) = (l1.backward(), l2.backward());
    // Every parameter, by name, in the same order for both networks (same modules).
    let params = |net: &TexNet, grads: &burn::tensor::Gradients| {
        let mut out = Vec::new();
        for (i, d) in net.down.iter().enumerate() {
            out.push((
                format!("down.{i}.conv.weight"),
                d.conv.weight.val().grad(grads).map(vals),
            ));
            out.push((
                format!("down.{i}.conv.bias"),
                d.conv
                    .bias
                    .as_ref()
                    .and_then(|b| b.val().grad(grads))
                    .map(vals),
            ));
            if let Some(n) = &d.norm {
                out.push((
                    format!("down.{i}.norm.gamma"),
                    n.gamma.as_ref().and_then(|p| p.val().grad(grads)).map(vals),
                ));
                out.push((
                    format!("down.{i}.norm.beta"),
                    n.beta.as_ref().and_then(|p| p.val().grad(grads)).map(vals),
                ));
            }
        }
        for (i, u) in net.up.iter().enumerate() {
            out.push((
                format!("up.{i}.conv.weight"),
                u.conv.weight.val().grad(grads).map(vals),
            ));
            out.push((
                format!("up.{i}.conv.bias"),
                u.conv
                    .bias
                    .as_ref()
                    .and_then(|b| b.val().grad(grads))
                    .map(vals),
            ));
            if let Some(n) = &u.norm {
                out.push((
                    format!("up.{i}.norm.gamma"),
                    n.gamma.as_ref().and_then(|p| p.val().grad(grads)).map(vals),
                ));
                out.push((
                    format!("up.{i}.norm.beta"),
                    n.beta.as_ref().and_then(|p| p.val().grad(grads)).map(vals),
                ));
            }
        }
        out
    };
    let (ours, burns) = (params(&ours, &g1), params(&burns, &g2));
    let max_abs = |g: &[f32]| f64::from(g.iter().fold(0f32, |m, v| m.max(v.abs())));
    let global = burns
        .iter()
        .filter_map(|(_, g)| g.as_deref())
        .map(max_abs)
        .fold(0.0, f64::max);
    for ((name, a), (_, b)) in ours.into_iter().zip(burns) {
        let a = a.unwrap_or_else(|| panic!("{name}: no gradient (custom convolutions)"));
        let b = b.unwrap_or_else(|| panic!("{name}: no gradient (burn's convolutions)"));
        // Gradients span orders of magnitude between layers: the tolerance is relative to the
        // parameter's largest, plus a floor from the network's largest (a bias before an
        // instance norm has gradient 0: both sides are rounding noise, ~1e-10 here).
        let scale = max_abs(&b);
        let tol = Tol::new(1e-4 * scale + 1e-6 * global, 1e-3);
        assert_slices_close(
            &format!("{name} gradient (max |g| {scale:e}, network {global:e})"),
            &a,
            &b,
            tol,
        );
    }
}
