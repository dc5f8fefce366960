//! The bundle file (`.ddcb`): round trips (every field, byte-identical rewrites), posing
//! through a read bundle, version and field errors, and a sweep of truncations and header
//! byte flips (each a typed error or a valid bundle, never a panic). The mutation fuzzer is
//! in `bundle_fuzz.rs`.

use std::path::Path;

use ddc_core::{Camera, Mesh};
use ddc_runtime::bundle::{Standardisation, VERSION_MAJOR};
use ddc_runtime::synth::{self, SynthSpec};
use ddc_runtime::{Bundle, BundleError};
use ddc_sagc::InputStandardisation;
use ddc_texnet::{TexNetArch, TexNetWeights};
use glam::{Mat3, Mat4, Vec2, Vec3};

/// The synthetic character with every optional part filled: uvs, normals, colours, a
/// texture, segmentation (rigidity kept from before it: the bundle stores rigidity as is),
/// two cameras with lighting, standardisations, a small TexNet and a config.
pub fn full_bundle() -> Bundle {
    let mut b = synth::bundle(SynthSpec::tiny(), 11).expect("synthetic bundle");
    let c = &mut b.character;
    let n = c.vertex_count();
    let m: &mut Mesh = &mut c.mesh;
    m.uvs = m
        .positions
        .iter()
        .map(|p| Vec2::new(p.x.atan2(p.z) / 6.3 + 0.5, p.y - 0.6))
        .collect();
    m.face_uvs = m.faces.clone();
    m.normals = m.vertex_normals(&m.positions);
    m.colors = vec![Vec3::new(0.2, 0.5, 0.9); n];
    c.texture = Some(image::RgbImage::from_fn(8, 4, |x, y| {
        image::Rgb([(x * 30) as u8, (y * 60) as u8, 7])
    }));
    c.segmentation = Some((0..n).map(|i| (i % 13) as u8).collect());
    let camera = |name: &str, x: f32| Camera {
        name: name.into(),
        sensor: [36.0, 24.0],
        width: 64,
        height: 48,
        intrinsic: Mat3::from_cols(
            Vec3::new(50.0, 0.0, 0.0),
            Vec3::new(0.5, 51.0, 0.0),
            Vec3::new(32.0, 24.0, 1.0),
        ),
        extrinsic: Mat4::from_translation(Vec3::new(x, -1.0, 3.0)),
    };
    b.cameras = vec![camera("0", 0.1), camera("cam b", -0.2)];
    b.lighting = Some(vec![
        std::array::from_fn(|i| i as f32 * 0.01),
        std::array::from_fn(|i| 1.0 - i as f32 * 0.02),
    ]);
    let (k, h) = (b.egnet.nodes, b.egnet.input);
    b.standardisation = Standardisation {
        egnet: Some(InputStandardisation {
            features: h,
            mean: (0..k * h).map(|i| i as f32 * 0.1).collect(),
            scale: vec![0.5; k * h],
        }),
        deltanet: None,
    };
    // A small TexNet on the bundle's window: 16², widths 2 → 4, 3 levels.
    let arch = TexNetArch {
        in_channels: 3 * (b.options.frames_before + 1) + 6,
        size: 16,
        base_width: 2,
        max_width: 4,
        depth: 3,
        dropout: 0.5,
        up_dropout_blocks: 1,
    };
    b.texnet = Some(TexNetWeights::random(&arch, 5).expect("TexNet weights"));
    b.config = Some("preset = \"tiny\"\n".into());
    b.fps = 30.0;
    b
}

/// Asserts that two bundles hold the same values, field by field (the character by its
/// debug form, which prints every f32 exactly).
pub fn assert_same(a: &Bundle, b: &Bundle) {
    assert_eq!(a.name, b.name);
    let (ca, cb) = (format!("{:?}", a.character), format!("{:?}", b.character));
    if ca != cb {
        let at = ca.bytes().zip(cb.bytes()).position(|(x, y)| x != y);
        let i = at.unwrap_or(ca.len().min(cb.len())).saturating_sub(80);
        panic!(
            "characters differ at byte {at:?}:\n{}\n{}",
            &ca[i..(i + 200).min(ca.len())],
            &cb[i..(i + 200).min(cb.len())]
        );
    }
    assert_eq!(a.egnet, b.egnet, "egnet");
    assert_eq!(a.deltanet, b.deltanet, "deltanet");
    assert_eq!(a.texnet, b.texnet, "texnet");
    assert_eq!(a.options, b.options, "options");
    assert_eq!(a.fps, b.fps, "fps");
    assert_eq!(a.cameras, b.cameras, "cameras");
    assert_eq!(a.lighting, b.lighting, "lighting");
    assert_eq!(a.standardisation, b.standardisation, "standardisation");
    assert_eq!(a.config, b.config, "config");
}

#[test]
fn a_bundle_round_trips_every_field_and_rewrites_byte_identically() {
    let dir = tempfile::tempdir().unwrap();
    let b = full_bundle();
    let path = dir.path().join("full.ddcb");
    b.write(&path).unwrap();
    let read = Bundle::read(&path).unwrap();
    assert_same(&b, &read);
    let first = std::fs::read(&path).unwrap();
    assert_eq!(read.to_bytes().unwrap(), first, "rewriting a read bundle");
    assert_eq!(
        b.to_bytes().unwrap(),
        first,
        "writing the same bundle twice"
    );
    println!("full tiny bundle: {} bytes", first.len());
    let header = u64::from_le_bytes(first[..8].try_into().unwrap()) as usize;
    let text = std::str::from_utf8(&first[8..8 + header]).unwrap();
    assert!(
        text.starts_with("{\"__metadata__\":{\"cameras\":"),
        "{}",
        &text[..80]
    );
    assert!(text.contains(&format!("\"ddc_bundle_version\":\"{VERSION_MAJOR}.0\"")));

    // The minimal bundle: no optional part.
    let mut bare = synth::bundle(SynthSpec::tiny(), 3).unwrap();
    bare.deltanet = None;
    let p2 = dir.path().join("bare.ddcb");
    bare.write(&p2).unwrap();
    assert_same(&bare, &Bundle::read(&p2).unwrap());
}

#[test]
fn posing_a_read_bundle_equals_posing_the_bundle_it_was_written_from() {
    let dir = tempfile::tempdir().unwrap();
    let b = full_bundle();
    let path = dir.path().join("pose.ddcb");
    b.write(&path).unwrap();
    let read = Bundle::read(&path).unwrap();
    let walk = synth::walk(12);
    // Offline (a whole motion) and streaming (one pose per push), each against itself.
    let (mut ra, mut rb) = (b.runtime().unwrap(), read.runtime().unwrap());
    let (mut sa, mut sb) = (b.runtime().unwrap(), read.runtime().unwrap());
    for t in 0..walk.len() {
        let pairs = [
            (
                "frame",
                ra.frame(&walk, t).unwrap().to_vec(),
                rb.frame(&walk, t).unwrap().to_vec(),
            ),
            (
                "push",
                sa.push(&walk[t]).unwrap().to_vec(),
                sb.push(&walk[t]).unwrap().to_vec(),
            ),
        ];
        for (how, va, vb) in pairs {
            for (i, (x, y)) in va.iter().zip(&vb).enumerate() {
                assert!(
                    x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits),
                    "{how}: frame {t} vertex {i}: {x} vs {y} (|Δ| {})",
                    (*x - *y).abs().max_element()
                );
            }
        }
    }
    let skinned = b
        .character
        .pose(&walk[5], ddc_character::Skinning::Dqs)
        .unwrap();
    let v = ra.frame(&walk, 5).unwrap();
    let moved = v
        .iter()
        .zip(&skinned)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0f32, f32::max);
    println!("the random networks move vertices by up to {moved:.4} m");
    assert!(moved > 1e-5, "the networks must do something: {moved}");
}

/// `bytes` with `from` replaced by `to` (same length) in the header.
fn patched(bytes: &[u8], from: &str, to: &str) -> Vec<u8> {
    assert_eq!(from.len(), to.len());
    let i = bytes
        .windows(from.len())
        .position(|w| w == from.as_bytes())
        .unwrap_or_else(|| panic!("{from} is not in the bundle"));
    let mut out = bytes.to_vec();
    out[i..i + to.len()].copy_from_slice(to.as_bytes());
    out
}

#[test]
fn another_major_version_is_refused_naming_it_and_a_minor_one_is_read() {
    let bytes = full_bundle().to_bytes().unwrap();
    let origin = Path::new("x.ddcb");
    let v2 = patched(&bytes, "\"1.0\"", "\"2.0\"");
    match Bundle::from_bytes(&v2, origin) {
        Err(e @ BundleError::Version { .. }) => {
            let m = e.to_string();
            assert!(m.contains("2.0") && m.contains("x.ddcb"), "{m}");
        }
        other => panic!("want a version error, got {:?}", other.map(|_| ())),
    }
    let minor = patched(&bytes, "\"1.0\"", "\"1.7\"");
    assert!(
        Bundle::from_bytes(&minor, origin).is_ok(),
        "minor version 7"
    );
    let junk = patched(&bytes, "\"1.0\"", "\"one\"");
    let e = Bundle::from_bytes(&junk, origin).unwrap_err();
    assert!(
        matches!(&e, BundleError::Metadata { key, .. } if key == "ddc_bundle_version"),
        "{e}"
    );
    let other = patched(&bytes, "\"ddc-bundle\"", "\"ddc-bundlx\"");
    let e = Bundle::from_bytes(&other, origin).unwrap_err();
    assert!(matches!(e, BundleError::Format { .. }), "{e}");
}

#[test]
fn malformed_fields_are_errors_naming_the_field() {
    let bytes = full_bundle().to_bytes().unwrap();
    let origin = Path::new("f.ddcb");
    // Each patch renames one tensor or key (same length), so the reader misses it.
    let cases: [(&str, &str, &str); 6] = [
        ("\"mesh.faces\"", "\"mesh.facez\"", "mesh.faces"),
        ("\"graph.radius\"", "\"graph.radiuz\"", "graph.radius"),
        ("\"rest_pose\"", "\"rest_posz\"", "rest_pose"),
        ("\"egnet.input.bias\"", "\"egnet.input.biaz\"", "input.bias"),
        (
            "\"cameras.intrinsics\"",
            "\"cameras.intrinsicz\"",
            "cameras.intrinsics",
        ),
        ("\"runtime\":", "\"runtimz\":", "runtime"),
    ];
    for (from, to, field) in cases {
        let b = patched(&bytes, from, to);
        match Bundle::from_bytes(&b, origin) {
            Ok(_) => panic!("{from} → {to}: accepted"),
            Err(e) => {
                let m = e.to_string();
                println!("{from} → {to}: {m}");
                assert!(m.contains(field) && m.contains("f.ddcb"), "{m}");
            }
        }
    }
    // A face index past the vertices.
    let mut b = full_bundle();
    let n = b.character.vertex_count() as u32;
    b.character.mesh.faces[3][1] = n + 4;
    let e = b.to_bytes().map(|bytes| Bundle::from_bytes(&bytes, origin));
    match e {
        Ok(Err(e)) => {
            let m = e.to_string();
            assert!(m.contains("mesh.faces") && m.contains("entry 10"), "{m}");
        }
        other => panic!(
            "want a mesh.faces error, got {:?}",
            other.map(|r| r.map(|_| ()))
        ),
    }
}

#[test]
fn networks_that_do_not_fit_are_refused_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = full_bundle();
    let other = synth::character(SynthSpec {
        rings: 5,
        segments: 5,
        nodes: 6,
        shuffle: None,
    })
    .unwrap();
    b.deltanet = Some(synth::plain_networks(&other, 1).1);
    let path = dir.path().join("bad.ddcb");
    let e = b.write(&path).unwrap_err();
    assert!(
        matches!(&e, BundleError::Invalid { what, .. } if what == "deltanet"),
        "{e}"
    );
    assert!(!path.exists(), "nothing written");
    let mut b = full_bundle();
    b.lighting.as_mut().unwrap().pop();
    let e = b.to_bytes().unwrap_err();
    assert!(
        matches!(&e, BundleError::Invalid { what, .. } if what == "lighting"),
        "{e}"
    );
}

#[test]
fn every_truncation_and_header_byte_flip_is_a_typed_error_or_a_bundle() {
    let bytes = full_bundle().to_bytes().unwrap();
    let origin = Path::new("sweep.ddcb");
    let header = 8 + u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let (mut refused, mut read) = (0usize, 0usize);
    let mut check = |input: &[u8], what: &str| {
        match Bundle::from_bytes(input, origin) {
            Ok(b) => {
                read += 1;
                // A bundle that reads must pose.
                if let Ok(mut rt) = b.runtime() {
                    let _ = rt.push(&vec![0.1; b.character.dof_count()]);
                }
            }
            Err(e) => {
                refused += 1;
                let m = e.to_string();
                assert!(
                    m.contains("sweep.ddcb"),
                    "{what}: the error names no file: {m}"
                );
            }
        }
    };
    // Every cut inside the header, every 61st byte after it; one bit of every header byte.
    let cuts = (0..header).chain((header..bytes.len()).step_by(61));
    for len in cuts {
        check(&bytes[..len], &format!("truncated to {len}"));
    }
    for i in 0..header {
        let mut b = bytes.clone();
        b[i] ^= 1 << (i % 8);
        check(&b, &format!("byte {i} bit {}", i % 8));
    }
    println!(
        "{} bytes ({header} of header): {refused} typed errors, {read} read",
        bytes.len()
    );
    assert!(refused > 0);
}

#[test]
fn a_read_bundles_dynamic_texture_equals_the_bundle_it_was_written_from() {
    let dir = tempfile::tempdir().unwrap();
    let b = full_bundle();
    let path = dir.path().join("tex.ddcb");
    b.write(&path).unwrap();
    let read = Bundle::read(&path).unwrap();
    let walk = synth::walk(6);
    let mut ta = b.textured_runtime().unwrap().expect("TexNet and DeltaNet");
    let mut tb = read
        .textured_runtime()
        .unwrap()
        .expect("TexNet and DeltaNet");
    let camera = &b.cameras[0];
    let options = ddc_render::RenderOptions::default();
    let mut lit = 0usize;
    for t in 0..walk.len() {
        let (va, xa) = ta.surface(&walk, t, camera.center()).unwrap();
        let (va, xa) = (va.to_vec(), xa.to_vec());
        let (vb, xb) = tb.surface(&walk, t, camera.center()).unwrap();
        assert_eq!(va.len(), vb.len());
        for (i, (x, y)) in xa.iter().zip(xb).enumerate() {
            assert!(
                x.to_bits() == y.to_bits(),
                "frame {t}: texel value {i}: {x} vs {y} (|Δ| {})",
                (x - y).abs()
            );
        }
        let (ia, ib) = (
            ta.render(&walk, t, camera, &options).unwrap(),
            tb.render(&walk, t, camera, &options).unwrap(),
        );
        assert!(
            ia.rgb.data == ib.rgb.data,
            "frame {t}: rendered images differ"
        );
        lit += ia.mask.data.iter().filter(|&&m| m).count();
    }
    assert!(lit > 0, "the character must be in view of camera 0");
    // Without DeltaNet there is no textured runtime (TexNet was trained on delta geometry).
    let mut no_delta = b.clone();
    no_delta.deltanet = None;
    assert!(no_delta.textured_runtime().unwrap().is_none());
}

#[test]
fn a_texnet_that_does_not_fit_is_refused_before_writing() {
    let mut b = full_bundle();
    let mut arch = b.texnet.as_ref().unwrap().arch.clone();
    arch.in_channels = 3 * 9 + 6;
    b.texnet = Some(TexNetWeights::random(&arch, 1).unwrap());
    let e = b.to_bytes().unwrap_err();
    assert!(e.to_string().contains("more than"), "{e}");
    let mut b = full_bundle();
    b.character.texture = None;
    let e = b.to_bytes().unwrap_err();
    assert!(e.to_string().contains("no static texture"), "{e}");
}

/// The README's "Load a bundle" lines are the visible lines of the module's doctest (which
/// compiles and runs), so the README cannot drift from code that works.
#[test]
fn the_readme_bundle_example_is_the_doctested_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("../../README.md")).unwrap();
    let section = readme
        .split_once("### Load a bundle")
        .expect("README has a `Load a bundle` section")
        .1;
    let block = section
        .split_once("```rust\n")
        .and_then(|(_, rest)| rest.split_once("```"))
        .expect("a rust block in the section")
        .0;
    let module = std::fs::read_to_string(root.join("src/bundle/mod.rs")).unwrap();
    let doc: Vec<&str> = module
        .lines()
        .map_while(|l| l.strip_prefix("//!"))
        .map(|l| l.strip_prefix(' ').unwrap_or(l))
        .collect();
    let start = doc.iter().position(|l| *l == "```").expect("a doctest") + 1;
    let len = doc[start..].iter().position(|l| *l == "```").unwrap();
    let visible: Vec<&str> = doc[start..start + len]
        .iter()
        .copied()
        .filter(|l| !l.starts_with("# ") && *l != "#")
        .collect();
    let shown: Vec<&str> = block.lines().collect();
    assert_eq!(
        shown, visible,
        "README's bundle example differs from the doctest of ddc_runtime::bundle"
    );
}
