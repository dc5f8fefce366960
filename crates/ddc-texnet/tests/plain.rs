//! The plain TexNet against the naive reference network, its output range, and its weight
//! files.

mod common;

use ddc_testkit::{assert_slices_close, signed_values, Tol};
use ddc_texnet::{clamp_static, Isa, PlainTexNet, TexNetArch, TexNetError, TexNetWeights};

/// A small TexNet with odd widths: 32², depth 4 (levels 16², 8², 4², 2²), widths 3, 6, 12, 12.
fn small() -> TexNetArch {
    TexNetArch {
        in_channels: 5,
        size: 32,
        base_width: 3,
        max_width: 12,
        depth: 4,
        dropout: 0.5,
        up_dropout_blocks: 2,
    }
}

fn texture(arch: &TexNetArch, seed: u64) -> Vec<f32> {
    signed_values(arch.texture_len(), seed)
        .iter()
        .map(|v| 0.5 + 0.5 * v)
        .collect()
}

#[test]
fn plain_texnet_matches_the_naive_reference_on_every_isa() {
    for arch in [
        small(),
        TexNetArch {
            depth: 5,
            ..small()
        },
        TexNetArch {
            depth: 1,
            up_dropout_blocks: 0,
            ..small()
        },
    ] {
        let w = TexNetWeights::random(&arch, 3).unwrap();
        let input = signed_values(arch.input_len(), 4);
        let tex = texture(&arch, 5);
        let want = common::texnet(&w, &input, &tex);
        for isa in Isa::available() {
            let mut net = PlainTexNet::with_isa(w.clone(), isa).unwrap();
            let mut got = vec![f32::NAN; arch.texture_len()];
            net.forward(&input, &tex, &mut got).unwrap();
            let what = format!("{isa}: TexNet depth {}", arch.depth);
            println!(
                "{what}: max diff {:e}",
                ddc_testkit::max_abs_diff(&got, &want).0
            );
            assert_slices_close(&what, &got, &want, Tol::new(2e-5, 1e-4));
        }
    }
}

#[test]
fn demo_output_has_the_texture_shape_and_lies_in_the_open_unit_interval() {
    let arch = TexNetArch::demo();
    let w = TexNetWeights::random(&arch, 1).unwrap();
    let mut net = PlainTexNet::new(w).unwrap();
    println!("isa: {}, {} multiply-adds", net.isa(), net.multiply_adds());
    let input = signed_values(arch.input_len(), 2);
    let tex = texture(&arch, 3);
    let mut out = vec![f32::NAN; arch.texture_len()];
    net.forward(&input, &tex, &mut out).unwrap();
    assert_eq!(out.len(), 3 * 256 * 256);
    for (i, v) in out.iter().enumerate() {
        assert!(*v > 0.0 && *v < 1.0, "texel {i}: {v} outside (0, 1)");
    }
    // Random weights move the texture: the head is not trivial.
    let moved = out
        .iter()
        .zip(&tex)
        .filter(|(o, t)| (**o - **t).abs() > 1e-2)
        .count();
    assert!(moved > out.len() / 2, "only {moved} texels moved");
    let again = {
        let mut o = vec![0.0; out.len()];
        net.forward(&input, &tex, &mut o).unwrap();
        o
    };
    assert_slices_close("second forward", &again, &out, Tol::EXACT);
}

#[test]
fn a_zero_head_reproduces_the_static_texture() {
    let arch = small();
    let mut w = TexNetWeights::random(&arch, 8).unwrap();
    w.up[0].conv.weight.iter_mut().for_each(|v| *v = 0.0);
    w.up[0].conv.bias.iter_mut().for_each(|v| *v = 0.0);
    let mut tex = texture(&arch, 9);
    tex[..3].copy_from_slice(&[0.0, 1.0, 0.5]);
    let mut net = PlainTexNet::new(w).unwrap();
    let mut out = vec![0.0; arch.texture_len()];
    net.forward(&signed_values(arch.input_len(), 10), &tex, &mut out)
        .unwrap();
    let clamped: Vec<f32> = tex.iter().map(|&t| clamp_static(t)).collect();
    assert_slices_close(
        "zero head vs clamped texture",
        &out,
        &clamped,
        Tol::new(1e-6, 1e-6),
    );
    assert_slices_close("zero head vs texture", &out, &tex, Tol::abs(1.0001e-3));
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let arch = TexNetArch {
        size: 64,
        depth: 6,
        ..small()
    };
    let w = TexNetWeights::random(&arch, 12).unwrap();
    let input = signed_values(arch.input_len(), 13);
    let tex = texture(&arch, 14);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut net = PlainTexNet::new(w.clone()).unwrap();
        let mut out = vec![0.0; arch.texture_len()];
        pool.install(|| net.forward(&input, &tex, &mut out))
            .unwrap();
        out
    };
    assert_slices_close("1 vs 3 threads", &run(1), &run(3), Tol::EXACT);
}

#[test]
fn forward_rejects_wrong_lengths() {
    let arch = small();
    let mut net = PlainTexNet::new(TexNetWeights::random(&arch, 1).unwrap()).unwrap();
    let (n, t) = (arch.input_len(), arch.texture_len());
    let r = net.forward(&vec![0.0; n - 1], &vec![0.5; t], &mut vec![0.0; t]);
    assert!(
        matches!(r, Err(TexNetError::Input { what: "input", .. })),
        "{r:?}"
    );
    let r = net.forward(&vec![0.0; n], &vec![0.5; t + 1], &mut vec![0.0; t]);
    assert!(
        matches!(
            r,
            Err(TexNetError::Input {
                what: "static texture",
                ..
            })
        ),
        "{r:?}"
    );
    let r = net.forward(&vec![0.0; n], &vec![0.5; t], &mut [0.0; 2]);
    assert!(
        matches!(r, Err(TexNetError::Input { what: "output", .. })),
        "{r:?}"
    );
}

#[test]
fn weights_round_trip_through_a_file_byte_identically() {
    let dir = tempfile::tempdir().unwrap();
    let arch = small();
    let w = TexNetWeights::random(&arch, 21).unwrap();
    let path = dir.path().join("texnet.safetensors");
    w.save(&path).unwrap();
    let back = TexNetWeights::load(&path).unwrap();
    assert_eq!(back, w);
    let again = dir.path().join("again.safetensors");
    back.save(&again).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap(),
        "bytes differ"
    );
    let names: Vec<String> = w
        .tensors()
        .into_iter()
        .map(|(n, s, _)| format!("{n} {s:?}"))
        .collect();
    for expected in [
        "down.0.conv.weight [3, 5, 4, 4]",
        "down.1.norm.gamma [6]",
        "up.3.conv.weight [12, 12, 4, 4]",
        "up.1.conv.weight [12, 3, 4, 4]",
        "up.0.conv.weight [6, 3, 4, 4]",
        "up.0.conv.bias [3]",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} missing from {names:?}"
        );
    }
    assert!(!names.iter().any(|n| n.starts_with("down.0.norm")
        || n.starts_with("down.3.norm")
        || n.starts_with("up.0.norm")));
    let params: usize = w.tensors().iter().map(|(_, _, v)| v.len()).sum();
    assert_eq!(params, arch.parameters());
}

#[test]
fn bad_weight_files_are_typed_errors_naming_file_and_tensor() {
    let dir = tempfile::tempdir().unwrap();
    let arch = small();
    let w = TexNetWeights::random(&arch, 22).unwrap();
    let path = dir.path().join("w.safetensors");
    // A file of another architecture read as this one: the metadata wins, so change a tensor.
    let mut wrong = w.clone();
    wrong.down[1].conv.bias.pop();
    assert!(
        matches!(wrong.save(&path), Err(TexNetError::Inconsistent { ref tensor, .. }) if tensor == "down.1.conv.bias")
    );
    let mut wrong = w.clone();
    wrong.up[2].norm = None;
    assert!(
        matches!(wrong.validate(), Err(TexNetError::Inconsistent { ref tensor, .. }) if tensor == "up.2.norm")
    );
    let missing = dir.path().join("missing.safetensors");
    let e = TexNetWeights::load(&missing).unwrap_err();
    assert!(
        matches!(e, TexNetError::Io { .. }) && e.to_string().contains("missing.safetensors"),
        "{e}"
    );
    std::fs::write(&path, b"not a safetensors file").unwrap();
    let e = TexNetWeights::load(&path).unwrap_err();
    assert!(matches!(e, TexNetError::Format { .. }), "{e}");
    // Metadata of a deeper network than the tensors hold.
    let bytes = w.to_bytes().unwrap();
    let text = String::from_utf8_lossy(&bytes[..200]).to_string();
    assert!(text.contains("\"depth\":\"4\""), "{text}");
    let deeper = replace(&bytes, b"\"depth\":\"4\"", b"\"depth\":\"5\"");
    let e = TexNetWeights::from_bytes(&deeper, &path).unwrap_err();
    assert!(
        matches!(
            e,
            TexNetError::Shape { .. } | TexNetError::MissingTensor { .. }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("w.safetensors"), "{e}");
    let shallower = replace(&bytes, b"\"depth\":\"4\"", b"\"depth\":\"3\"");
    let e = TexNetWeights::from_bytes(&shallower, &path).unwrap_err();
    assert!(
        matches!(
            e,
            TexNetError::Shape { .. } | TexNetError::UnexpectedTensor { .. }
        ),
        "{e}"
    );
    let other = replace(&bytes, b"ddc-texnet", b"ddc-sagcnn");
    let e = TexNetWeights::from_bytes(&other, &path).unwrap_err();
    assert!(
        matches!(e, TexNetError::Metadata { ref key, .. } if key == "format"),
        "{e}"
    );
    let invalid = replace(&bytes, b"\"size\":\"32\"", b"\"size\":\"31\"");
    let e = TexNetWeights::from_bytes(&invalid, &path).unwrap_err();
    assert!(
        matches!(e, TexNetError::Metadata { .. }) && e.to_string().contains("size"),
        "{e}"
    );
}

/// `bytes` with the first `from` replaced by `to` (of equal length).
fn replace(bytes: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    assert_eq!(from.len(), to.len());
    let at = bytes
        .windows(from.len())
        .position(|w| w == from)
        .expect("pattern present");
    let mut out = bytes.to_vec();
    out[at..at + to.len()].copy_from_slice(to);
    out
}
