//! Malformed inputs: each case checks the error kind, the line (or byte) and the field; then
//! every reader is fed every prefix and byte-corrupted variants of a valid file and must
//! return (Ok or Err) without panicking.

use ddc_core::{ErrorKind, InputError, Location};
use ddc_formats::obj::read_obj;
use ddc_formats::ply::{read_ply, write_ply, PlyEncoding};
use ddc_formats::skeletool::*;
use std::path::{Path, PathBuf};

const SKEL: &str = "Skeletool Skeleton Definition V1.0
joints: 3
root_tx prismatic none 0 0 0 1 0 0 1
spine_rx revolute root_tx 0 500 0 1 0 0 1
head_ry revolute spine_rx 0 300 0 0 1 0 1
markers: 1
m spine_rx point 1 2 3 10 1 0 0
scaling joints: 1
s 1
spine_rx
dofs: 2
tx 1
nolimits
root_tx 1000
ry 2
limits -1 1
spine_rx 0.5
head_ry 0.5
textureEntries: 0
";

const MOTION: &str = "Skeletool Motion File V1.0\n0 0.1 0.2\n1 0.3 0.4\n2 0.5 0.6\n";

const SKIN: &str = "Skeletool character skinning file V1.0\nbones:\nspine head\nvertex weights:\n\
0 0 1\n1 0 0.5 1 0.5\n2 1 1\n";

const OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n";

const CALIB: &str = "Skeletool Camera Calibration File V1.0
name 0
  sensor 10 10
  size 640 480
  animated 0
  intrinsic 500 0 320 0 0 500 240 0 0 0 1 0 0 0 0 1
  extrinsic 1 0 0 0 0 1 0 0 0 0 1 3000 0 0 0 1
  radial 0
";

const CHARACTER: &str = "skeletool character file v1.0\nskeleton\n  a.skeleton\nmesh\n  a.obj\nskin\n  a.skin\npose\n  a.motion\n";

const PLY: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

/// `text` with 1-based line `n` replaced by `new`.
fn with_line(text: &str, n: usize, new: &str) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    lines[n - 1] = new;
    lines.join("\n") + "\n"
}

fn first_lines(text: &str, n: usize) -> String {
    text.lines().take(n).collect::<Vec<_>>().join("\n") + "\n"
}

fn put(dir: &Path, name: &str, data: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, data).unwrap();
    p
}

#[track_caller]
fn expect<T: std::fmt::Debug>(
    r: Result<T, InputError>,
    kind: ErrorKind,
    at: Location,
    field: &str,
) -> InputError {
    let e = r.expect_err("expected an error");
    assert_eq!(
        (e.kind, &e.location, e.field.as_str()),
        (kind, &at, field),
        "got: {e}"
    );
    e
}

fn skel(dir: &Path, text: &str) -> Result<ddc_core::Skeleton, InputError> {
    read_skeleton(&put(dir, "t.skeleton", text.as_bytes()))
}

#[test]
fn skeleton_errors() {
    let d = tempfile::tempdir().unwrap();
    let d = d.path();
    let l = Location::Line;
    skel(d, SKEL).unwrap();
    expect(
        skel(d, &first_lines(SKEL, 4)),
        ErrorKind::Truncated,
        l(5),
        "joints",
    );
    expect(
        skel(d, &with_line(SKEL, 2, "joints: 4")),
        ErrorKind::CountMismatch,
        l(6),
        "joints",
    );
    let nine = "spine_rx revolute root_tx 0 500 0 1 0 0";
    expect(
        skel(d, &with_line(SKEL, 4, nine)),
        ErrorKind::CountMismatch,
        l(4),
        "joint",
    );
    let nan = "spine_rx revolute root_tx 0 NaN 0 1 0 0 1";
    expect(
        skel(d, &with_line(SKEL, 4, nan)),
        ErrorKind::NonFinite,
        l(4),
        "joint.offset",
    );
    let unknown = "head_ry revolute neck 0 300 0 0 1 0 1";
    expect(
        skel(d, &with_line(SKEL, 5, unknown)),
        ErrorKind::UnknownName,
        l(5),
        "joint.parent",
    );
    let later = "spine_rx revolute head_ry 0 500 0 1 0 0 1";
    expect(
        skel(d, &with_line(SKEL, 4, later)),
        ErrorKind::UnknownName,
        l(4),
        "joint.parent",
    );
    let zero = "head_ry revolute spine_rx 0 300 0 0 0 0 1";
    expect(
        skel(d, &with_line(SKEL, 5, zero)),
        ErrorKind::InvalidValue,
        l(5),
        "joint.axis",
    );
    let kind = "head_ry ball spine_rx 0 300 0 0 1 0 1";
    expect(
        skel(d, &with_line(SKEL, 5, kind)),
        ErrorKind::Syntax,
        l(5),
        "joint.type",
    );
    expect(
        skel(d, &with_line(SKEL, 7, "m neck point 1 2 3")),
        ErrorKind::UnknownName,
        l(7),
        "marker.joint",
    );
    expect(
        skel(d, &with_line(SKEL, 17, "spline_rx 0.5")),
        ErrorKind::UnknownName,
        l(17),
        "dof.joint",
    );
    expect(
        skel(d, &with_line(SKEL, 17, "spine_rx inf")),
        ErrorKind::NonFinite,
        l(17),
        "dof.weight",
    );
    // DOF joint counts: too many declared runs into the next section or DOF header.
    expect(
        skel(d, &with_line(SKEL, 15, "ry 3")),
        ErrorKind::CountMismatch,
        l(19),
        "dof.count",
    );
    expect(
        skel(d, &with_line(SKEL, 12, "tx 2")),
        ErrorKind::CountMismatch,
        l(15),
        "dof.count",
    );
    expect(
        skel(d, &with_line(SKEL, 12, "tx 0")),
        ErrorKind::CountMismatch,
        l(14),
        "dof.count",
    );
    expect(
        skel(d, &with_line(SKEL, 11, "dofs: 1")),
        ErrorKind::CountMismatch,
        l(15),
        "dofs",
    );
    expect(
        skel(d, &with_line(SKEL, 16, "limits -1")),
        ErrorKind::CountMismatch,
        l(16),
        "dof.limits",
    );
    let header = "Skeletool Skeleton Definition V2.0";
    expect(
        skel(d, &with_line(SKEL, 1, header)),
        ErrorKind::BadHeader,
        l(1),
        "header",
    );
    expect(
        skel(d, &with_line(SKEL, 8, "scaling joint: 1")),
        ErrorKind::BadHeader,
        l(8),
        "scaling joints",
    );
    expect(
        skel(d, &with_line(SKEL, 10, "spine_ry")),
        ErrorKind::UnknownName,
        l(10),
        "scaling joint.joint",
    );
    expect(skel(d, ""), ErrorKind::Truncated, l(1), "header");
}

#[test]
fn motion_errors() {
    let d = tempfile::tempdir().unwrap();
    let m = |t: &str| read_motion(&put(d.path(), "t.motion", t.as_bytes()));
    let l = Location::Line;
    m(MOTION).unwrap();
    expect(
        m(&with_line(MOTION, 4, "1 0.5 0.6")),
        ErrorKind::InvalidValue,
        l(4),
        "frameIdx",
    );
    expect(
        m(&with_line(MOTION, 3, "1 0.3")),
        ErrorKind::CountMismatch,
        l(3),
        "frame",
    );
    expect(
        m(&with_line(MOTION, 3, "1 0.3 abc")),
        ErrorKind::Syntax,
        l(3),
        "dof value",
    );
    expect(
        m(&with_line(MOTION, 3, "1.5 0.3 0.4")),
        ErrorKind::Syntax,
        l(3),
        "frameIdx",
    );
    expect(
        m(&with_line(MOTION, 1, "Skeletool Motion")),
        ErrorKind::BadHeader,
        l(1),
        "header",
    );
    let w = |t: &str| read_motion_windows(&put(d.path(), "w.motion", t.as_bytes()));
    w(MOTION).unwrap();
    expect(
        w(&format!("{MOTION}3 0.7 0.8\n")),
        ErrorKind::Truncated,
        l(6),
        "window",
    );
    expect(
        w(&with_line(MOTION, 3, "-1 0.3 0.4")),
        ErrorKind::InvalidValue,
        l(3),
        "frameIdx",
    );
}

#[test]
fn skin_errors() {
    let d = tempfile::tempdir().unwrap();
    let s = |t: &str| read_skin(&put(d.path(), "t.skin", t.as_bytes()));
    let l = Location::Line;
    s(SKIN).unwrap();
    expect(
        s(&with_line(SKIN, 7, "2 2 1")),
        ErrorKind::IndexOutOfRange,
        l(7),
        "bone",
    );
    expect(
        s(&with_line(SKIN, 6, "1 0 0.5 1")),
        ErrorKind::CountMismatch,
        l(6),
        "vertex weights",
    );
    expect(
        s(&with_line(SKIN, 7, "3 1 1")),
        ErrorKind::InvalidValue,
        l(7),
        "vertex id",
    );
    let seven = "2 0 .1 0 .1 0 .1 0 .1 0 .1 0 .1 1 .4";
    expect(
        s(&with_line(SKIN, 7, seven)),
        ErrorKind::CountMismatch,
        l(7),
        "vertex weights",
    );
    expect(
        s(&with_line(SKIN, 4, "weights:")),
        ErrorKind::BadHeader,
        l(4),
        "vertex weights:",
    );
    expect(
        s(&first_lines(SKIN, 3)),
        ErrorKind::Truncated,
        l(4),
        "vertex weights:",
    );
}

#[test]
fn obj_errors() {
    let d = tempfile::tempdir().unwrap();
    let o = |t: &str| read_obj(&put(d.path(), "t.obj", t.as_bytes()));
    let l = Location::Line;
    o(OBJ).unwrap();
    expect(
        o(&with_line(OBJ, 6, "f 1 2 4")),
        ErrorKind::IndexOutOfRange,
        l(6),
        "f",
    );
    expect(
        o(&with_line(OBJ, 6, "f 0 1 2")),
        ErrorKind::IndexOutOfRange,
        l(6),
        "f",
    );
    expect(
        o(&with_line(OBJ, 6, "f -4 1 2")),
        ErrorKind::IndexOutOfRange,
        l(6),
        "f",
    );
    expect(
        o(&with_line(OBJ, 6, "f 1/2 2/1 3/1")),
        ErrorKind::IndexOutOfRange,
        l(6),
        "f",
    );
    expect(
        o(&with_line(OBJ, 6, "f 1 2")),
        ErrorKind::CountMismatch,
        l(6),
        "f",
    );
    expect(
        o(&with_line(OBJ, 6, "f 1/1 2 3/1")),
        ErrorKind::Syntax,
        l(6),
        "f",
    );
    expect(
        o(&with_line(OBJ, 2, "v 1 inf 0")),
        ErrorKind::NonFinite,
        l(2),
        "v",
    );
    expect(
        o(&with_line(OBJ, 2, "v 1 0")),
        ErrorKind::CountMismatch,
        l(2),
        "v",
    );
    expect(
        o(&with_line(OBJ, 2, "v 1 0 0 1 1 1")),
        ErrorKind::CountMismatch,
        l(2),
        "v",
    );
    let e = expect(
        o(&format!("mtllib ./none.mtl\n{OBJ}")),
        ErrorKind::MissingFile,
        l(1),
        "mtllib",
    );
    assert!(e.message.contains("none.mtl"), "{e}");
}

#[test]
fn calibration_errors() {
    let d = tempfile::tempdir().unwrap();
    let c = |t: &str| read_calibration(&put(d.path(), "t.calibration", t.as_bytes()));
    let l = Location::Line;
    c(CALIB).unwrap();
    let short = "  intrinsic 500 0 320 0 0 500 240 0 0 0 1 0 0 0 0";
    expect(
        c(&with_line(CALIB, 6, short)),
        ErrorKind::CountMismatch,
        l(6),
        "intrinsic",
    );
    expect(
        c(&with_line(CALIB, 7, "  radial 0")),
        ErrorKind::Truncated,
        l(2),
        "extrinsic",
    );
    let scaled = "  extrinsic 2 0 0 0 0 1 0 0 0 0 1 3000 0 0 0 1";
    expect(
        c(&with_line(CALIB, 7, scaled)),
        ErrorKind::InvalidValue,
        l(7),
        "extrinsic",
    );
    let row = "  extrinsic 1 0 0 0 0 1 0 0 0 0 1 3000 0 0 1 1";
    expect(
        c(&with_line(CALIB, 7, row)),
        ErrorKind::InvalidValue,
        l(7),
        "extrinsic",
    );
    expect(
        c(&with_line(CALIB, 5, "  animated 1")),
        ErrorKind::Unsupported,
        l(5),
        "animated",
    );
    expect(
        c(&with_line(CALIB, 4, "  size 0 480")),
        ErrorKind::InvalidValue,
        l(4),
        "size",
    );
    expect(
        c(&with_line(CALIB, 2, "sensor 1 1")),
        ErrorKind::BadHeader,
        l(2),
        "name",
    );
}

#[test]
fn segmentation_errors() {
    let d = tempfile::tempdir().unwrap();
    let s = |t: &str| read_segmentation(&put(d.path(), "segmentation.txt", t.as_bytes()));
    expect(
        s("0\n21\n"),
        ErrorKind::InvalidValue,
        Location::Line(2),
        "label",
    );
    expect(
        s("0\n\n-1\n"),
        ErrorKind::InvalidValue,
        Location::Line(3),
        "label",
    );
    expect(s("0\nx\n"), ErrorKind::Syntax, Location::Line(2), "label");
}

#[test]
fn ply_errors() {
    let d = tempfile::tempdir().unwrap();
    let p = |t: &[u8]| read_ply(&put(d.path(), "t.ply", t));
    let l = Location::Line;
    p(PLY.as_bytes()).unwrap();
    expect(
        p(with_line(PLY, 13, "3 0 1 3").as_bytes()),
        ErrorKind::IndexOutOfRange,
        l(13),
        "face.vertex_indices",
    );
    expect(
        p(with_line(PLY, 11, "1 0").as_bytes()),
        ErrorKind::CountMismatch,
        l(11),
        "vertex.z",
    );
    expect(
        p(with_line(PLY, 11, "1 0 0 7").as_bytes()),
        ErrorKind::CountMismatch,
        l(11),
        "vertex",
    );
    expect(
        p(with_line(PLY, 1, "plx").as_bytes()),
        ErrorKind::BadHeader,
        l(1),
        "header",
    );
    expect(
        p(with_line(PLY, 2, "format foo 1.0").as_bytes()),
        ErrorKind::BadHeader,
        l(2),
        "format",
    );
    expect(
        p(with_line(PLY, 4, "property float128 x").as_bytes()),
        ErrorKind::Syntax,
        l(4),
        "property",
    );
    expect(
        p(first_lines(PLY, 12).as_bytes()),
        ErrorKind::Truncated,
        l(13),
        "face",
    );
    expect(
        p(first_lines(PLY, 8).as_bytes()),
        ErrorKind::Truncated,
        l(9),
        "header",
    );
    // Binary: cut inside the second vertex; the error names the byte where the value starts.
    let mesh = read_ply(&put(d.path(), "ok.ply", PLY.as_bytes())).unwrap();
    let bin = d.path().join("b.ply");
    write_ply(&bin, &mesh, PlyEncoding::BinaryLittleEndian).unwrap();
    let data = std::fs::read(&bin).unwrap();
    let body = data.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    expect(
        p(&data[..body + 12 + 6]),
        ErrorKind::Truncated,
        Location::Byte(body + 16),
        "vertex.y",
    );
}

#[test]
fn character_errors() {
    let d = tempfile::tempdir().unwrap();
    let d = d.path();
    write_valid_character(d);
    read_character(&d.join("a.character")).unwrap();
    let ch = |t: &str| read_character(&put(d, "t.character", t.as_bytes()));
    let l = Location::Line;
    let e = expect(
        ch(&with_line(CHARACTER, 5, "  missing.obj")),
        ErrorKind::MissingFile,
        l(5),
        "mesh",
    );
    assert_eq!(e.file, d.join("t.character"));
    expect(
        ch(&first_lines(CHARACTER, 5)),
        ErrorKind::Truncated,
        l(6),
        "skin",
    );
    expect(
        ch(&with_line(CHARACTER, 1, "character file")),
        ErrorKind::BadHeader,
        l(1),
        "header",
    );
    expect(
        ch(&format!("{CHARACTER}mesh\n  a.obj\n")),
        ErrorKind::InvalidValue,
        l(10),
        "mesh",
    );
    // Unknown bone: reported in the .skin, at the line of the bone names.
    put(d, "a.skin", with_line(SKIN, 3, "spine neck").as_bytes());
    let e = expect(
        read_character(&d.join("a.character")),
        ErrorKind::UnknownName,
        l(3),
        "bones",
    );
    assert_eq!(e.file, d.join("a.skin"));
    put(d, "a.skin", SKIN.as_bytes());
    // Counts that disagree across files.
    put(d, "segmentation.txt", b"0\n1\n");
    let e = expect(
        read_character(&d.join("a.character")),
        ErrorKind::CountMismatch,
        Location::File,
        "label",
    );
    assert_eq!(e.file, d.join("segmentation.txt"));
    std::fs::remove_file(d.join("segmentation.txt")).unwrap();
    put(d, "a.motion", b"Skeletool Motion File V1.0\n0 1 2 3\n");
    expect(
        read_character(&d.join("a.character")),
        ErrorKind::CountMismatch,
        Location::File,
        "frame",
    );
    put(d, "a.motion", b"Skeletool Motion File V1.0\n");
    expect(
        read_character(&d.join("a.character")),
        ErrorKind::Truncated,
        Location::File,
        "frame",
    );
}

fn write_valid_character(d: &Path) {
    put(d, "a.skeleton", SKEL.as_bytes());
    put(d, "a.obj", OBJ.as_bytes());
    put(d, "a.skin", SKIN.as_bytes());
    put(d, "a.motion", b"Skeletool Motion File V1.0\n0 0.1 0.2\n");
    put(d, "segmentation.txt", b"0\n1\n2\n");
    put(d, "a.character", CHARACTER.as_bytes());
}

/// Writes `data` to a fresh file (rewriting one file would make some file systems flush on
/// every truncation), calls `read` on it and reports a panic with the input's description.
fn no_panic(what: &str, dir: &Path, k: &mut usize, data: &[u8], read: &dyn Fn(&Path) -> bool) {
    *k += 1;
    let path = dir.join(format!("v{k}"));
    std::fs::write(&path, data).unwrap();
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read(&path)));
    assert!(
        r.is_ok(),
        "{what} panicked on {:?}",
        String::from_utf8_lossy(data)
    );
    std::fs::remove_file(&path).unwrap();
}

/// All prefixes, plus each byte replaced by each of `subst`.
fn variants(data: &[u8], subst: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = (0..data.len())
        .map(|n| (format!("prefix {n}"), data[..n].to_vec()))
        .collect();
    for i in 0..data.len() {
        for &b in subst {
            let mut c = data.to_vec();
            c[i] = b;
            v.push((format!("byte {i} = {b}"), c));
        }
    }
    v
}

fn character_text(files: &[&str; 4]) -> String {
    let [sk, mesh, skin, pose] = files;
    format!(
        "skeletool character file v1.0\nskeleton\n{sk}\nmesh\n{mesh}\nskin\n{skin}\npose\n{pose}\n"
    )
}

#[test]
fn readers_never_panic_on_prefixes_or_corruption() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mesh = read_ply(&put(d, "ok.ply", PLY.as_bytes())).unwrap();
    write_ply(&d.join("bin.ply"), &mesh, PlyEncoding::BinaryLittleEndian).unwrap();
    let bin = std::fs::read(d.join("bin.ply")).unwrap();
    type Reader = Box<dyn Fn(&Path) -> bool>;
    let cases: Vec<(&str, Vec<u8>, Reader)> = vec![
        (
            "skeleton",
            SKEL.into(),
            Box::new(|p| read_skeleton(p).is_ok()),
        ),
        (
            "motion",
            MOTION.into(),
            Box::new(|p| read_motion(p).is_ok()),
        ),
        (
            "motion windows",
            MOTION.into(),
            Box::new(|p| read_motion_windows(p).is_ok()),
        ),
        ("skin", SKIN.into(), Box::new(|p| read_skin(p).is_ok())),
        (
            "calibration",
            CALIB.into(),
            Box::new(|p| read_calibration(p).is_ok()),
        ),
        (
            "segmentation",
            b"0\n20\n3\n".to_vec(),
            Box::new(|p| read_segmentation(p).is_ok()),
        ),
        ("obj", OBJ.into(), Box::new(|p| read_obj(p).is_ok())),
        ("ply ascii", PLY.into(), Box::new(|p| read_ply(p).is_ok())),
        ("ply binary", bin, Box::new(|p| read_ply(p).is_ok())),
    ];
    let mut k = 0;
    for (name, data, read) in &cases {
        assert!(read(&put(d, "valid", data)), "{name}: the valid file reads");
        for (what, v) in variants(data, b"\n 9-x/\xff\0") {
            no_panic(&format!("{name} ({what})"), d, &mut k, &v, read.as_ref());
        }
    }
    // The .character, then each file it references with the others intact.
    write_valid_character(d);
    let read: Reader = Box::new(|p| read_character(p).is_ok());
    assert!(read(&d.join("a.character")));
    for (what, v) in variants(CHARACTER.as_bytes(), b"\n9x") {
        no_panic(&format!("character ({what})"), d, &mut k, &v, read.as_ref());
    }
    let files = ["a.skeleton", "a.obj", "a.skin", "a.motion"];
    for slot in 0..4 {
        let original = std::fs::read(d.join(files[slot])).unwrap();
        for (what, v) in variants(&original, b"\n9x") {
            k += 1;
            let part = format!("p{k}");
            put(d, &part, &v);
            let mut names = files;
            names[slot] = &part;
            let what = format!("character with {} {what}", files[slot]);
            no_panic(
                &what,
                d,
                &mut k,
                character_text(&names).as_bytes(),
                read.as_ref(),
            );
            std::fs::remove_file(d.join(part)).unwrap();
        }
    }
    // segmentation.txt has a fixed name: one folder per variant.
    for (what, v) in variants(b"0\n1\n2\n", b"\n9x") {
        k += 1;
        let sub = d.join(format!("s{k}"));
        std::fs::create_dir(&sub).unwrap();
        put(&sub, "segmentation.txt", &v);
        let up = files.map(|f| format!("../{f}"));
        let text = character_text(&[&up[0], &up[1], &up[2], &up[3]]);
        let ch = put(&sub, "a.character", text.as_bytes());
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read(&ch)));
        assert!(r.is_ok(), "character with segmentation {what} panicked");
        std::fs::remove_dir_all(&sub).unwrap();
    }
}
