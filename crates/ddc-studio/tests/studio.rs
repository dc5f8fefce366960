//! Studio tests on the tiny preset (seconds), plus the demo deviation measurement.

use ddc_formats::capture::MotionSplit;
use ddc_studio::cloth::ClothParams;
use ddc_studio::dynamics::{mean_p95, simulate};
use ddc_studio::motions::{generate, library, MotionKind, MotionSpec, Turning};
use ddc_studio::performance::{self, simulate_take, take, PRE_ROLL_SECONDS};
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
    let train = library(Preset::Tiny).train;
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
    let r = library(Preset::Tiny);
    for spec in r.train.iter().chain(&r.test) {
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

/// The studio's character of `preset` and `seed`, the library motions of `split` as the
/// studio makes them, and their take.
fn library_take(
    preset: Preset,
    seed: u64,
    split: MotionSplit,
) -> (Character, Vec<NamedMotion>, performance::Take) {
    let ch = procedural_character(preset, seed);
    let motions: Vec<NamedMotion> = library_motions(preset, &build_rig(), seed)
        .into_iter()
        .filter(|m| m.split == split)
        .collect();
    let t = take(&motions, &ch.skeleton, &ch.rest_dofs);
    (ch, motions, t)
}

#[test]
fn demo_test_motions_deviate_from_skinning() {
    let (ch, _, t) = library_take(Preset::Demo, 1, MotionSplit::Test);
    let garment = ch.garment();
    let mut all = Vec::new();
    for (m, gt) in t
        .motions
        .iter()
        .zip(simulate_take(&ch, &t, &params(Preset::Demo)))
    {
        let d = gt.garment_deviations(&garment);
        let (mean, p95) = mean_p95(&d);
        println!("demo {:12} mean {mean:.4} m p95 {p95:.4} m", m.name);
        all.extend(d);
    }
    let (mean, p95) = mean_p95(&all);
    println!("demo test take: garment deviation mean {mean:.4} m, p95 {p95:.4} m");
    assert!(mean >= 0.03 && p95 >= 0.08, "mean {mean} p95 {p95}");
}

/// Garment acceleration `[F - 2]`: per interior frame of `frames: [F][N]`, the largest
/// |x_{f+1} − 2 x_f + x_{f−1}| over garment vertices (m per frame²), for frames 1 … F−2.
fn garment_accelerations(frames: &[Vec<glam::Vec3>], garment: &[bool]) -> Vec<f32> {
    (1..frames.len() - 1)
        .map(|f| {
            (0..garment.len())
                .filter(|&i| garment[i])
                .map(|i| (frames[f + 1][i] - 2.0 * frames[f][i] + frames[f - 1][i]).length())
                .fold(0.0, f32::max)
        })
        .collect()
}

#[test]
fn a_take_never_restarts_the_cloth() {
    // The tiny training take: every motion boundary is as smooth for the garment as the
    // frames inside the motions (no reset to rest, no jump), and the first filmed frame
    // already moves (the pre-roll ran from rest before it).
    let (ch, train, t) = library_take(Preset::Tiny, 3, MotionSplit::Train);
    let garment = ch.garment();
    assert_eq!(t.pre_roll.len(), (PRE_ROLL_SECONDS * 25.0) as usize);
    // The pre-roll is the first motion's curve from the template pose (only the root stands
    // elsewhere), where the cloth starts at rest.
    assert_eq!(t.pre_roll[0], train[0].lead_in[0]);
    for (d, &x) in ch.skeleton.dofs.iter().zip(&t.pre_roll[0]) {
        if !d.name.starts_with("Root_t") {
            assert!(x.abs() < 1e-6, "{} = {x} at the start of the take", d.name);
        }
    }
    let gts = simulate_take(&ch, &t, &params(Preset::Tiny));
    let frames: Vec<Vec<glam::Vec3>> = gts.iter().flat_map(|g| g.frames.clone()).collect();
    let acc = garment_accelerations(&frames, &garment);
    let mut boundaries = Vec::new();
    let mut at = 0;
    for g in &gts[..gts.len() - 1] {
        at += g.frames.len();
        boundaries.push(at); // first frame of the next motion
    }
    let interior: Vec<f32> = (0..acc.len())
        .filter(|f| !boundaries.iter().any(|&b| (f + 1).abs_diff(b) <= 1))
        .map(|f| acc[f])
        .collect();
    let worst_inside = interior.iter().copied().fold(0.0, f32::max);
    for &b in &boundaries {
        for f in [b - 1, b] {
            println!(
                "boundary frame {f}: garment acceleration {:.4} m/frame²",
                acc[f - 1]
            );
            assert!(
                acc[f - 1] <= worst_inside,
                "frame {f}: {} m/frame² at a motion boundary, worst inside a motion {worst_inside}",
                acc[f - 1]
            );
        }
    }
    let first_speed = (0..garment.len())
        .filter(|&i| garment[i])
        .map(|i| (frames[1][i] - frames[0][i]).length())
        .sum::<f32>()
        / garment.iter().filter(|&&g| g).count() as f32;
    println!("garment speed at the first filmed frame: {first_speed:.4} m/frame");
    assert!(
        first_speed > 1e-3,
        "{first_speed} m/frame: the cloth starts at rest"
    );
    // The filmed frames are the motions' own after the blend: the first motion's are its
    // curve from the pre-roll on, unchanged.
    assert_eq!(t.motions[0].motion.frames, train[0].motion.frames);
}

#[test]
fn takes_unwrap_whole_turns_and_keep_frame_counts() {
    let ch = procedural_character(Preset::Tiny, 1);
    let rig = build_rig();
    let turn = |name: &str, turning: Turning| {
        let spec = MotionSpec::new(name, MotionKind::Turn, 5.0, 3.2).turning(turning);
        let m = generate(&rig, &spec, 1);
        NamedMotion::new(&spec.name, m, MotionSplit::Train)
    };
    let (a, b) = (turn("spin", Turning::Left), turn("spin", Turning::Right));
    let t = take(&[a.clone(), b.clone()], &ch.skeleton, &ch.rest_dofs);
    let ry = ch.skeleton.dof_index("Root_ry").unwrap();
    let last = a.motion.frames.last().unwrap()[ry];
    assert!(last > 10.0, "the left turn ends {last} rad round");
    // The right turn continues from where the left one ended, not from 0.
    let start = t.motions[1].motion.frames[0][ry];
    assert!((start - last).abs() < 0.5, "{start} after {last}");
    for (m, k) in t.motions.iter().zip([&a, &b]) {
        assert_eq!(m.motion.frames.len(), k.motion.frames.len(), "{}", m.name);
    }
    // Without a lead-in the pre-roll blends from rest into the first frame.
    assert_eq!(t.pre_roll.first().unwrap(), &ch.rest_dofs);
}

#[test]
fn studio_parameters_are_pinned() {
    // What makes the capture hard stays as it is: the cloth, the garment, the motion kinds,
    // their speeds and the gaps between trained and test speeds.
    let c = ClothParams::default();
    assert_eq!(
        (c.gravity, c.drag, c.stretch_compliance, c.bend_compliance),
        (9.81, 0.6, 1e-8, 2e-5)
    );
    assert_eq!(
        (c.substeps, c.iterations, c.collision_margin, c.friction),
        (10, 4, 0.01, 0.05)
    );
    let p = |x: Preset| {
        let q = x.params();
        (q.ring, q.spacing, q.motion_seconds, q.substeps)
    };
    assert_eq!(p(Preset::Tiny), (20, 0.06, 1.6, 8));
    assert_eq!(p(Preset::Demo), (24, 0.04, 3.2, 10));
    assert_eq!(p(Preset::Paper), (36, 0.024, 6.0, 12));
    let g = |x: Preset| {
        let ch = procedural_character(x, 1);
        let garment = ch.garment();
        let n = garment.iter().filter(|&&g| g).count();
        let centroid = (0..garment.len())
            .filter(|&i| garment[i])
            .map(|i| ch.cloth_rest[i])
            .sum::<glam::Vec3>()
            / n as f32;
        // How far the skirt flares: mean distance of its design shape from the body's axis.
        let flare = (0..garment.len())
            .filter(|&i| garment[i])
            .map(|i| glam::Vec2::new(ch.cloth_rest[i].x, ch.cloth_rest[i].z).length())
            .sum::<f32>()
            / n as f32;
        (n, centroid, flare)
    };
    for (preset, count, centroid, flare) in [
        (
            Preset::Tiny,
            180usize,
            glam::Vec3::new(0.0, 0.731_110_6, 0.000_168_035),
            0.255_426_6,
        ),
        (
            Preset::Demo,
            312,
            glam::Vec3::new(0.0, 0.739_999_6, 0.0),
            0.252_738_2,
        ),
    ] {
        let (n, c, f) = g(preset);
        println!("{preset:?}: {n} garment vertices, design-shape centroid {c:?}, flare {f} m");
        assert_eq!(n, count, "{preset:?} garment vertices");
        assert!((c - centroid).length() < 1e-4, "{preset:?}: centroid {c:?}");
        assert!(
            (f - flare).abs() < 1e-4,
            "{preset:?}: flare {f} m, pinned {flare}"
        );
    }
    let speeds = |v: &[MotionSpec]| -> Vec<(MotionKind, f32, f32)> {
        let mut out: Vec<_> = v.iter().map(|m| (m.kind, m.speed, m.seconds)).collect();
        out.dedup();
        out
    };
    use MotionKind::*;
    let tiny = library(Preset::Tiny);
    assert_eq!(
        speeds(&tiny.train),
        [
            (Walk, 0.8, 1.6),
            (Walk, 1.0, 1.6),
            (Walk, 1.4, 1.6),
            (Walk, 1.6, 1.6),
            (Run, 2.2, 1.6),
            (Run, 2.5, 1.6),
            (Run, 3.1, 1.6),
            (Run, 3.4, 1.6),
            (JumpingJacks, 1.2, 1.6)
        ]
    );
    assert_eq!(speeds(&tiny.test), [(Walk, 1.2, 1.6), (Run, 2.8, 1.6)]);
    assert!(tiny.unseen_kind.is_empty());
    let demo = library(Preset::Demo);
    assert_eq!(
        speeds(&demo.train),
        [
            (Walk, 0.8, 3.2),
            (Walk, 1.6, 3.2),
            (Run, 2.2, 3.2),
            (Run, 3.4, 3.2),
            (Turn, 2.5, 3.2),
            (Turn, 5.0, 3.2),
            (Dance, 0.5, 3.2),
            (Dance, 0.9, 3.2),
            (JumpingJacks, 1.2, 3.2),
            (ArmSwing, 0.6, 3.2)
        ]
    );
    assert_eq!(
        speeds(&demo.test),
        [(Walk, 1.2, 3.2), (Run, 2.8, 3.2), (Turn, 3.7, 3.2)]
    );
    assert_eq!(speeds(&demo.unseen_kind), [(Kick, 0.9, 3.2)]);
    // Both turning directions of every trained circling kind, bracketing each test speed.
    for r in [&tiny, &demo] {
        for t in &r.test {
            for turning in [Turning::Left, Turning::Right] {
                let trained = |below: bool| {
                    r.train.iter().any(|m| {
                        m.kind == t.kind
                            && m.turning == turning
                            && if below {
                                m.speed < t.speed
                            } else {
                                m.speed > t.speed
                            }
                    })
                };
                assert!(
                    trained(true) && trained(false),
                    "{}: {turning:?} not trained on both sides of {}",
                    t.name,
                    t.speed
                );
            }
        }
    }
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
        assert!(train_kinds.contains(k), "test kind {k:?} is not trained");
    }
    let demo = library(Preset::Demo);
    assert!(demo.unseen_kind.iter().all(|m| m.kind == MotionKind::Kick));
    assert!(!demo.test.iter().any(|m| m.kind == MotionKind::Kick));
    // Frames are numbered take after take, without gaps: train, then test.
    let mut next = 0;
    for split in ["train", "test", "unseen-kind"] {
        for m in man.motions.iter().filter(|m| m.split == split) {
            assert_eq!(m.first_frame, next, "{}", m.name);
            next += m.frame_count;
        }
    }
    assert_eq!(next, man.frames);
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
    let train = library(Preset::Tiny).train;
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
        fit_dome: true,
    };
    let nm = NamedMotion::new("wave", motion.clone(), MotionSplit::Train);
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
        fit_dome: true,
    };
    let nm = NamedMotion::new("clip", motion, MotionSplit::Test);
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
