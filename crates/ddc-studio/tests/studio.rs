//! Studio tests on the tiny preset (seconds), plus the demo deviation measurement.

use ddc_studio::cloth::ClothParams;
use ddc_studio::dynamics::{mean_p95, simulate};
use ddc_studio::motions::{generate, library, MotionKind, MotionSpec};
use ddc_studio::rig::{build_rig, global_transforms, lbs};
use ddc_studio::*;
use ddc_testkit::{assert_mat4_close, assert_vec3s_close, Tol};
use std::collections::BTreeMap;
use std::path::Path;

fn params(p: Preset) -> ClothParams {
    ClothParams {
        substeps: p.params().substeps,
        ..ClothParams::default()
    }
}

fn files(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn tiny_character_is_well_formed() {
    let ch = procedural_character(Preset::Tiny, 3);
    let n = ch.mesh.positions.len();
    assert!(n <= 1200, "{n} vertices");
    assert!(ch.skeleton.dofs.len() >= 50);
    assert_eq!(ch.segmentation.len(), n);
    assert_eq!(ch.mesh.face_uvs.len(), ch.mesh.faces.len());
    let bb = ch.mesh.bbox().unwrap();
    assert!((bb.min.y).abs() < 0.01, "feet at {}", bb.min.y);
    assert!((1.65..1.8).contains(&bb.max.y), "height {}", bb.max.y);
    for inf in &ch.skin.influences {
        assert!(!inf.is_empty() && inf.len() <= 6);
        let s: f32 = inf.iter().map(|x| x.1).sum();
        assert!((s - 1.0).abs() < 1e-4);
        assert!(inf.windows(2).all(|w| w[0].1 >= w[1].1), "dominant first");
    }
    // One connected surface.
    let adj = ch.mesh.adjacency();
    let mut seen = vec![false; n];
    let mut stack = vec![0usize];
    seen[0] = true;
    while let Some(i) = stack.pop() {
        for &j in &adj[i] {
            if !seen[j as usize] {
                seen[j as usize] = true;
                stack.push(j as usize);
            }
        }
    }
    assert!(seen.iter().all(|&s| s), "mesh is not connected");
    let labels: std::collections::BTreeSet<u8> = ch.segmentation.iter().copied().collect();
    for l in [2u8, 5, 12, 13, 18, 19] {
        assert!(labels.contains(&l), "label {l} missing");
    }
}

#[test]
fn fk_and_skinning_match_ddc_character() {
    let ch = procedural_character(Preset::Tiny, 1);
    let rig = build_rig();
    let (train, _) = library(Preset::Tiny);
    let m = generate(&rig, &train[1], 1);
    let dofs = &m.frames[m.frames.len() / 2];
    let ours = global_transforms(&ch.skeleton, dofs);
    let theirs = ddc_character::kinematics::global_transforms(&ch.skeleton, dofs).unwrap();
    for (j, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        let b = glam::Mat4::from(*b);
        assert_mat4_close(
            &format!("joint {j} global transform"),
            *a,
            b,
            Tol::abs(1e-4),
        );
    }
    let mine = lbs(
        &ch.mesh.positions,
        &ch.skin.influences,
        &ch.bone_transforms(dofs),
    );
    assert_eq!(mine.len(), ch.mesh.positions.len());
}

#[test]
fn cloth_residuals_and_penetration_are_small() {
    let ch = procedural_character(Preset::Tiny, 1);
    let rig = build_rig();
    let (train, test) = library(Preset::Tiny);
    for spec in train.iter().chain(&test) {
        let gt = simulate(&ch, &generate(&rig, spec, 1), &params(Preset::Tiny));
        let mean_stretch =
            gt.stretch_residual.iter().map(|x| x.0).sum::<f32>() / gt.stretch_residual.len() as f32;
        let worst_frame = gt.stretch_residual.iter().map(|x| x.0).fold(0.0, f32::max);
        let pen = gt.max_penetration.iter().copied().fold(0.0, f32::max);
        println!(
            "{:14} stretch mean {mean_stretch:.4} worst frame {worst_frame:.4} penetration {pen:.5} m",
            spec.name
        );
        assert!(
            mean_stretch < 0.02,
            "{}: mean stretch {mean_stretch}",
            spec.name
        );
        assert!(
            worst_frame < 0.06,
            "{}: worst frame {worst_frame}",
            spec.name
        );
        assert!(pen < 0.002, "{}: penetration {pen}", spec.name);
    }
}

#[test]
fn garment_deviation_grows_with_speed() {
    let ch = procedural_character(Preset::Tiny, 1);
    let rig = build_rig();
    let garment = ch.garment();
    let devs: Vec<f32> = [0.5f32, 1.0, 1.6, 2.2]
        .iter()
        .map(|&v| {
            let spec = MotionSpec::new("walk", MotionKind::Walk, v, 2.4);
            let gt = simulate(&ch, &generate(&rig, &spec, 1), &params(Preset::Tiny));
            let (mean, p95) = mean_p95(&gt.garment_deviations(&garment));
            println!("walk {v:.1} m/s: garment deviation mean {mean:.4} m, p95 {p95:.4} m");
            mean
        })
        .collect();
    assert!(devs.windows(2).all(|w| w[1] > w[0]), "{devs:?}");
}

#[test]
fn demo_test_motions_deviate_from_skinning() {
    let ch = procedural_character(Preset::Demo, 1);
    let rig = build_rig();
    let garment = ch.garment();
    let (_, test) = library(Preset::Demo);
    let mut all = Vec::new();
    for spec in &test {
        let gt = simulate(&ch, &generate(&rig, spec, 1), &params(Preset::Demo));
        let d = gt.garment_deviations(&garment);
        let (mean, p95) = mean_p95(&d);
        println!("demo {:12} mean {mean:.4} m p95 {p95:.4} m", spec.name);
        all.extend(d);
    }
    let (mean, p95) = mean_p95(&all);
    println!("demo test motions: garment deviation mean {mean:.4} m, p95 {p95:.4} m");
    assert!(mean >= 0.03 && p95 >= 0.08, "mean {mean} p95 {p95}");
}

#[test]
fn synth_is_deterministic_and_refuses_non_empty_dirs() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let t0 = std::time::Instant::now();
    let r = synth(Preset::Tiny, 7, a.path(), false, &|_| {}).unwrap();
    println!("tiny synth: {:?}, {} images", t0.elapsed(), r.images);
    synth(Preset::Tiny, 7, b.path(), false, &|_| {}).unwrap();
    let (fa, fb) = (files(a.path()), files(b.path()));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (k, v) in &fa {
        assert!(v == &fb[k], "{k} differs");
    }
    let bytes: usize = fa.values().map(Vec::len).sum();
    println!("tiny capture: {} files, {bytes} bytes", fa.len());
    assert!(matches!(
        synth(Preset::Tiny, 7, a.path(), false, &|_| {}),
        Err(StudioError::NotEmpty(_))
    ));
    synth(Preset::Tiny, 7, a.path(), true, &|_| {}).unwrap();
    assert!(files(a.path()) == fa, "overwrite reproduces the capture");
}

#[test]
fn formats_readers_load_the_capture_and_masks_match_ground_truth() {
    use ddc_formats::skeletool::{read_calibration, read_character, read_motion};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let r = synth(Preset::Tiny, 2, out, false, &|_| {}).unwrap();
    let ch = read_character(&out.join("character/actor.character")).unwrap();
    let ours = procedural_character(Preset::Tiny, 2);
    assert_eq!(ch.mesh.positions.len(), r.vertices);
    assert_eq!(ch.mesh.faces, ours.mesh.faces);
    assert_eq!(ch.skeleton.dofs.len(), r.dofs);
    assert_eq!(ch.skin.bone_joints, ours.skin.bone_joints);
    assert_eq!(
        ch.segmentation.as_deref(),
        Some(ours.segmentation.as_slice())
    );
    assert_vec3s_close(
        "loaded template vs the studio's",
        &ch.mesh.positions,
        &ours.mesh.positions,
        Tol::abs(1e-5),
    );
    assert!(ch.mesh.texture_path.as_ref().is_some_and(|p| p.exists()));
    let cams = read_calibration(&out.join("cameras.calibration")).unwrap();
    assert_eq!(cams.len(), r.cameras);
    let text = std::fs::read_to_string(out.join("capture.toml")).unwrap();
    let man = ddc_formats::capture::parse_manifest(&text, &out.join("capture.toml")).unwrap();
    assert_eq!(man.frames, r.frames);
    // Test motions are unseen performances of trained kinds; kicks are never trained.
    let kinds = |split: &str| -> Vec<Option<MotionKind>> {
        (man.motions.iter())
            .filter(|m| m.split == split)
            .map(|m| m.kind.as_deref().map(|k| MotionKind::from_name(k).unwrap()))
            .collect()
    };
    let (train_kinds, test_kinds) = (kinds("train"), kinds("test"));
    assert!(!test_kinds.is_empty());
    assert!(!train_kinds.contains(&Some(MotionKind::Kick)));
    for k in &test_kinds {
        assert!(
            *k == Some(MotionKind::Kick) || train_kinds.contains(k),
            "test kind {k:?} is not trained"
        );
    }
    let (_, demo_test) = library(Preset::Demo);
    assert!(demo_test.iter().any(|m| m.kind == MotionKind::Kick));
    let mut checked = 0;
    for m in &man.motions {
        let motion = read_motion(&out.join(&m.file)).unwrap();
        assert_eq!(motion.frames.len(), m.frame_count);
        assert_eq!(motion.frame_ids[0], m.first_frame as i64);
        let g = ddc_groundtruth::read_mesh(&out.join(format!("groundTruth/{}.gtmesh", m.name)))
            .unwrap();
        assert_eq!(g.frames.len(), m.frame_count);
        for k in [0, m.frame_count - 1] {
            let f = m.first_frame + k;
            for cam in &cams {
                let path = out.join(format!(
                    "foregroundSegmentation/{0}/image_c_{0}_f_{f}.png",
                    cam.name
                ));
                let mask = ddc_render::io::read_mask(&path).unwrap();
                let img = ddc_render::io::read_rgb(
                    &out.join(format!("images/{0}/image_c_{0}_f_{f}.png", cam.name)),
                )
                .unwrap();
                assert_eq!((img.width, img.height), (cam.width, cam.height));
                let raster =
                    ddc_render::rasterize(cam, &g.frames[k], &ch.mesh.faces, &Default::default());
                let expect = raster.mask();
                let diff = mask
                    .data
                    .iter()
                    .zip(&expect.data)
                    .filter(|(a, b)| a != b)
                    .count();
                assert_eq!(diff, 0, "mask {path:?} differs in {diff} pixels");
                assert!(mask.count() > 20, "character visible in {path:?}");
                checked += 1;
            }
        }
    }
    assert!(checked > 0);
}

#[test]
fn pipeline_loads_the_character_and_poses_it_like_the_studio() {
    let dir = tempfile::tempdir().unwrap();
    synth(Preset::Tiny, 4, dir.path(), false, &|_| {}).unwrap();
    let loaded =
        ddc_character::Character::load(dir.path().join("character/actor.character")).unwrap();
    let ours = procedural_character(Preset::Tiny, 4);
    assert_eq!(loaded.vertex_count(), ours.mesh.positions.len());
    let k = loaded.graph.node_count();
    println!("tiny: {} vertices, {k} graph nodes", loaded.vertex_count());
    assert!(k <= 120, "{k} nodes");
    let rig = build_rig();
    let (train, _) = library(Preset::Tiny);
    let m = generate(&rig, &train[0], 4);
    let dofs = &m.frames[m.frames.len() - 1];
    let theirs = loaded.pose(dofs, ddc_character::Skinning::Lbs).unwrap();
    let mine = lbs(
        &ours.mesh.positions,
        &ours.skin.influences,
        &ours.bone_transforms(dofs),
    );
    assert_vec3s_close("LBS, loaded vs studio", &theirs, &mine, Tol::abs(1e-3));
}

#[test]
fn synth_character_without_garment_films_pure_skinning() {
    let ours = procedural_character(Preset::Tiny, 5);
    // Relabel the skirt as upper clothes: no garment, so ground truth is skinning alone.
    let seg: Vec<u8> = ours
        .segmentation
        .iter()
        .map(|&l| if l == 12 { 5 } else { l })
        .collect();
    let ch = Character::from_parts(
        ours.mesh.clone(),
        ours.skeleton.clone(),
        ours.skin.clone(),
        seg,
        ours.texture.clone(),
        None,
    )
    .unwrap();
    let rig = build_rig();
    let spec = MotionSpec::new("wave", MotionKind::ArmSwing, 0.8, 0.8);
    let motion = generate(&rig, &spec, 5);
    let dir = tempfile::tempdir().unwrap();
    let opts = FilmOptions {
        seed: 5,
        cameras: 3,
        test_cameras: 1,
        image: 48,
        supersample: 2,
        cloth: ClothParams::default(),
        overwrite: false,
        preset: "custom".into(),
    };
    let nm = NamedMotion {
        name: "wave".into(),
        motion: motion.clone(),
        test: false,
        kind: None,
        speed: None,
    };
    let r = synth_character(&ch, &[nm], dir.path(), &opts, &|_| {}).unwrap();
    assert_eq!(r.images, motion.frames.len() * 3);
    let g = ddc_groundtruth::read_mesh(&dir.path().join("groundTruth/wave.gtmesh")).unwrap();
    for (f, dofs) in motion.frames.iter().enumerate() {
        let want = lbs(
            &ch.mesh.positions,
            &ch.skin.influences,
            &ch.bone_transforms(dofs),
        );
        assert_eq!(g.frames[f], want);
    }
    // Bad input is refused, not a panic.
    let mut bad = ours.skin.clone();
    bad.influences.pop();
    assert!(Character::from_parts(
        ours.mesh.clone(),
        ours.skeleton.clone(),
        bad,
        vec![],
        ours.texture.clone(),
        None
    )
    .is_err());
}

#[test]
fn synth_character_films_an_imported_gltf_figure() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data/rigged_figure/RiggedFigure.glb");
    let g = ddc_formats::gltf_import::import(&path).unwrap();
    let texture = image::RgbImage::from_pixel(4, 4, image::Rgb([180, 150, 120]));
    let ch = Character::from_parts(g.mesh, g.skeleton, g.skin, Vec::new(), texture, None).unwrap();
    let mut motion = g
        .clips
        .first()
        .map(|c| c.1.clone())
        .unwrap_or_else(|| g.rest.clone());
    motion.frames.truncate(12);
    motion.frame_ids.truncate(12);
    let dir = tempfile::tempdir().unwrap();
    let opts = FilmOptions {
        seed: 1,
        cameras: 3,
        test_cameras: 1,
        image: 32,
        supersample: 1,
        cloth: ClothParams::default(),
        overwrite: false,
        preset: "custom".into(),
    };
    let nm = NamedMotion {
        name: "clip".into(),
        motion,
        test: true,
        kind: None,
        speed: None,
    };
    let r = synth_character(&ch, &[nm], dir.path(), &opts, &|_| {}).unwrap();
    assert_eq!(r.cameras, 3);
    assert!(dir.path().join("capture.toml").exists());
    assert!(
        ddc_formats::skeletool::read_character(&dir.path().join("character/actor.character"))
            .is_ok()
    );
}

#[test]
fn motion_kind_names_are_their_serde_names() {
    for k in MotionKind::ALL {
        let v = toml::Value::try_from(k).unwrap();
        assert_eq!(v.as_str(), Some(k.name()), "{k:?}");
        assert_eq!(MotionKind::from_name(k.name()), Some(k));
    }
    assert_eq!(MotionKind::from_name("moonwalk"), None);
}
