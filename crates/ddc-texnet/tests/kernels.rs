//! Every kernel against its naive reference (tests/common), on random inputs with odd channel
//! counts and every instruction set this CPU runs.

mod common;

use ddc_testkit::{assert_slices_close, signed_values, Tol};
use ddc_texnet::kernels::{head, instance_norm, Act, ConvKind, ConvLayer};
use ddc_texnet::{Isa, IsaLevel, LayerShape, TexNetError, NORM_EPSILON};

/// Channel counts (odd ones, one below and above the 6-row block) and sides (narrower and
/// wider than the 16-texel tile).
const CASES: [(usize, usize, usize); 6] = [
    (1, 1, 2),
    (3, 5, 4),
    (7, 13, 8),
    (5, 6, 16),
    (15, 7, 32),
    (4, 3, 64),
];

fn tol(k: usize) -> Tol {
    // f32 sums of k products of values ≤ 1 against the f64 reference.
    Tol::new(2e-6 * (k as f64).sqrt(), 1e-5)
}

#[test]
fn down_convolution_matches_the_naive_reference_on_every_isa() {
    for isa in Isa::available() {
        println!("isa: {isa}");
        for (n, &(ci, co, side)) in CASES.iter().enumerate() {
            let x = signed_values(ci * side * side, 10 + n as u64);
            let w = signed_values(co * ci * 16, 20 + n as u64);
            let b = signed_values(co, 30 + n as u64);
            let shape = LayerShape {
                c_in: ci,
                c_out: co,
                side_in: side,
                side_out: side / 2,
                norm: false,
            };
            let mut layer = ConvLayer::new(ConvKind::Down, shape, &w, &b).unwrap();
            for a in [Act::Identity, Act::LeakyRelu(0.2), Act::Relu] {
                let mut got = vec![f32::NAN; co * (side / 2).pow(2)];
                layer.run(isa, &[&x], a, &mut got).unwrap();
                let want = common::conv_down(&common::act(&x, a), ci, side, &w, &b, co);
                let what = format!("{isa} down {ci}→{co} at {side}² with {a:?}");
                assert_slices_close(&what, &got, &want, tol(ci * 16));
            }
        }
    }
}

#[test]
fn transposed_convolution_matches_the_naive_reference_on_every_isa() {
    for isa in Isa::available() {
        println!("isa: {isa}");
        for (n, &(ci, co, side)) in CASES.iter().enumerate() {
            let side = (side / 2).max(1);
            let x = signed_values(ci * side * side, 40 + n as u64);
            let w = signed_values(ci * co * 16, 50 + n as u64);
            let b = signed_values(co, 60 + n as u64);
            let shape = LayerShape {
                c_in: ci,
                c_out: co,
                side_in: side,
                side_out: 2 * side,
                norm: false,
            };
            let mut layer = ConvLayer::new(ConvKind::Up, shape, &w, &b).unwrap();
            let mut got = vec![f32::NAN; co * (2 * side).pow(2)];
            layer.run(isa, &[&x], Act::Relu, &mut got).unwrap();
            let want = common::conv_up(&common::act(&x, Act::Relu), ci, side, &w, &b, co);
            let what = format!("{isa} up {ci}→{co} at {side}²");
            assert_slices_close(&what, &got, &want, tol(ci * 4));
        }
    }
}

#[test]
fn concatenated_sources_equal_one_concatenated_input() {
    let (c1, c2, co, side) = (3, 4, 5, 8);
    let x1 = signed_values(c1 * side * side, 1);
    let x2 = signed_values(c2 * side * side, 2);
    let cat: Vec<f32> = x1.iter().chain(&x2).copied().collect();
    let w = signed_values((c1 + c2) * co * 16, 3);
    let b = signed_values(co, 4);
    let shape = LayerShape {
        c_in: c1 + c2,
        c_out: co,
        side_in: side,
        side_out: 2 * side,
        norm: false,
    };
    let mut layer = ConvLayer::new(ConvKind::Up, shape, &w, &b).unwrap();
    let (mut split, mut whole) = (
        vec![0.0; co * 4 * side * side],
        vec![0.0; co * 4 * side * side],
    );
    layer
        .run(Isa::detect(), &[&x1, &x2], Act::Relu, &mut split)
        .unwrap();
    layer
        .run(Isa::detect(), &[&cat], Act::Relu, &mut whole)
        .unwrap();
    assert_slices_close("split vs concatenated sources", &split, &whole, Tol::EXACT);
}

#[test]
fn isa_levels_agree_closely_and_repeated_calls_are_identical() {
    let shape = LayerShape {
        c_in: 9,
        c_out: 11,
        side_in: 32,
        side_out: 16,
        norm: false,
    };
    let x = signed_values(9 * 32 * 32, 7);
    let w = signed_values(9 * 11 * 16, 8);
    let b = signed_values(11, 9);
    let mut layer = ConvLayer::new(ConvKind::Down, shape, &w, &b).unwrap();
    let mut outs = Vec::new();
    for isa in Isa::available() {
        let (mut a, mut again) = (vec![0.0; 11 * 256], vec![0.0; 11 * 256]);
        layer.run(isa, &[&x], Act::LeakyRelu(0.2), &mut a).unwrap();
        layer
            .run(isa, &[&x], Act::LeakyRelu(0.2), &mut again)
            .unwrap();
        assert_slices_close(&format!("{isa}: second call"), &again, &a, Tol::EXACT);
        outs.push((isa, a));
    }
    for (isa, o) in &outs[1..] {
        assert_slices_close(
            &format!("{isa} vs {}", outs[0].0),
            o,
            &outs[0].1,
            tol(9 * 16),
        );
    }
}

#[test]
fn wrong_lengths_are_typed_errors() {
    let shape = LayerShape {
        c_in: 2,
        c_out: 3,
        side_in: 8,
        side_out: 4,
        norm: false,
    };
    let w = vec![0.0; 2 * 3 * 16];
    assert!(matches!(
        ConvLayer::new(ConvKind::Down, shape, &w[1..], &[0.0; 3]),
        Err(TexNetError::Input { what: "weight", .. })
    ));
    assert!(matches!(
        ConvLayer::new(ConvKind::Up, shape, &w, &[0.0; 3]),
        Err(TexNetError::Arch { .. })
    ));
    let mut layer = ConvLayer::new(ConvKind::Down, shape, &w, &[0.0; 3]).unwrap();
    let mut out = vec![0.0; 3 * 16];
    let r = layer.run(Isa::detect(), &[&[0.0; 127]], Act::Identity, &mut out);
    assert!(
        matches!(
            r,
            Err(TexNetError::Input {
                expected: 128,
                got: 127,
                ..
            })
        ),
        "{r:?}"
    );
    let r = layer.run(Isa::detect(), &[&[0.0; 128]], Act::Identity, &mut out[1..]);
    assert!(matches!(r, Err(TexNetError::Input { .. })), "{r:?}");
    let r = instance_norm(&mut [0.0; 10], &[1.0; 3], &[0.0; 3], 1e-5);
    assert!(matches!(r, Err(TexNetError::Input { .. })), "{r:?}");
    let r = head(&[0.5; 4], &[0.0; 3], &mut [0.0; 4]);
    assert!(matches!(r, Err(TexNetError::Input { .. })), "{r:?}");
}

#[test]
fn instance_norm_matches_the_naive_reference() {
    for (n, &(c, texels)) in [(1, 4), (3, 7), (5, 64), (7, 1024)].iter().enumerate() {
        let mut x: Vec<f32> = signed_values(c * texels, 70 + n as u64)
            .iter()
            .map(|v| 3.0 * v + 0.5)
            .collect();
        let gamma: Vec<f32> = signed_values(c, 80 + n as u64)
            .iter()
            .map(|v| 1.0 + 0.3 * v)
            .collect();
        let beta = signed_values(c, 90 + n as u64);
        let want = common::instance_norm(&x, &gamma, &beta);
        instance_norm(&mut x, &gamma, &beta, NORM_EPSILON).unwrap();
        assert_slices_close(
            &format!("instance norm [{c}, {texels}]"),
            &x,
            &want,
            Tol::new(1e-5, 1e-5),
        );
    }
}

#[test]
fn activations_match_their_definitions() {
    let mut x = signed_values(257, 5);
    x.extend([0.0, -0.0, f32::MIN_POSITIVE, -f32::MIN_POSITIVE]);
    for a in [Act::Identity, Act::Relu, Act::LeakyRelu(0.2)] {
        let mut got = vec![f32::NAN; x.len()];
        a.apply_into(&x, &mut got);
        assert_slices_close(&format!("{a:?}"), &got, &common::act(&x, a), Tol::EXACT);
        let n = (x.len() - 1) / 2;
        let (mut even, mut odd) = (vec![f32::NAN; n], vec![f32::NAN; n]);
        a.deinterleave_into(&x[1..], &mut even, &mut odd);
        let act = common::act(&x, a);
        let want_even: Vec<f32> = act.iter().skip(1).step_by(2).take(n).copied().collect();
        let want_odd: Vec<f32> = act.iter().skip(2).step_by(2).take(n).copied().collect();
        assert_slices_close(&format!("{a:?} even"), &even, &want_even, Tol::EXACT);
        assert_slices_close(&format!("{a:?} odd"), &odd, &want_odd, Tol::EXACT);
    }
}

#[test]
fn head_matches_sigmoid_of_logit_plus_h_and_stays_in_the_unit_interval() {
    let n = 3 * 64 * 64 + 5;
    let texture: Vec<f32> = signed_values(n, 11).iter().map(|v| 0.6 * v + 0.5).collect();
    let mut h: Vec<f32> = signed_values(n, 12).iter().map(|v| 8.0 * v).collect();
    // Clamped texels and large residuals.
    let mut texture = texture;
    texture[..4].copy_from_slice(&[0.0, 1.0, -0.5, 2.0]);
    h[4..8].copy_from_slice(&[60.0, -60.0, 0.0, 0.0]);
    let mut got = vec![f32::NAN; n];
    head(&texture, &h, &mut got).unwrap();
    assert_slices_close(
        "head",
        &got,
        &common::head(&texture, &h),
        Tol::new(1e-6, 1e-5),
    );
    for (i, v) in got.iter().enumerate().skip(6) {
        assert!(*v > 0.0 && *v < 1.0, "texel {i}: {v} outside (0, 1)");
    }
}

/// Naive weight gradient of a down convolution: `dw[o, c, ky, kx] = Σ g[o, y, x] ·
/// x[c, 2y + ky − 1, 2x + kx − 1]`.
fn naive_weight_grad(x: &[f32], ci: usize, side: usize, g: &[f32], co: usize) -> Vec<f32> {
    let ho = side / 2;
    let mut dw = vec![0.0f32; co * ci * 16];
    for o in 0..co {
        for c in 0..ci {
            for ky in 0..4 {
                for kx in 0..4 {
                    let mut s = 0.0f64;
                    for y in 0..ho {
                        for xo in 0..ho {
                            let iy = (2 * y + ky) as isize - 1;
                            let ix = (2 * xo + kx) as isize - 1;
                            if iy < 0 || ix < 0 || iy >= side as isize || ix >= side as isize {
                                continue;
                            }
                            let v = x[(c * side + iy as usize) * side + ix as usize];
                            s += f64::from(g[(o * ho + y) * ho + xo]) * f64::from(v);
                        }
                    }
                    dw[((o * ci + c) * 4 + ky) * 4 + kx] = s as f32;
                }
            }
        }
    }
    dw
}

#[test]
fn weight_gradient_matches_the_naive_reference_on_every_isa() {
    for isa in Isa::available() {
        println!("isa: {isa}");
        for (n, &(ci, co, side)) in CASES.iter().enumerate() {
            // The AVX2 loop takes output grids that are a multiple of 8, the portable loop the rest.
            let grid = side / 2;
            let path = if isa.level() == IsaLevel::Avx2 && grid % 8 == 0 {
                "avx2"
            } else {
                "portable"
            };
            println!("  dW {ci}→{co} at {side}²: {path} loop");
            let x = signed_values(ci * side * side, 100 + n as u64);
            let g = signed_values(co * (side / 2).pow(2), 110 + n as u64);
            let shape = LayerShape {
                c_in: ci,
                c_out: co,
                side_in: side,
                side_out: side / 2,
                norm: false,
            };
            let mut layer = ConvLayer::new(
                ConvKind::Down,
                shape,
                &vec![0.0; ci * co * 16],
                &vec![0.0; co],
            )
            .unwrap();
            let mut dw = vec![f32::NAN; ci * co * 16];
            layer.weight_grad(isa, &x, &g, &mut dw, false).unwrap();
            let want = naive_weight_grad(&x, ci, side, &g, co);
            let texels = (side / 2).pow(2);
            assert_slices_close(
                &format!("{isa} dW {ci}→{co} at {side}²"),
                &dw,
                &want,
                tol(texels),
            );
            // Accumulating adds a second image's gradient.
            layer.weight_grad(isa, &x, &g, &mut dw, true).unwrap();
            let twice: Vec<f32> = want.iter().map(|v| 2.0 * v).collect();
            assert_slices_close(&format!("{isa} dW accumulated"), &dw, &twice, tol(texels));
        }
    }
}

#[test]
fn transposed_convolution_weight_gradient_is_the_down_layers_with_roles_swapped() {
    // y = convT(x, W): dW[c, o, ky, kx] = Σ x[c, iy, ix] · g[o, 2iy + ky − 1, 2ix + kx − 1].
    let (ci, co, side) = (5, 3, 8);
    let x = signed_values(ci * side * side, 120);
    let g = signed_values(co * 4 * side * side, 121);
    let mut want = vec![0.0f32; ci * co * 16];
    for c in 0..ci {
        for o in 0..co {
            for ky in 0..4 {
                for kx in 0..4 {
                    let mut s = 0.0f64;
                    for iy in 0..side {
                        for ix in 0..side {
                            let oy = (2 * iy + ky) as isize - 1;
                            let ox = (2 * ix + kx) as isize - 1;
                            let out = 2 * side as isize;
                            if oy < 0 || ox < 0 || oy >= out || ox >= out {
                                continue;
                            }
                            let gv = g[(o * 2 * side + oy as usize) * 2 * side + ox as usize];
                            s += f64::from(x[(c * side + iy) * side + ix]) * f64::from(gv);
                        }
                    }
                    want[((c * co + o) * 4 + ky) * 4 + kx] = s as f32;
                }
            }
        }
    }
    let adjoint = LayerShape {
        c_in: co,
        c_out: ci,
        side_in: 2 * side,
        side_out: side,
        norm: false,
    };
    let mut layer = ConvLayer::new(
        ConvKind::Down,
        adjoint,
        &vec![0.0; ci * co * 16],
        &vec![0.0; ci],
    )
    .unwrap();
    for isa in Isa::available() {
        let mut dw = vec![0.0; ci * co * 16];
        layer.weight_grad(isa, &g, &x, &mut dw, false).unwrap();
        assert_slices_close(
            &format!("{isa}: transposed dW"),
            &dw,
            &want,
            tol(side * side),
        );
    }
}

#[test]
fn each_convolution_is_the_adjoint_of_the_other_with_the_same_weight() {
    // <down(x), g> = <x, up(g)> with both layers on the same [C_out, C_in, 4, 4] array.
    let (ci, co, side) = (7, 5, 16);
    let w = signed_values(co * ci * 16, 130);
    let x = signed_values(ci * side * side, 131);
    let g = signed_values(co * (side / 2).pow(2), 132);
    let down_shape = LayerShape {
        c_in: ci,
        c_out: co,
        side_in: side,
        side_out: side / 2,
        norm: false,
    };
    let up_shape = LayerShape {
        c_in: co,
        c_out: ci,
        side_in: side / 2,
        side_out: side,
        norm: false,
    };
    for isa in Isa::available() {
        let mut down = ConvLayer::new(ConvKind::Down, down_shape, &w, &vec![0.0; co]).unwrap();
        let mut up = ConvLayer::new(ConvKind::Up, up_shape, &w, &vec![0.0; ci]).unwrap();
        let (mut y, mut dx) = (vec![0.0; g.len()], vec![0.0; x.len()]);
        down.run(isa, &[&x], Act::Identity, &mut y).unwrap();
        up.run(isa, &[&g], Act::Identity, &mut dx).unwrap();
        let dot = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| f64::from(*p) * f64::from(*q))
                .sum::<f64>()
        };
        let (lhs, rhs) = (dot(&y, &g), dot(&x, &dx));
        println!("{isa}: <down x, g> = {lhs}, <x, up g> = {rhs}");
        assert!(
            (lhs - rhs).abs() <= 1e-4 * lhs.abs().max(1.0),
            "{isa}: {lhs} vs {rhs}"
        );
    }
}
