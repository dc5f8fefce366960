//! Stage `eg` on a tiny synthetic scene: a bending cylinder whose target silhouettes come
//! from a deformed version of itself (upper nodes pushed outwards, a flared "skirt"), seen by
//! 4 cameras at 96² in 2 poses. A few dozen EGNet steps must lower the silhouette loss.
//!
//! The test uses lr 3e-3 instead of the paper's 1e-4 so that the effect shows within 40
//! steps on 2 CPU cores; the paper's rate needs thousands of steps for the same change.

// The tensor-character tests' helpers (a bending cylinder with an embedded graph).
mod fold_common;
#[path = "../../ddc-learn/tests/model_common/mod.rs"]
mod model_common;

use ddc_character::{Character, Deformation, Skinning};
use ddc_core::glam::Vec3;
use ddc_core::Camera;
use ddc_learn::losses::SilhouetteImage;
use ddc_render::procedural::orbit_cameras;
use ddc_render::{dt, rasterize, RasterOptions};
use ddc_train::stages::{
    posed_graph_features, silhouette_image, EgBatch, EgConfig, EgSample, EgView, StageEg,
    StageError,
};
use model_common::*;

const POSES: [[f32; 3]; 2] = [[0.0, 0.3, 0.25], [0.05, -0.5, -0.3]];

/// The flare: nodes above the bottom pushed out radially, up to 9 cm at the top.
fn flare(ch: &Character) -> Vec<Vec3> {
    ch.graph
        .positions
        .iter()
        .map(|g| {
            let up = ((g.y + 0.3) / 0.9).clamp(0.0, 1.0);
            let radial = Vec3::new(g.x, 0.0, g.z).normalize_or_zero();
            radial * 0.09 * up
        })
        .collect()
}

struct Scene {
    character: Character,
    cameras: Vec<Camera>,
    /// Per pose, per camera.
    targets: Vec<Vec<SilhouetteImage>>,
}

fn scene() -> Scene {
    let character = tiny_character(16, 10, 20);
    let cameras = orbit_cameras(4, 96, 96, 40f32.to_radians(), Vec3::ZERO, 2.6, 0.5);
    let k = character.graph.node_count();
    let (rot, tr) = (vec![Vec3::ZERO; k], flare(&character));
    let def = Deformation {
        rotations: &rot,
        translations: &tr,
        displacements: &[],
    };
    let targets = POSES
        .iter()
        .map(|dofs| {
            let v = character
                .pose_deformed(dofs, Vec3::ZERO, &def, Skinning::Dqs)
                .unwrap();
            cameras
                .iter()
                .map(|c| {
                    let r = rasterize(c, &v, &character.mesh.faces, &RasterOptions::default());
                    SilhouetteImage::from_mask(&r.mask())
                })
                .collect()
        })
        .collect();
    Scene {
        character,
        cameras,
        targets,
    }
}

fn samples(ch: &Character) -> Vec<EgSample> {
    POSES
        .iter()
        .map(|d| EgSample {
            features: posed_graph_features(ch, &[&d[..], &d[..], &d[..]], Skinning::Dqs).unwrap(),
            dofs: d.to_vec(),
            z: Vec3::ZERO,
        })
        .collect()
}

fn batch<'a>(s: &'a Scene) -> EgBatch<'a> {
    let views = (0..POSES.len())
        .flat_map(|p| {
            s.cameras.iter().enumerate().map(move |(c, cam)| EgView {
                camera: cam,
                sample: p,
                image: &s.targets[p][c],
            })
        })
        .collect();
    EgBatch {
        samples: samples(&s.character),
        views,
    }
}

fn config() -> EgConfig {
    EgConfig {
        learning_rate: 3e-3,
        ..EgConfig::default()
    }
}

#[test]
fn training_lowers_the_silhouette_loss_and_checkpoints_round_trip() {
    let dev = device();
    let s = scene();
    let b = batch(&s);
    let mut stage = StageEg::new(s.character.clone(), config(), &dev).unwrap();
    let mut history = Vec::new();
    for i in 0..40 {
        let l = stage.step(&b).unwrap();
        if i % 5 == 0 || i == 39 {
            println!(
                "step {i:2}: total {:.3} silhouette {:.3} (m→d {:.3}, d→m {:.3}) arap {:.5} boundary {}",
                l.total, l.silhouette, l.model_to_data, l.data_to_model, l.arap, l.boundary_vertices
            );
        }
        assert!(l.boundary_vertices > 0, "step {i}: no boundary vertices");
        history.push(l);
    }
    let (first, last) = (history[0].silhouette, history[39].silhouette);
    println!(
        "silhouette loss first {first:.3}, last {last:.3} ({:.1} %)",
        100.0 * last / first
    );
    assert!(
        last < 0.8 * first,
        "silhouette loss did not drop by 20 %: first {first}, last {last}"
    );
    assert_eq!(stage.steps(), 40);

    let dir = std::env::temp_dir().join(format!("ddc-stages-eg-{}", std::process::id()));
    stage.save(&dir).unwrap();
    let fresh = StageEg::new(s.character.clone(), config(), &dev).unwrap();
    let loaded = fresh.load(&dir).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(loaded.steps(), 40);
    let smp = samples(&s.character);
    let (a0, t0) = stage.predict(&smp).unwrap();
    let (a1, t1) = loaded.predict(&smp).unwrap();
    for (name, x, y) in [("A", a0, a1), ("T", t0, t1)] {
        let (x, y) = (values(x), values(y));
        let (d, i) = x
            .iter()
            .zip(&y)
            .map(|(p, q)| (p - q).abs())
            .enumerate()
            .fold(
                (0.0f32, 0),
                |(m, at), (i, d)| if d > m { (d, i) } else { (m, at) },
            );
        println!("{name} after reload: max abs diff {d:.3e} at {i}");
        assert!(
            d <= 1e-6,
            "{name} entry {i}: {} vs {} after reload",
            x[i],
            y[i]
        );
    }
    // The restored Adam state continues identically: same loss, then the same update.
    let mut resumed = loaded;
    let (l0, l1) = (stage.step(&b).unwrap(), resumed.step(&b).unwrap());
    assert!(
        (l0.total - l1.total).abs() <= 1e-4 * l0.total.abs().max(1.0),
        "resumed step {} vs {}",
        l1.total,
        l0.total
    );
    let (t0, t1) = (
        stage.predict(&smp).unwrap().1,
        resumed.predict(&smp).unwrap().1,
    );
    let d = values(t0)
        .iter()
        .zip(values(t1))
        .map(|(p, q)| (p - q).abs())
        .fold(0.0f32, f32::max);
    println!("T after one resumed step: max abs diff {d:.3e}");
    assert!(d <= 1e-5, "resumed update differs by {d}");
}

#[test]
fn bad_batches_and_configs_are_errors() {
    let dev = device();
    let s = scene();
    let mut stage = StageEg::new(s.character.clone(), config(), &dev).unwrap();
    let mut b = batch(&s);
    b.samples[0].features.pop();
    assert!(matches!(stage.step(&b), Err(StageError::Batch(_))));
    let mut b = batch(&s);
    b.views[0].sample = 7;
    assert!(matches!(stage.step(&b), Err(StageError::Batch(_))));
    let mut b = batch(&s);
    b.samples.clear();
    b.views.clear();
    assert!(stage.step(&b).is_err());
    let mut b = batch(&s);
    b.samples[1].dofs = vec![0.0; 9];
    assert!(stage.step(&b).is_err());
    assert_eq!(stage.steps(), 0, "a failed step must not count");
    let mut bad = config();
    bad.frames_before = 1;
    assert!(matches!(
        StageEg::new(s.character.clone(), bad, &dev),
        Err(StageError::Config(_))
    ));
    let mut bad = config();
    bad.learning_rate = f64::NAN;
    assert!(StageEg::new(s.character.clone(), bad, &dev).is_err());
    assert!(stage.load(std::path::Path::new("/nonexistent/eg")).is_err());
}

#[test]
fn silhouette_image_from_cached_distance_matches_from_mask() {
    let s = scene();
    let mask = {
        let k = s.character.graph.node_count();
        let zero = vec![Vec3::ZERO; k];
        let def = Deformation {
            rotations: &zero,
            translations: &zero,
            displacements: &[],
        };
        let v = s
            .character
            .pose_deformed(&POSES[0], Vec3::ZERO, &def, Skinning::Dqs)
            .unwrap();
        rasterize(
            &s.cameras[1],
            &v,
            &s.character.mesh.faces,
            &RasterOptions::default(),
        )
        .mask()
    };
    let want = SilhouetteImage::from_mask(&mask);
    let got = silhouette_image(&mask, &dt::contour_distance(&mask)).unwrap();
    assert_eq!(got.contour, want.contour);
    assert_eq!(got.signed.data, want.signed.data);
    let small = ddc_render::GrayImage::new(3, 3, 0.0);
    assert!(silhouette_image(&mask, &small).is_err());
}

#[test]
fn standardised_inputs_survive_the_checkpoint_and_fold_into_the_shipped_weights() {
    use ddc_sagc::InputStandardisation;
    let dev = device();
    let s = scene();
    let b = batch(&s);
    let raw: Vec<Vec<f32>> = b.samples.iter().map(|x| x.features.clone()).collect();
    let h = config().net.input;
    let standard = InputStandardisation::of(&raw, h).unwrap();
    let mut stage = StageEg::new(s.character.clone(), config(), &dev).unwrap();
    stage
        .set_input_standardisation(Some(standard.clone()))
        .unwrap();
    for _ in 0..3 {
        stage.step(&b).unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    stage.save(dir.path()).unwrap();
    let loaded = StageEg::new(s.character.clone(), config(), &dev)
        .unwrap()
        .load(dir.path())
        .unwrap();
    assert_eq!(loaded.input_standardisation(), Some(&standard));

    // The shipped weights on raw M_eg are the trained network on standardised M_eg.
    fold_common::assert_shipped_weights_fold(
        &dir.path().join("egnet.safetensors"),
        stage.net(),
        &standard,
        &raw,
    );
    // A standardisation of another size is refused.
    let wrong = InputStandardisation::of(&[vec![0.0; 12]], 6).unwrap();
    let mut fresh = StageEg::new(s.character.clone(), config(), &dev).unwrap();
    assert!(matches!(
        fresh.set_input_standardisation(Some(wrong)),
        Err(StageError::Config(_))
    ));
}

#[test]
fn rigid_prior_is_the_canonical_offset_of_rigid_vertices() {
    let dev = device();
    let s = scene();
    let mut b = batch(&s);
    // Canonical pose (all DOFs 0) so that the plain Eq. 1 gives the canonical vertices y.
    for sample in &mut b.samples {
        sample.dofs = vec![0.0; 3];
    }
    let config = EgConfig {
        rigid_weight: 1e3,
        ..config()
    };
    let mut stage = StageEg::new(s.character.clone(), config, &dev).unwrap();
    for step in 0..3 {
        let (a, t) = stage.predict(&b.samples).unwrap();
        let (a, t) = (values(a), values(t));
        let k = s.character.graph.node_count();
        let mut want = 0.0f64;
        for f in 0..b.samples.len() {
            let at = |x: &[f32], i: usize| Vec3::from_slice(&x[(f * k + i) * 3..]);
            let rot: Vec<Vec3> = (0..k).map(|i| at(&a, i)).collect();
            let tr: Vec<Vec3> = (0..k).map(|i| at(&t, i)).collect();
            let def = Deformation {
                rotations: &rot,
                translations: &tr,
                displacements: &[],
            };
            let y = s
                .character
                .pose_deformed(&[0.0; 3], Vec3::ZERO, &def, Skinning::Dqs)
                .unwrap();
            for ((p, q), r) in y
                .iter()
                .zip(&s.character.mesh.positions)
                .zip(&s.character.rigidity)
            {
                let mask = if *r >= ddc_character::rigidity::RIGID {
                    1.0
                } else {
                    0.0
                };
                want += mask * f64::from(p.distance_squared(*q));
            }
        }
        want /= b.samples.len() as f64;
        let l = stage.step(&b).unwrap();
        println!(
            "step {step}: rigid prior {:.6e}, by Eq. 2 written out {want:.6e}",
            l.rigid
        );
        assert!(want > 0.0, "step {step}: the network moved no rigid vertex");
        assert!(
            (f64::from(l.rigid) - want).abs() <= 1e-3 * want,
            "step {step}: rigid prior {} against {want} (difference {})",
            l.rigid,
            f64::from(l.rigid) - want
        );
    }
}

/// The frozen EGNet of the later stages (`StageEg::untracked`) gives the tracked network's A
/// and T exactly, and none of its parameters is tracked: before, every `light` and `delta` step
/// evaluated EGNet with tracked parameters, leaving autodiff nodes that no backward consumed
/// and that burn swept at every later backward (step time grew with the step count).
#[test]
fn regression_frozen_egnet_registers_no_autodiff_nodes() {
    let dev = device();
    let s = scene();
    let b = batch(&s);
    let mut stage = StageEg::new(s.character.clone(), config(), &dev).unwrap();
    for _ in 0..3 {
        stage.step(&b).unwrap();
    }
    let (a, t) = stage.predict(&b.samples).unwrap();
    let tracked = stage.tracked_parameters();
    assert!(tracked > 0, "a training EGNet has tracked parameters");
    let frozen = stage.untracked();
    assert_eq!(
        frozen.tracked_parameters(),
        0,
        "of {tracked}, some are still tracked"
    );
    let (fa, ft) = frozen.predict(&b.samples).unwrap();
    for (name, x, y) in [("A", a, fa), ("T", t, ft)] {
        let (x, y) = (
            x.into_data().try_to_vec::<f32>().unwrap(),
            y.into_data().try_to_vec::<f32>().unwrap(),
        );
        for (i, (p, q)) in x.iter().zip(&y).enumerate() {
            assert!(
                p.to_bits() == q.to_bits(),
                "{name}[{i}]: tracked {p} vs frozen {q}"
            );
        }
    }
}
