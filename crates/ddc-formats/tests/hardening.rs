//! Malformed inputs against the bounds of every reader: each case builds its files in a fresh
//! folder, reads, and asserts the error kind, the file and field it names (and the place,
//! where it matters), that it came back quickly, and that the folder is unchanged (a reader
//! writes nothing). Cases named `regression_…` are bugs found and fixed (most by the fuzzer
//! in `tests/fuzz.rs`): before, each hung, aborted, allocated without bound, panicked, or
//! read outside the asset's folder.

mod support;

use ddc_core::{ErrorKind, InputError, Location};
use ddc_formats::bvh::read_bvh;
use ddc_formats::capture::{read_manifest, CaptureLayoutError, PathGuard};
use ddc_formats::gltf_import::{import, import_with, ImportOptions};
use ddc_formats::obj::read_obj;
use ddc_formats::ply::read_ply;
use ddc_formats::skeletool::*;
use ddc_testkit::files::snapshot;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use support::gltf::{base64, glb, png_2x2, tiny_glb, tiny_gltf_json};

/// What a case expects of the error.
struct Want<'a> {
    kind: ErrorKind,
    /// The file named, relative to the case's folder (absolute when it starts with `/`).
    file: &'a str,
    /// The field, or its start when it ends with `*`.
    field: &'a str,
    at: Option<Location>,
}

fn want<'a>(kind: ErrorKind, file: &'a str, field: &'a str) -> Want<'a> {
    Want {
        kind,
        file,
        field,
        at: None,
    }
}

fn at(w: Want<'_>, at: Location) -> Want<'_> {
    Want { at: Some(at), ..w }
}

/// Builds `files` (name → bytes) in a fresh folder, runs `read` on it and checks `w`.
#[track_caller]
fn case<T: std::fmt::Debug>(
    files: &[(&str, &[u8])],
    read: impl FnOnce(&Path) -> Result<T, InputError>,
    w: Want<'_>,
) -> InputError {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, bytes) in files {
        let p = d.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
    check(d, read, w)
}

#[track_caller]
fn check<T: std::fmt::Debug>(
    d: &Path,
    read: impl FnOnce(&Path) -> Result<T, InputError>,
    w: Want<'_>,
) -> InputError {
    let before = snapshot(d);
    let t = Instant::now();
    let e = read(d).expect_err("a malformed input was accepted");
    let took = t.elapsed();
    println!("{e}");
    let file = if w.file.starts_with('/') {
        PathBuf::from(w.file)
    } else {
        d.join(w.file)
    };
    let field_ok = match w.field.strip_suffix('*') {
        Some(prefix) => e.field.starts_with(prefix),
        None => e.field == w.field,
    };
    assert!(
        e.kind == w.kind && e.file == file && field_ok,
        "want {:?} in {} field `{}`, got: {e}",
        w.kind,
        file.display(),
        w.field
    );
    if let Some(l) = w.at {
        assert_eq!(e.location, l, "{e}");
    }
    assert!(!e.message.is_empty(), "{e}");
    assert!(took < Duration::from_secs(2), "took {took:?}: {e}");
    assert_eq!(snapshot(d), before, "the reader wrote into the folder");
    e
}

fn symlink(target: &str, link: &Path) {
    std::os::unix::fs::symlink(target, link).unwrap();
}

// ---- Files that are not regular files --------------------------------------------------------

/// Before the fix every text reader ran `std::fs::read` on whatever it was given: a
/// `/dev/zero` named `x.skeleton` was read until memory ran out.
#[test]
fn regression_dev_zero_as_any_reader_input() {
    type Read = Box<dyn Fn(&Path) -> Result<(), InputError>>;
    let readers: Vec<(&str, Read)> = vec![
        ("x.skeleton", Box::new(|p| read_skeleton(p).map(drop))),
        ("x.motion", Box::new(|p| read_motion(p).map(drop))),
        ("x.skin", Box::new(|p| read_skin(p).map(drop))),
        ("x.calibration", Box::new(|p| read_calibration(p).map(drop))),
        (
            "segmentation.txt",
            Box::new(|p| read_segmentation(p).map(drop)),
        ),
        ("x.character", Box::new(|p| read_character(p).map(drop))),
        ("x.obj", Box::new(|p| read_obj(p).map(drop))),
        ("x.ply", Box::new(|p| read_ply(p).map(drop))),
        ("x.bvh", Box::new(|p| read_bvh(p, 0.01).map(drop))),
        ("x.glb", Box::new(|p| import(p).map(drop))),
    ];
    for (name, read) in readers {
        let dir = tempfile::tempdir().unwrap();
        symlink("/dev/zero", &dir.path().join(name));
        let e = check(
            dir.path(),
            |d| read(&d.join(name)),
            want(ErrorKind::Io, name, "file"),
        );
        assert!(e.message.contains("not a regular file"), "{name}: {e}");
    }
}

/// Opening a FIFO for reading blocks until something writes to it: the reader must look
/// before it opens.
#[test]
fn regression_fifo_is_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("x.obj");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        println!("mkfifo unavailable: skipped");
        return;
    }
    check(
        dir.path(),
        |d| read_obj(&d.join("x.obj")),
        want(ErrorKind::Io, "x.obj", "file"),
    );
}

#[test]
fn a_folder_is_not_a_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("x.ply")).unwrap();
    check(
        dir.path(),
        |d| read_ply(&d.join("x.ply")),
        want(ErrorKind::Io, "x.ply", "file"),
    );
}

#[test]
fn character_naming_a_device_is_an_io_error_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    symlink("/dev/zero", &d.join("zero.obj"));
    std::fs::write(
        d.join("a.character"),
        "skeletool character file v1.0\nskeleton\n  a.skeleton\nmesh\n  zero.obj\n",
    )
    .unwrap();
    std::fs::write(d.join("a.skeleton"), "x").unwrap();
    check(
        d,
        |d| read_character(&d.join("a.character")),
        at(
            want(ErrorKind::Io, "a.character", "mesh"),
            Location::Line(5),
        ),
    );
}

#[test]
fn obj_material_that_is_a_device_is_an_io_error_at_the_mtllib_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    symlink("/dev/zero", &d.join("m.mtl"));
    std::fs::write(d.join("a.obj"), "v 0 0 0\nmtllib m.mtl\n").unwrap();
    check(
        d,
        |d| read_obj(&d.join("a.obj")),
        at(want(ErrorKind::Io, "a.obj", "mtllib"), Location::Line(2)),
    );
}

// ---- GLB container lengths ------------------------------------------------------------------

fn set_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn glb_case(bytes: &[u8], w: Want<'_>) -> InputError {
    case(&[("t.glb", bytes)], |d| import(d.join("t.glb")), w)
}

/// Before the fix the `gltf` crate's reader allocated the header's length (up to 4 GiB)
/// before reading.
#[test]
fn regression_glb_header_length_beyond_file() {
    let mut b = tiny_glb();
    set_u32(&mut b, 8, u32::MAX);
    glb_case(
        &b,
        at(
            want(ErrorKind::Truncated, "t.glb", "GLB length"),
            Location::Byte(8),
        ),
    );
}

/// A header length under 12 underflowed `length - 12` in the `gltf` crate.
#[test]
fn regression_glb_header_length_below_its_own_size() {
    let mut b = tiny_glb();
    set_u32(&mut b, 8, 4);
    glb_case(
        &b,
        at(
            want(ErrorKind::Truncated, "t.glb", "GLB length"),
            Location::Byte(8),
        ),
    );
}

#[test]
fn regression_glb_json_chunk_length_beyond_file() {
    let mut b = tiny_glb();
    set_u32(&mut b, 12, 0x7fff_fff0);
    glb_case(
        &b,
        at(
            want(ErrorKind::Truncated, "t.glb", "JSON chunk"),
            Location::Byte(12),
        ),
    );
}

#[test]
fn regression_glb_bin_chunk_length_beyond_file() {
    let mut b = tiny_glb();
    let json_len = u32::from_le_bytes([b[12], b[13], b[14], b[15]]) as usize;
    let bin = 20 + json_len;
    set_u32(&mut b, bin, u32::MAX);
    glb_case(
        &b,
        at(
            want(ErrorKind::Truncated, "t.glb", "BIN chunk"),
            Location::Byte(bin),
        ),
    );
}

#[test]
fn glb_cut_inside_a_chunk_header() {
    let b = tiny_glb();
    let json_len = u32::from_le_bytes([b[12], b[13], b[14], b[15]]) as usize;
    let mut cut = b[..20 + json_len + 4].to_vec();
    let n = cut.len() as u32;
    set_u32(&mut cut, 8, n);
    glb_case(
        &cut,
        at(
            want(ErrorKind::Truncated, "t.glb", "BIN chunk"),
            Location::Byte(20 + json_len),
        ),
    );
}

#[test]
fn glb_version_1_is_unsupported() {
    let mut b = tiny_glb();
    set_u32(&mut b, 4, 1);
    glb_case(
        &b,
        at(
            want(ErrorKind::Unsupported, "t.glb", "GLB version"),
            Location::Byte(4),
        ),
    );
}

#[test]
fn glb_chunk_of_the_wrong_type() {
    let mut b = tiny_glb();
    b[16..20].copy_from_slice(b"BIN\0");
    glb_case(
        &b,
        at(
            want(ErrorKind::BadHeader, "t.glb", "JSON chunk"),
            Location::Byte(16),
        ),
    );
}

#[test]
fn glb_buffer_longer_than_its_bin_chunk() {
    let b = tiny_glb();
    let json_len = u32::from_le_bytes([b[12], b[13], b[14], b[15]]) as usize;
    let json = String::from_utf8(b[20..20 + json_len].to_vec()).unwrap();
    let bin = &b[20 + json_len + 8..];
    let key = r#""buffers":[{"byteLength":"#;
    let at = json.find(key).unwrap() + key.len();
    let digits = json[at..].find(|c: char| !c.is_ascii_digit()).unwrap();
    let json = format!(
        "{}{}{}",
        &json[..at],
        bin.len() + 4096,
        &json[at + digits..]
    );
    glb_case(
        &glb(json.as_bytes(), bin),
        want(ErrorKind::Truncated, "t.glb", "buffer 0"),
    );
}

#[test]
fn glb_buffers_over_the_total_limit() {
    let b = tiny_glb();
    let json_len = u32::from_le_bytes([b[12], b[13], b[14], b[15]]) as usize;
    let json = String::from_utf8(b[20..20 + json_len].to_vec()).unwrap();
    let json = json.replacen(
        r#""buffers":[{"byteLength":"#,
        r#""buffers":[{"byteLength":999999999999},{"byteLength":"#,
        1,
    );
    glb_case(
        &glb(json.as_bytes(), &b[20 + json_len + 8..]),
        want(ErrorKind::TooLarge, "t.glb", "buffer 0"),
    );
}

// ---- glTF references outside the asset's folder ---------------------------------------------

/// `tiny.gltf` whose buffer has `uri`, beside the given extra files.
fn gltf_with_buffer_uri(uri: &str) -> String {
    let json = tiny_gltf_json("tex.png");
    let start = json.find(r#","uri":"data:"#).unwrap();
    let end = start + json[start + 8..].find('"').unwrap() + 9;
    format!("{}{}", &json[..start], &json[end..]).replace(
        r#""buffers":[{"byteLength":"#,
        &format!(r#""buffers":[{{"uri":"{uri}","byteLength":"#),
    )
}

fn gltf_case(json: &str, extra: &[(&str, &[u8])], w: Want<'_>) -> InputError {
    let png = png_2x2();
    let mut files: Vec<(&str, &[u8])> = vec![("a/t.gltf", json.as_bytes()), ("a/tex.png", &png)];
    files.extend_from_slice(extra);
    case(&files, |d| import(d.join("a/t.gltf")), w)
}

/// Before the fix `../`, absolute paths and `file:` URIs were read wherever they pointed.
#[test]
fn regression_gltf_buffer_uri_leaving_the_folder() {
    for uri in [
        "../secret.bin",
        "sub/../../secret.bin",
        "/etc/passwd",
        "%2e%2e/secret.bin",
    ] {
        gltf_case(
            &gltf_with_buffer_uri(uri),
            &[("secret.bin", &[0u8; 4096][..])],
            want(ErrorKind::InvalidValue, "a/t.gltf", "buffer 0"),
        );
    }
}

#[test]
fn regression_gltf_buffer_file_scheme_is_unsupported() {
    gltf_case(
        &gltf_with_buffer_uri("file:///etc/passwd"),
        &[],
        want(ErrorKind::Unsupported, "a/t.gltf", "buffer 0"),
    );
}

#[test]
fn regression_gltf_buffer_symlink_out_of_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("a")).unwrap();
    std::fs::write(d.join("secret.bin"), [0u8; 4096]).unwrap();
    std::fs::write(d.join("a/tex.png"), png_2x2()).unwrap();
    symlink("../secret.bin", &d.join("a/buf.bin"));
    std::fs::write(d.join("a/t.gltf"), gltf_with_buffer_uri("buf.bin")).unwrap();
    let e = check(
        d,
        |d| import(d.join("a/t.gltf")),
        want(ErrorKind::InvalidValue, "a/t.gltf", "buffer 0"),
    );
    assert!(e.message.contains("outside the asset's folder"), "{e}");
}

#[test]
fn regression_gltf_buffer_that_is_a_device() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("a")).unwrap();
    std::fs::write(d.join("a/tex.png"), png_2x2()).unwrap();
    symlink("/dev/zero", &d.join("a/buf.bin"));
    std::fs::write(d.join("a/t.gltf"), gltf_with_buffer_uri("buf.bin")).unwrap();
    check(
        d,
        |d| import(d.join("a/t.gltf")),
        want(ErrorKind::Io, "a/t.gltf", "buffer 0"),
    );
}

#[test]
fn gltf_external_buffer_shorter_than_its_byte_length() {
    gltf_case(
        &gltf_with_buffer_uri("buf.bin"),
        &[("a/buf.bin", &[0u8; 16][..])],
        want(ErrorKind::Truncated, "a/t.gltf", "buffer 0"),
    );
}

#[test]
fn gltf_missing_external_buffer_names_the_gltf_and_the_path_tried() {
    let e = gltf_case(
        &gltf_with_buffer_uri("none.bin"),
        &[],
        want(ErrorKind::MissingFile, "a/t.gltf", "buffer 0"),
    );
    assert!(e.message.contains("none.bin"), "{e}");
}

#[test]
fn regression_gltf_image_uri_leaving_the_folder() {
    gltf_case(
        &tiny_gltf_json("../tex.png"),
        &[("tex.png", &png_2x2()[..])],
        want(ErrorKind::InvalidValue, "a/t.gltf", "image 0"),
    );
}

#[test]
fn gltf_data_uri_that_is_not_base64() {
    let json = tiny_gltf_json("tex.png");
    let start = json.find("data:application").unwrap();
    let bad = format!(
        "{}data:application/octet-stream;base64,@@@@{}",
        &json[..start],
        &json[start + 50..]
    );
    gltf_case(&bad, &[], want(ErrorKind::Syntax, "a/t.gltf", "buffer 0"));
}

// ---- glTF documents the gltf crate's own checks let through ---------------------------------

/// Before the fix the `gltf` crate's validation indexed the POSITION accessor before checking
/// it existed (a panic the importer caught and reported as "the glTF reader gave up").
#[test]
fn regression_gltf_position_accessor_out_of_range() {
    let json = tiny_gltf_json("tex.png").replacen(r#""POSITION":0"#, r#""POSITION":4294967295"#, 1);
    gltf_case(
        &json,
        &[],
        want(
            ErrorKind::InvalidValue,
            "a/t.gltf",
            "meshes[0].primitives[0].attributes",
        ),
    );
}

/// An unknown animation path passed validation and panicked in `Target::property`.
#[test]
fn regression_gltf_channel_target_path_invalid() {
    let json = tiny_gltf_json("tex.png").replacen(r#""path":"rotation""#, r#""path":"twist""#, 1);
    gltf_case(
        &json,
        &[],
        want(
            ErrorKind::InvalidValue,
            "a/t.gltf",
            "animations[0].channels[0].target",
        ),
    );
}

/// Channel target nodes are not validated by the `gltf` crate at all.
#[test]
fn regression_gltf_channel_target_node_out_of_range() {
    let json =
        tiny_gltf_json("tex.png").replacen(r#""target":{"node":1"#, r#""target":{"node":77"#, 1);
    gltf_case(
        &json,
        &[],
        want(
            ErrorKind::InvalidValue,
            "a/t.gltf",
            "animations[0].channels[0].target",
        ),
    );
}

/// An image with a `bufferView` but no `mimeType` panicked in `Image::source`.
#[test]
fn regression_gltf_image_view_without_mime_type() {
    let b = tiny_glb();
    let json_len = u32::from_le_bytes([b[12], b[13], b[14], b[15]]) as usize;
    let json = String::from_utf8(b[20..20 + json_len].to_vec()).unwrap();
    let json = json.replace(r#","mimeType":"image/png""#, "");
    glb_case(
        &glb(json.as_bytes(), &b[20 + json_len + 8..]),
        want(ErrorKind::InvalidValue, "t.glb", "images[0]"),
    );
}

/// Two keys a billion seconds apart were sampled at 30 fps: 3·10¹⁰ frames of every node.
#[test]
fn regression_gltf_clip_of_a_billion_seconds() {
    let json = tiny_gltf_json("tex.png");
    // The key times are the accessor after the inverse bind matrices: rewrite its bytes.
    let c = import(write_tmp(&json).path().join("t.gltf")).unwrap();
    assert_eq!(c.clips.len(), 1);
    let times_acc = 7;
    let bin = document_bin(&json);
    let off = view_offset(&json, times_acc);
    let mut bin2 = bin.clone();
    bin2[off + 8..off + 12].copy_from_slice(&1e9f32.to_le_bytes());
    let json2 = json.replace(&base64(&bin), &base64(&bin2));
    gltf_case(
        &json2,
        &[],
        at(
            want(ErrorKind::TooLarge, "a/t.gltf", "animation input"),
            Location::Accessor(times_acc),
        ),
    );
}

/// The buffer bytes of a tiny glTF's data URI.
fn document_bin(json: &str) -> Vec<u8> {
    let start = json.find(";base64,").unwrap() + 8;
    let end = start + json[start..].find('"').unwrap();
    b64(&json[start..end])
}

fn b64(s: &str) -> Vec<u8> {
    let v = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let s: Vec<u8> = s.bytes().filter(|&c| c != b'=').map(v).collect();
    let mut out = Vec::new();
    for c in s.chunks(4) {
        let n = c
            .iter()
            .enumerate()
            .fold(0u32, |a, (i, &x)| a | (x as u32) << (18 - 6 * i));
        out.extend_from_slice(&n.to_be_bytes()[1..c.len()]);
    }
    out
}

/// `byteOffset` of the view of accessor `acc` (views and accessors are one to one).
fn view_offset(json: &str, acc: usize) -> usize {
    let views = &json[json.find(r#""bufferViews":["#).unwrap()..];
    let v = views
        .split(r#"{"buffer":0,"byteOffset":"#)
        .nth(acc + 1)
        .unwrap();
    v[..v.find(',').unwrap()].parse().unwrap()
}

fn write_tmp(json: &str) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("t.gltf"), json).unwrap();
    std::fs::write(d.path().join("tex.png"), png_2x2()).unwrap();
    d
}

#[test]
fn gltf_sampling_rate_outside_its_range() {
    for fps in [0.0, -30.0, f32::NAN, 1e9] {
        let opts = ImportOptions { fps: Some(fps) };
        let png = png_2x2();
        let json = tiny_gltf_json("tex.png");
        case(
            &[("t.gltf", json.as_bytes()), ("tex.png", &png)],
            |d| import_with(d.join("t.gltf"), &opts),
            want(ErrorKind::InvalidValue, "t.gltf", "fps"),
        );
    }
}

/// A PNG whose header declares 100000 × 100000 pixels: the decoder's limits refuse it before
/// allocating 40 GB.
#[test]
fn regression_gltf_texture_declaring_a_huge_image() {
    let mut png = png_2x2();
    // IHDR data starts at byte 16: width, height (big-endian); fix its CRC after.
    png[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    png[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    let crc = crc32(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    let json = tiny_gltf_json("big.png");
    gltf_case(
        &json,
        &[("a/big.png", &png[..])],
        want(ErrorKind::TooLarge, "a/t.gltf", "image 0"),
    );
}

fn crc32(b: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &x in b {
        c ^= x as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Hundreds of channels reading one long key accessor: each is decoded anew, so the document
/// multiplied its buffer's size by the number of references. Refused at the decode budget.
#[test]
fn regression_gltf_one_accessor_named_by_thousands_of_channels() {
    let keys = 1usize << 16;
    let mut b = support::gltf::Bin::default();
    let mm = r#","min":[0,0,0],"max":[1,1,0]"#;
    let pos = b.f32s(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3", 3, mm);
    let joints = b.push(&[0u8; 12], 5121, 3, "VEC4", "");
    let w = b.f32s(&[1., 0., 0., 0.].repeat(3), "VEC4", 4, "");
    let times: Vec<f32> = (0..keys).map(|k| k as f32 / 30.0).collect();
    let t = b.f32s(&times, "SCALAR", 1, "");
    let out = b.f32s(&vec![0.0; 3 * keys], "VEC3", 3, "");
    let channels = vec![r#"{"sampler":0,"target":{"node":0,"path":"translation"}}"#; 100];
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"nodes":[{{"name":"root"}},{{"name":"body","mesh":0,"skin":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":{pos},"JOINTS_0":{joints},"WEIGHTS_0":{w}}}}}]}}],
"skins":[{{"joints":[0]}}],
"animations":[{{"samplers":[{{"input":{t},"output":{out}}}],"channels":[{}]}}],
"accessors":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{}}}]}}"#,
        channels.join(","),
        b.accessors.join(","),
        b.views.join(","),
        b.bytes.len()
    );
    glb_case(
        &glb(json.as_bytes(), &b.bytes),
        want(ErrorKind::TooLarge, "t.glb", "animation *"),
    );
}

// ---- PLY, BVH, calibration, Skeletool --------------------------------------------------------

#[test]
fn ply_ascii_declaring_billions_of_vertices() {
    let ply = "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\n\
property float y\nproperty float z\nend_header\n0 0 0\n";
    case(
        &[("t.ply", ply.as_bytes())],
        |d| read_ply(&d.join("t.ply")),
        at(
            want(ErrorKind::Truncated, "t.ply", "vertex"),
            Location::Line(9),
        ),
    );
}

#[test]
fn ply_binary_declaring_billions_of_faces() {
    let mut ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n\
property float y\nproperty float z\nelement face 4000000000\n\
property list uint int vertex_indices\nend_header\n"
        .to_vec();
    let body = ply.len();
    ply.extend_from_slice(&[0u8; 12]);
    ply.extend_from_slice(&u32::MAX.to_le_bytes());
    case(
        &[("t.ply", &ply[..])],
        |d| read_ply(&d.join("t.ply")),
        at(
            want(ErrorKind::Truncated, "t.ply", "face.vertex_indices"),
            Location::Byte(body + 16),
        ),
    );
}

const BVH: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 1 2 3\n  CHANNELS 3 Xposition Yposition \
Zposition\n  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 1\nFrame Time: 0.04\n1 2 3\n";

fn bvh_case(text: &str, scale: f32, w: Want<'_>) -> InputError {
    case(
        &[("t.bvh", text.as_bytes())],
        |d| read_bvh(d.join("t.bvh"), scale),
        w,
    )
}

/// A frame time of 1e-45 s made the frame rate infinite.
#[test]
fn regression_bvh_frame_time_of_a_denormal() {
    bvh_case(
        &BVH.replace("0.04", "1e-45"),
        0.01,
        at(
            want(ErrorKind::InvalidValue, "t.bvh", "Frame Time:"),
            Location::Line(13),
        ),
    );
}

#[test]
fn bvh_frame_time_of_days() {
    bvh_case(
        &BVH.replace("0.04", "1e6"),
        0.01,
        want(ErrorKind::InvalidValue, "t.bvh", "Frame Time:"),
    );
}

/// An offset of 1e38 units at 100 m per unit was infinite metres.
#[test]
fn regression_bvh_offset_overflowing_after_scaling() {
    bvh_case(
        &BVH.replace("OFFSET 1 2 3", "OFFSET 3e38 2 3"),
        100.0,
        at(
            want(ErrorKind::NonFinite, "t.bvh", "OFFSET"),
            Location::Line(4),
        ),
    );
}

#[test]
fn regression_bvh_position_value_overflowing_after_scaling() {
    bvh_case(
        &BVH.replace("\n1 2 3\n", "\n3e38 2 3\n"),
        100.0,
        at(
            want(ErrorKind::NonFinite, "t.bvh", "frame values"),
            Location::Line(14),
        ),
    );
}

const CALIB: &str = "Skeletool Camera Calibration File V1.0
name 0
  size 640 480
  intrinsic 500 0 320 0 0 500 240 0 0 0 1 0 0 0 0 1
  extrinsic 1 0 0 0 0 1 0 0 0 0 1 3000 0 0 0 1
";

fn calib_case(text: &str, w: Want<'_>) -> InputError {
    case(
        &[("c.calibration", text.as_bytes())],
        |d| read_calibration(&d.join("c.calibration")),
        w,
    )
}

#[test]
fn calibration_image_of_a_billion_pixels_a_side() {
    calib_case(
        &CALIB.replace("size 640 480", "size 1000000000 480"),
        at(
            want(ErrorKind::InvalidValue, "c.calibration", "size"),
            Location::Line(3),
        ),
    );
}

#[test]
fn calibration_zero_focal_length() {
    calib_case(
        &CALIB.replace("intrinsic 500", "intrinsic 0"),
        at(
            want(ErrorKind::InvalidValue, "c.calibration", "intrinsic"),
            Location::Line(4),
        ),
    );
}

/// Each DOF's name was compared with every earlier one: 100k DOFs took minutes.
#[test]
fn regression_skeleton_with_many_dofs_reads_in_linear_time() {
    let n = 100_000;
    let mut s = String::from("Skeletool Skeleton Definition V1.0\njoints: 1\n");
    s.push_str("j revolute none 0 0 0 1 0 0 1\nmarkers: 0\nscaling joints: 0\n");
    s.push_str(&format!("dofs: {n}\n"));
    for i in 0..n {
        s.push_str(&format!("d{i} 1\nnolimits\nj 1\n"));
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.skeleton");
    std::fs::write(&p, &s).unwrap();
    let t = Instant::now();
    let sk = read_skeleton(&p).unwrap();
    assert_eq!(sk.dofs.len(), n);
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "took {:?}",
        t.elapsed()
    );
    // A duplicate is still found, at its line.
    let dup = s.replacen(&format!("d{} 1\n", n - 1), "d0 1\n", 1);
    std::fs::write(&p, dup).unwrap();
    let e = read_skeleton(&p).unwrap_err();
    assert_eq!(
        (e.kind, e.field.as_str()),
        (ErrorKind::InvalidValue, "dof.name"),
        "{e}"
    );
}

/// Each bone scanned every joint: 65536 bones on 100k joints took minutes.
#[test]
fn regression_bones_resolve_in_linear_time() {
    let joints: Vec<ddc_core::Joint> = (0..100_000)
        .map(|i| ddc_core::Joint {
            name: format!("b{}_rx", i % 70_000),
            kind: ddc_core::JointKind::Revolute,
            parent: None,
            offset: ddc_core::glam::Vec3::ZERO,
            axis: ddc_core::glam::Vec3::X,
            scale: 1.0,
        })
        .collect();
    let skeleton = ddc_core::Skeleton {
        joints,
        ..Default::default()
    };
    let skin = ddc_core::Skin {
        bones: (0..65_536).map(|i| format!("b{i}")).collect(),
        ..Default::default()
    };
    let t = Instant::now();
    let j = resolve_bones(&skin, &skeleton).unwrap();
    assert!(
        t.elapsed() < Duration::from_secs(2),
        "took {:?}",
        t.elapsed()
    );
    // The last joint of the name wins: b5 is joints 5 and 70005.
    assert_eq!((j[5], j[65_535]), (70_005, 65_535));
    let unknown = ddc_core::Skin {
        bones: vec!["nope".into()],
        ..Default::default()
    };
    let e = resolve_bones(&unknown, &skeleton).unwrap_err();
    assert_eq!(
        (e.kind, e.field.as_str()),
        (ErrorKind::UnknownName, "bones")
    );
}

// ---- capture.toml ----------------------------------------------------------------------------

/// The manifest with `edit` applied to its TOML text; the error must name `field`.
#[track_caller]
fn manifest_case(edit: impl FnOnce(String) -> String, field: &str) {
    let text = edit(support::capture_manifest().to_toml_string().unwrap());
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("capture.toml");
    std::fs::write(&p, &text).unwrap();
    let before = snapshot(dir.path());
    let guard = PathGuard::new(dir.path()).unwrap();
    match read_manifest(&p, &guard) {
        Err(CaptureLayoutError::Manifest { path, message }) => {
            println!("{}: {message}", path.display());
            assert_eq!(path, p);
            assert!(message.contains(&format!("field `{field}`")), "{message}");
        }
        other => panic!("want a manifest error naming `{field}`, got {other:?}\n{text}"),
    }
    assert_eq!(snapshot(dir.path()), before);
}

#[test]
fn manifest_fps_zero_negative_or_huge() {
    for v in ["0.0", "-25.0", "1e9", "nan"] {
        manifest_case(|t| t.replace("fps = 25.0", &format!("fps = {v}")), "fps");
    }
}

#[test]
fn manifest_image_sides_zero_or_huge() {
    manifest_case(
        |t| t.replace("image_width = 32", "image_width = 0"),
        "image_width",
    );
    manifest_case(
        |t| t.replace("image_height = 24", "image_height = 4000000000"),
        "image_height",
    );
}

#[test]
fn manifest_camera_listed_twice_or_in_both_lists() {
    manifest_case(
        |t| t.replace("train_cameras = [0, 1]", "train_cameras = [0, 1, 1]"),
        "train_cameras",
    );
    manifest_case(
        |t| t.replace("test_cameras = [2]", "test_cameras = [1]"),
        "test_cameras",
    );
    manifest_case(
        |t| t.replace("test_cameras = [2]", "test_cameras = [99999999]"),
        "test_cameras",
    );
    manifest_case(
        |t| t.replace("train_cameras = [0, 1]", "train_cameras = []"),
        "train_cameras",
    );
}

#[test]
fn manifest_motions_outside_the_frames() {
    manifest_case(
        |t| t.replacen("frame_count = 3", "frame_count = 0", 1),
        "motions[0].frame_count",
    );
    manifest_case(
        |t| t.replacen("first_frame = 3", "first_frame = 9223372036854775807", 1),
        "motions[1].first_frame",
    );
    manifest_case(
        |t| t.replace("frames = 6", "frames = 5"),
        "motions[1].first_frame",
    );
    manifest_case(
        |t| t.replacen("split = \"test\"", "split = \"holdout\"", 1),
        "motions[1].split",
    );
    manifest_case(
        |t| t[..t.find("[[motions]]").unwrap()].to_string() + "motions = []\n",
        "motions",
    );
}

#[test]
fn manifest_empty_path() {
    manifest_case(
        |t| {
            t.replace(
                "character = \"character/actor.character\"",
                "character = \"\"",
            )
        },
        "character",
    );
}

#[test]
fn regression_manifest_that_is_a_device() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("capture.toml");
    symlink("/dev/zero", &p);
    let guard = PathGuard::new(dir.path()).unwrap();
    let t = Instant::now();
    match read_manifest(&p, &guard) {
        Err(CaptureLayoutError::Input(e)) => {
            assert_eq!((e.kind, e.field.as_str()), (ErrorKind::Io, "file"), "{e}");
            assert!(e.file.ends_with("capture.toml"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(t.elapsed() < Duration::from_secs(1));
}

/// Discovery checked `capture.toml` with `is_file`: a device there was taken for "no
/// manifest" and the folder silently discovered DynaCap-style instead.
#[test]
fn regression_capture_toml_that_is_a_device_is_not_skipped() {
    let dir = tempfile::tempdir().unwrap();
    symlink("/dev/zero", &dir.path().join("capture.toml"));
    let guard = PathGuard::new(dir.path()).unwrap();
    match ddc_formats::capture::Layout::discover(dir.path(), &guard) {
        Err(CaptureLayoutError::Input(e)) => {
            assert_eq!(e.kind, ErrorKind::Io, "{e}");
            assert!(e.file.ends_with("capture.toml"), "{e}");
        }
        other => panic!("{other:?}"),
    }
}
