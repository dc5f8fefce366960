//! Mutation fuzzing of every reader (see `support/fuzz.rs` for the mutator and the checks):
//! Skeletool `.skeleton`, `.motion` (plain and windows), `.skin`, `.calibration`,
//! `segmentation.txt` and `.character` (with each file it names), OBJ (with its `.mtl`),
//! PLY (ASCII and binary), BVH, glTF/GLB, and `capture.toml`.
//!
//! Each test runs a short pass of 20 000 executions (what CI runs: 1–10 s per reader, about
//! 30 s of CPU for all of them); the long figures come from one reader at a time on one
//! thread:
//!
//! ```text
//! DDC_FUZZ_EXECS=1000000 cargo test --release -p ddc-formats --test fuzz -- \
//!     --test-threads=1 --nocapture fuzz_obj
//! ```
//!
//! Besides "no panic, no allocation over the cap, no hang", every refusal must be a typed
//! error naming a file inside the scratch folder, a field, and a message.

mod support;

use ddc_core::{InputError, Mesh};
use ddc_formats::bvh::read_bvh;
use ddc_formats::capture::{read_manifest, CaptureLayoutError, PathGuard};
use ddc_formats::gltf_import::import;
use ddc_formats::obj::{read_obj, write_obj};
use ddc_formats::ply::{read_ply, write_ply, PlyEncoding};
use ddc_formats::skeletool::*;
use std::path::{Path, PathBuf};
use support::fuzz;

/// Executions per reader of the short pass.
const SHORT: usize = 20_000;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// `Ok(false)` when `e` is a typed refusal naming a file under `dir`, a field and a message.
fn refusal(e: &InputError, dir: &Path) -> Result<bool, String> {
    if !e.file.starts_with(dir) {
        return Err(format!("the error names {}: {e}", e.file.display()));
    }
    if e.field.is_empty() || e.message.is_empty() {
        return Err(format!("the error names no field or has no message: {e}"));
    }
    Ok(false)
}

fn outcome<T>(r: Result<T, InputError>, dir: &Path) -> Result<bool, String> {
    match r {
        Ok(_) => Ok(true),
        Err(e) => refusal(&e, dir),
    }
}

const SKEL: &str = "Skeletool Skeleton Definition V1.0
joints: 3
root_tx prismatic none 0 0 0 1 0 0 1
spine_rx revolute root_tx 0 500 0 1 0 0 1
head_ry revolute spine_rx 0 300 0 0 1 0 1
markers: 2
m spine_rx point 1 2 3 10 1 0 0
o head_ry oriented 1 2 3 1 0 0 0 5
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
textureEntries: 1
0 0.5 0.5 0.5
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
name 1
  size 64 48
  intrinsic 50 0 32 0 0 50 24 0 0 0 1 0 0 0 0 1
  extrinsic 0 0 1 0 0 1 0 0 -1 0 0 2000 0 0 0 1
";

const PLY: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n\
property uchar green\nproperty uchar blue\nproperty float u\nproperty float v\n\
element face 1\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n\
end_header\n0 0 0 0 0 1 255 0 0 0 0\n1 0 0 0 0 1 0 255 0 1 0\n0 1 0 0 0 1 0 0 255 0 1\n\
3 0 1 2 6 0 0 1 0 0 1\n";

const BVH: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 1 2 3\n  CHANNELS 6 Xposition Yposition \
Zposition Zrotation Xrotation Yrotation\n  JOINT Chest\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 \
Xrotation Yrotation Zrotation\n    JOINT Arm\n    {\n      OFFSET 5 2 -1\n      CHANNELS 3 \
Yrotation Zrotation Xrotation\n      End Site\n      {\n        OFFSET 0 -20 4\n      }\n    }\n  \
}\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n0 0 0 0 0 0 0 0 0 0 0 0\n10 -5 3 30 -45 60 15 25 -70 \
80 -35 120\n";

/// The first `frames` frames of a BVH text (its `Frames:` line rewritten).
fn bvh_prefix(text: &str, frames: usize) -> String {
    let mut out = String::new();
    let mut lines = text.lines();
    for l in lines.by_ref() {
        if l.trim_start().starts_with("Frames:") {
            out.push_str(&format!("Frames: {frames}\n"));
            break;
        }
        out.push_str(l);
        out.push('\n');
    }
    for l in lines.take(frames + 1) {
        out.push_str(l);
        out.push('\n');
    }
    out
}

/// The rigged figure (a skinned glTF) the Skeletool corpora are made from by the writers.
fn figure() -> ddc_formats::gltf_import::GltfCharacter {
    import(data("rigged_figure/RiggedFigure.glb")).unwrap()
}

fn cmu() -> ddc_formats::bvh::BvhClip {
    read_bvh(data("cmu_mocap_bvh/cmu_12_01_walk.bvh"), 0.01).unwrap()
}

/// Bytes the writer `write` leaves in a file.
fn written(write: impl FnOnce(&Path)) -> Vec<u8> {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("f");
    write(&p);
    std::fs::read(p).unwrap()
}

/// A target reading `bytes` from `dir/name` with `read`.
fn file_target<'a, T>(
    dir: &'a Path,
    name: &str,
    read: impl Fn(&Path) -> Result<T, InputError> + 'a,
) -> impl Fn(&[u8]) -> Result<bool, String> + 'a {
    let p = dir.join(name);
    move |bytes| {
        std::fs::write(&p, bytes).map_err(|e| e.to_string())?;
        outcome(read(&p), dir)
    }
}

#[test]
fn fuzz_skeleton() {
    let fig = figure();
    let corpus = vec![
        SKEL.as_bytes().to_vec(),
        written(|p| write_skeleton(p, &fig.skeleton).unwrap()),
        written(|p| write_skeleton(p, &cmu().skeleton).unwrap()),
    ];
    let d = fuzz::scratch("skeleton");
    let t = file_target(d.path(), "t.skeleton", read_skeleton);
    fuzz::check("skeleton", &corpus, true, SHORT, &t);
}

#[test]
fn fuzz_motion() {
    let clip = cmu();
    let short = ddc_core::Motion {
        frames: clip.motion.frames[..8].to_vec(),
        frame_ids: clip.motion.frame_ids[..8].to_vec(),
        ..clip.motion.clone()
    };
    let windows = MotionWindows {
        fps: 25.0,
        row_ids: vec![[0, 1, 2], [1, 2, 3]],
        windows: vec![
            [vec![0.1, 0.2], vec![0.3, 0.4], vec![0.5, 0.6]],
            [vec![0.3, 0.4], vec![0.5, 0.6], vec![0.7, 0.8]],
        ],
    };
    let corpus = vec![
        MOTION.as_bytes().to_vec(),
        written(|p| write_motion(p, &short).unwrap()),
        written(|p| write_motion_windows(p, &windows).unwrap()),
    ];
    let d = fuzz::scratch("motion");
    let p = d.path().join("t.motion");
    let dir = d.path();
    // Both readers see every input; the windows reader refuses most plain motions.
    let t = |bytes: &[u8]| {
        std::fs::write(&p, bytes).map_err(|e| e.to_string())?;
        let windows = outcome(read_motion_windows(&p), dir)?;
        Ok(outcome(read_motion(&p), dir)? || windows)
    };
    fuzz::check("motion", &corpus, true, SHORT, &t);
}

#[test]
fn fuzz_skin() {
    let fig = figure();
    let corpus = vec![
        SKIN.as_bytes().to_vec(),
        written(|p| write_skin(p, &fig.skin).unwrap()),
    ];
    let d = fuzz::scratch("skin");
    let t = file_target(d.path(), "t.skin", read_skin);
    fuzz::check("skin", &corpus, true, SHORT, &t);
}

#[test]
fn fuzz_calibration() {
    let cams = {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("c.calibration");
        std::fs::write(&p, CALIB).unwrap();
        read_calibration(&p).unwrap()
    };
    let corpus = vec![
        CALIB.as_bytes().to_vec(),
        written(|p| write_calibration(p, &cams).unwrap()),
    ];
    let d = fuzz::scratch("calibration");
    let t = file_target(d.path(), "t.calibration", read_calibration);
    fuzz::check("calibration", &corpus, true, SHORT, &t);
}

#[test]
fn fuzz_segmentation() {
    let labels: Vec<u8> = (0..200).map(|i| (i * 7 % 21) as u8).collect();
    let corpus = vec![
        b"0\n20\n3\n".to_vec(),
        written(|p| write_segmentation(p, &labels).unwrap()),
    ];
    let d = fuzz::scratch("segmentation");
    let t = file_target(d.path(), "segmentation.txt", read_segmentation);
    fuzz::check("segmentation", &corpus, true, SHORT, &t);
}

/// The files of the character corpus: `(slot, keyword, valid name, content)`.
const PARTS: [(&str, &str); 4] = [
    ("skeleton", "a.skeleton"),
    ("mesh", "a.obj"),
    ("skin", "a.skin"),
    ("pose", "a.motion"),
];

fn character_text(names: [&str; 4]) -> String {
    let mut s = String::from("skeletool character file v1.0\n");
    for ((key, _), name) in PARTS.iter().zip(names) {
        s.push_str(&format!("{key}\n  {name}\n"));
    }
    s
}

#[test]
fn fuzz_character() {
    let d = fuzz::scratch("character");
    let dir = d.path();
    let parts = [
        SKEL.as_bytes(),
        OBJ.as_bytes(),
        SKIN.as_bytes(),
        b"Skeletool Motion File V1.0\n0 0.1 0.2\n",
    ];
    for ((_, name), bytes) in PARTS.iter().zip(parts) {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    std::fs::write(dir.join("segmentation.txt"), b"0\n1\n2\n").unwrap();
    std::fs::create_dir(dir.join("seg")).unwrap();
    let valid = PARTS.map(|(_, n)| n);
    // Entry = one tag byte (which file the rest replaces) + that file's content.
    let tagged = |tag: u8, b: &[u8]| [&[tag][..], b].concat();
    let mut corpus = vec![tagged(0, character_text(valid).as_bytes())];
    for (k, b) in parts.iter().enumerate() {
        corpus.push(tagged(k as u8 + 1, b));
    }
    corpus.push(tagged(5, b"0\n1\n2\n"));
    let t = |bytes: &[u8]| {
        let (tag, body) = match bytes.split_first() {
            Some((t, b)) => (t % 6, b),
            None => (0, &[][..]),
        };
        let w = |name: &str, b: &[u8]| std::fs::write(dir.join(name), b).map_err(|e| e.to_string());
        let ch = match tag {
            0 => {
                w("m.character", body)?;
                dir.join("m.character")
            }
            1..=4 => {
                let slot = tag as usize - 1;
                let ext = PARTS[slot].1.rsplit('.').next().unwrap_or("x");
                let name = format!("m.{ext}");
                w(&name, body)?;
                let mut names = valid;
                names[slot] = &name;
                w("c.character", character_text(names).as_bytes())?;
                dir.join("c.character")
            }
            _ => {
                w("seg/segmentation.txt", body)?;
                let up = valid.map(|n| format!("../{n}"));
                let text = character_text([&up[0], &up[1], &up[2], &up[3]]);
                w("seg/s.character", text.as_bytes())?;
                dir.join("seg/s.character")
            }
        };
        outcome(read_character(&ch), dir)
    };
    fuzz::check("character", &corpus, true, SHORT, &t);
}

#[test]
fn fuzz_obj() {
    let fig = figure();
    let d = fuzz::scratch("obj");
    let dir = d.path();
    let mut textured = fig.mesh.clone();
    textured.texture_path = Some(dir.join("tex.png"));
    write_obj(&dir.join("t.obj"), &textured).unwrap();
    let with_mtl = std::fs::read(dir.join("t.obj")).unwrap();
    let mtl = std::fs::read(dir.join("t.obj.mtl")).unwrap();
    let coloured = Mesh {
        positions: OBJ_POS.to_vec(),
        faces: vec![[0, 1, 2]],
        colors: vec![ddc_core::glam::Vec3::X; 3],
        ..Mesh::default()
    };
    // Entry = tag byte (0: the OBJ, 1: its material file) + content.
    let corpus = vec![
        [&[0u8][..], OBJ.as_bytes()].concat(),
        [&[0u8][..], &with_mtl].concat(),
        [&[0u8][..], &written(|p| write_obj(p, &coloured).unwrap())].concat(),
        [&[1u8][..], &mtl].concat(),
    ];
    let t = |bytes: &[u8]| {
        let (tag, body) = match bytes.split_first() {
            Some((t, b)) => (t % 2, b),
            None => (0, &[][..]),
        };
        let p = if tag == 0 {
            dir.join("f.obj")
        } else {
            std::fs::write(dir.join("m.mtl"), body).map_err(|e| e.to_string())?;
            dir.join("g.obj")
        };
        if tag == 0 {
            std::fs::write(&p, body).map_err(|e| e.to_string())?;
        } else {
            std::fs::write(&p, format!("mtllib m.mtl\n{OBJ}")).map_err(|e| e.to_string())?;
        }
        outcome(read_obj(&p), dir)
    };
    fuzz::check("obj", &corpus, true, SHORT, &t);
}

const OBJ_POS: [ddc_core::glam::Vec3; 3] = [
    ddc_core::glam::Vec3::ZERO,
    ddc_core::glam::Vec3::X,
    ddc_core::glam::Vec3::Y,
];

#[test]
fn fuzz_ply() {
    let fig = figure();
    let mut small = fig.mesh.clone();
    small.colors = vec![ddc_core::glam::Vec3::splat(0.5); small.positions.len()];
    let corpus = vec![
        PLY.as_bytes().to_vec(),
        written(|p| write_ply(p, &small, PlyEncoding::Ascii).unwrap()),
        written(|p| write_ply(p, &small, PlyEncoding::BinaryLittleEndian).unwrap()),
        written(|p| write_ply(p, &fig.mesh, PlyEncoding::BinaryLittleEndian).unwrap()),
    ];
    let d = fuzz::scratch("ply");
    let t = file_target(d.path(), "t.ply", read_ply);
    fuzz::check("ply", &corpus, true, SHORT, &t);
}

#[test]
fn fuzz_bvh() {
    let cmu = std::fs::read_to_string(data("cmu_mocap_bvh/cmu_12_01_walk.bvh")).unwrap();
    let corpus = vec![BVH.as_bytes().to_vec(), bvh_prefix(&cmu, 6).into_bytes()];
    let d = fuzz::scratch("bvh");
    let t = file_target(d.path(), "t.bvh", |p| read_bvh(p, 0.01));
    fuzz::check("bvh", &corpus, true, SHORT, &t);
}

#[test]
fn fuzz_gltf() {
    let d = fuzz::scratch("gltf");
    let dir = d.path();
    std::fs::write(dir.join("tex.png"), support::gltf::png_2x2()).unwrap();
    let corpus = vec![
        support::gltf::tiny_glb(),
        support::gltf::tiny_gltf_json("tex.png").into_bytes(),
        std::fs::read(data("rigged_figure/RiggedFigure.glb")).unwrap(),
    ];
    let t = |bytes: &[u8]| {
        let name = if bytes.starts_with(b"glTF") {
            "t.glb"
        } else {
            "t.gltf"
        };
        let p = dir.join(name);
        std::fs::write(&p, bytes).map_err(|e| e.to_string())?;
        outcome(import(&p), dir)
    };
    fuzz::check("gltf", &corpus, true, SHORT, &t);
}

/// ddc's reader of its own morph-target export (`ddc export --format gltf`), on files
/// `write_morph_glb` wrote: a small mesh with uvs and a texture, and one without.
#[test]
fn fuzz_gltf_morph() {
    use ddc_core::glam::Vec3;
    use ddc_formats::gltf_morph::{read_morph_glb, write_morph_glb};
    let d = fuzz::scratch("gltf_morph");
    let tri = Mesh {
        positions: OBJ_POS.to_vec(),
        faces: vec![[0, 1, 2]],
        ..Mesh::default()
    };
    let frames: Vec<Vec<Vec3>> = (0..3)
        .map(|k| {
            tri.positions
                .iter()
                .map(|p| *p + Vec3::X * k as f32)
                .collect()
        })
        .collect();
    let fig = figure().mesh;
    let fig_frames = vec![fig.positions.clone(), fig.positions.clone()];
    let png = support::gltf::png_2x2();
    let corpus = vec![
        written(|p| write_morph_glb(p, &tri, None, &frames, 25.0).unwrap()),
        written(|p| write_morph_glb(p, &fig, Some(&png), &fig_frames, 30.0).unwrap()),
    ];
    let t = file_target(d.path(), "t.glb", read_morph_glb);
    fuzz::check("gltf_morph", &corpus, false, SHORT, &t);
}

#[test]
fn fuzz_capture_manifest() {
    let d = fuzz::scratch("manifest");
    let dir = d.path();
    let m = support::capture_manifest();
    let corpus = vec![m.to_toml_string().unwrap().into_bytes()];
    let guard = PathGuard::new(dir).unwrap();
    let p = dir.join("capture.toml");
    let t = |bytes: &[u8]| {
        std::fs::write(&p, bytes).map_err(|e| e.to_string())?;
        match read_manifest(&p, &guard) {
            Ok(_) => Ok(true),
            Err(CaptureLayoutError::Input(e)) => refusal(&e, dir),
            Err(CaptureLayoutError::Manifest { path, message }) => {
                if path == p && (message.contains("field `") || message.contains("TOML")) {
                    Ok(false)
                } else {
                    Err(format!("{}: {message}", path.display()))
                }
            }
            Err(e) => Err(format!("unexpected error kind: {e}")),
        }
    };
    fuzz::check("capture_manifest", &corpus, true, SHORT, &t);
}
