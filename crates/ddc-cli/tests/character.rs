//! `ddc character build` on the shared rigs: every file it writes is read by `ddc inspect`,
//! the `.character` loads with the graph it names (not a resampled one), the segmentation
//! comes from the bone names, the graph covers the template; bad input — a glTF without a
//! skin, a bad configuration key — is an error naming the missing part and writes nothing.

mod common;
use common::ddc;
use ddc_character::Character;
use std::path::{Path, PathBuf};

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data")
        .join(rel)
}

#[test]
fn built_characters_load_with_their_graph_and_every_file_inspects() {
    let dir = tempfile::tempdir().unwrap();
    for (file, uvs) in [
        ("greenman/greenman.glb", "uvs kept"),
        ("rigged_figure/RiggedFigure.glb", "uvs generated"),
    ] {
        let out = dir.path().join(Path::new(file).file_stem().unwrap());
        let (ok, _, e) = ddc(&[
            "character",
            "build",
            "--from",
            asset(file).to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{file}: {e}");
        println!("{e}");
        assert!(e.contains(uvs), "{file}: {e}");
        let mut names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        let stem = out.file_name().unwrap().to_string_lossy().into_owned();
        for ext in [
            "character",
            "skeleton",
            "skin",
            "obj",
            "obj.mtl",
            "png",
            "motion",
            "graph",
        ] {
            assert!(
                names.contains(&format!("{stem}.{ext}")),
                "{file}: no .{ext} in {names:?}"
            );
        }
        assert!(names.iter().any(|n| n == "segmentation.txt"), "{names:?}");
        for n in &names {
            let (ok, _, e) = ddc(&["inspect", out.join(n).to_str().unwrap()]);
            assert!(ok, "ddc inspect {n}: {e}");
        }
        // The character loads with the graph file's nodes, edges and segmentation.
        let c = Character::load(out.join(format!("{stem}.character"))).unwrap();
        let g = ddc_formats::skeletool::read_graph(&out.join(format!("{stem}.graph"))).unwrap();
        assert_eq!(c.graph.node_vertex, g.node_vertex, "{file}");
        assert_eq!(c.graph.edges, g.edges, "{file}");
        let n = c.vertex_count();
        assert_eq!(
            g.positions.len(),
            (n / 10).clamp(1, 500),
            "{file}: graph size from the vertex count"
        );
        let labels = c.segmentation.as_ref().expect("a segmentation");
        for l in [5u8, 14, 15, 16, 17] {
            assert!(labels.contains(&l), "{file}: no vertex labelled {l}");
        }
        assert!(
            c.mesh.has_uvs() && c.texture.is_some(),
            "{file}: uvs and texture"
        );
        // Coverage: every vertex takes weights from some node, and lies within a bounded
        // geodesic distance of its nearest node (the largest node radius).
        let eg = ddc_character::geodesic::EdgeGraph::from_mesh(&c.mesh).unwrap();
        let sources: Vec<(u32, u32)> = c
            .graph
            .node_vertex
            .iter()
            .enumerate()
            .map(|(k, &v)| (v, k as u32))
            .collect();
        let (dist, _) = eg.nearest_sources(&sources);
        let radius = c.graph.radius.iter().copied().fold(0.0f32, f32::max);
        let (worst, at) =
            dist.iter().enumerate().fold(
                (0.0f32, 0),
                |(w, a), (i, &d)| if d > w { (d, i) } else { (w, a) },
            );
        println!(
            "{file}: farthest vertex {at} at {worst:.3} m from a node; node radius ≤ {radius:.3} m"
        );
        assert!(
            worst.is_finite() && worst <= radius,
            "{file}: vertex {at} at {worst} m"
        );
        for i in 0..n {
            assert!(
                !c.graph.weights.row(i).0.is_empty(),
                "{file}: vertex {i} has no node"
            );
        }
    }
}

#[test]
fn a_gltf_without_a_skin_or_a_bad_config_is_refused_naming_it_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    // One triangle, no skin.
    let bin: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(dir.path().join("tri.bin"), &bin).unwrap();
    let gltf = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
        "nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
        "min":[0,0,0],"max":[1,1,0]}],"bufferViews":[{"buffer":0,"byteLength":36}],
        "buffers":[{"byteLength":36,"uri":"tri.bin"}]}"#;
    let tri = dir.path().join("tri.gltf");
    std::fs::write(&tri, gltf).unwrap();
    let out = dir.path().join("out");
    let (ok, _, e) = ddc(&[
        "character",
        "build",
        "--from",
        tri.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && e.contains("tri.gltf") && e.contains("skin"), "{e}");
    assert!(!out.exists(), "written despite the error");

    for (config, needle) in [
        ("[graph]\nnodes = 0\n", "graph.nodes"),
        ("[segmentation.bones]\n\"leg-L\" = \"tail\"\n", "tail"),
        ("[texture]\nsize = 3\n", "texture.size"),
        ("colour = 1\n", "colour"),
        (
            "[segmentation.bones]\n\"no-such-bone\" = \"head\"\n",
            "no-such-bone",
        ),
    ] {
        let toml = dir.path().join("build.toml");
        std::fs::write(&toml, config).unwrap();
        let (ok, _, e) = ddc(&[
            "character",
            "build",
            "--from",
            asset("greenman/greenman.glb").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--config",
            toml.to_str().unwrap(),
        ]);
        assert!(!ok && e.contains(needle), "{config}: want {needle:?}: {e}");
        assert!(!out.exists(), "{config}: written despite the error");
        let leftovers = std::fs::read_dir(dir.path())
            .unwrap()
            .filter(|f| {
                f.as_ref()
                    .is_ok_and(|f| f.file_name().to_string_lossy().starts_with(".character-"))
            })
            .count();
        assert_eq!(leftovers, 0, "{config}: a temporary folder was left");
    }
}

#[test]
fn synth_dresses_a_rig_in_a_skirt_that_the_cloth_moves() {
    let dir = tempfile::tempdir().unwrap();
    let rig = asset("greenman/greenman.glb");
    let rig = rig.to_str().unwrap();
    let cap = dir.path().join("capture");
    let (ok, out, e) = ddc(&[
        "synth",
        "--preset",
        "tiny",
        "--character",
        rig,
        "--garment",
        "skirt",
        "--motion",
        &format!("{rig}#1_idle"),
        "--test-motion",
        &format!("{rig}#2_move"),
        "--out",
        cap.to_str().unwrap(),
    ]);
    assert!(ok, "synth --garment: {e}");
    println!("{e}");
    let labels =
        ddc_formats::skeletool::read_segmentation(&cap.join("character/segmentation.txt")).unwrap();
    let skirt = labels.iter().filter(|&&l| l == 12).count();
    assert!(skirt > 100, "{skirt} skirt vertices");
    // The studio reports how far the cloth moved the garment from skinning.
    let line = out
        .lines()
        .chain(e.lines())
        .find(|l| l.starts_with("garment deviation from skinning"))
        .expect("a garment deviation line");
    let mean: f32 = line
        .split("mean ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .expect("a mean");
    assert!(mean > 0.5, "the cloth barely moved the skirt: {line}");
    // --garment-length must be a positive length, and --garment needs --character.
    let (ok, _, e) = ddc(&[
        "synth",
        "--garment",
        "dress",
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert!(!ok && e.contains("--character"), "{e}");
}

/// The shared CMU walk and the studio's `tiny` repertoire, retargeted onto RiggedFigure
/// through TOML joint maps (no built-in table names its bones), filmed in a skirt by a dome
/// refitted to the performance.
#[test]
fn synth_retargets_a_bvh_walk_and_the_studio_repertoire_onto_a_dressed_rig_and_frames_it() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("map.toml");
    let pairs = [
        ("Hips", "torso-joint-1"),
        ("LowerBack", "torso-joint-2"),
        ("Spine", "torso-joint-3"),
        ("Neck", "neck-joint-1"),
        ("Head", "neck-joint-2"),
        ("LeftUpLeg", "leg-joint-L-1"),
        ("LeftLeg", "leg-joint-L-2"),
        ("LeftFoot", "leg-joint-L-3"),
        ("RightUpLeg", "leg-joint-R-1"),
        ("RightLeg", "leg-joint-R-2"),
        ("RightFoot", "leg-joint-R-3"),
        ("LeftArm", "arm-joint-L-1"),
        ("LeftForeArm", "arm-joint-L-2"),
        ("RightArm", "arm-joint-R-1"),
        ("RightForeArm", "arm-joint-R-2"),
    ];
    let studio = [
        ("Root", "torso-joint-1"),
        ("Spine1", "torso-joint-2"),
        ("Spine2", "torso-joint-3"),
        ("LeftShoulder", "arm-joint-L-1"),
        ("LeftElbow", "arm-joint-L-2"),
        ("RightShoulder", "arm-joint-R-1"),
        ("RightElbow", "arm-joint-R-2"),
        ("LeftHip", "leg-joint-L-1"),
        ("LeftKnee", "leg-joint-L-2"),
        ("LeftAnkle", "leg-joint-L-3"),
        ("RightHip", "leg-joint-R-1"),
        ("RightKnee", "leg-joint-R-2"),
        ("RightAnkle", "leg-joint-R-3"),
    ];
    let toml = |pairs: &[(&str, &str)]| -> String {
        std::iter::once("[joints]\n".to_string())
            .chain(pairs.iter().map(|(a, b)| format!("\"{a}\" = \"{b}\"\n")))
            .collect()
    };
    std::fs::write(&map, toml(&pairs)).unwrap();
    let studio_map = dir.path().join("studio-map.toml");
    std::fs::write(&studio_map, toml(&studio)).unwrap();
    let rig = asset("rigged_figure/RiggedFigure.glb");
    let walk = asset("cmu_mocap_bvh/cmu_12_01_walk.bvh");
    let cap = dir.path().join("capture");
    let (ok, out, e) = ddc(&[
        "synth",
        "--preset",
        "tiny",
        "--character",
        rig.to_str().unwrap(),
        "--garment",
        "skirt",
        "--map",
        map.to_str().unwrap(),
        "--bvh-scale",
        "0.05644",
        "--repertoire",
        "--repertoire-map",
        studio_map.to_str().unwrap(),
        "--motion",
        walk.to_str().unwrap(),
        "--test-motion",
        &format!("{}#0", rig.display()),
        "--out",
        cap.to_str().unwrap(),
    ]);
    assert!(ok, "{e}");
    assert!(e.contains("retargeted") && e.contains("map.toml"), "{e}");
    let dome = out
        .lines()
        .find(|l| l.starts_with("dome:"))
        .expect("a dome line");
    println!("{dome}");
    assert!(dome.contains("refitted to the performance"), "{dome}");
    let motions: Vec<_> = std::fs::read_dir(cap.join("motions"))
        .unwrap()
        .filter_map(|f| f.ok())
        .collect();
    assert!(
        e.contains("the studio's tiny repertoire: 11 motions"),
        "{e}"
    );
    assert_eq!(motions.len(), 13, "the walk, the clip and the repertoire");
}
