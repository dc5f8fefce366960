//! Stage `delta` on a tiny scene: the textured bending cylinder with a displacement bulge
//! around its middle (up to 5 cm outwards) rendered by `ddc-render` (identity lighting) in 3
//! views at 64² and 2 poses; A = T = 0. A few dozen DeltaNet steps must lower the silhouette
//! and the total loss.
//!
//! lr 3e-3 instead of the paper's 1e-4 so that 30 steps show the effect.

// The tensor-character tests' helpers (a bending cylinder with an embedded graph).
mod fold_common;
#[path = "../../ddc-learn/tests/model_common/mod.rs"]
mod model_common;

use ddc_character::{Deformation, Skinning};
use ddc_core::glam::Vec3;
use ddc_learn::losses::SilhouetteImage;
use ddc_render::procedural::orbit_cameras;
use ddc_render::{render_rgb, Albedo, RenderOptions, RgbImage, ShLighting, Surface};
use ddc_train::stages::{
    posed_mesh_features, DeltaBatch, DeltaConfig, DeltaSample, DeltaView, StageDelta, StageError,
};
use model_common::*;

const POSES: [[f32; 3]; 2] = [[0.0, 0.3, 0.25], [0.05, -0.5, -0.3]];

#[test]
fn training_lowers_the_delta_losses_and_checkpoints_round_trip() {
    let dev = device();
    let ch = textured_character(16, 10, 20);
    let tex_f = float_texture(ch.texture.as_ref().unwrap());
    let cameras = orbit_cameras(3, 64, 64, 40f32.to_radians(), Vec3::ZERO, 2.6, 0.5);
    let k = ch.graph.node_count();
    let zero = vec![Vec3::ZERO; k];
    let bulge: Vec<Vec3> = ch
        .mesh
        .positions
        .iter()
        .map(|p| {
            let f = (1.0 - p.y.abs() / 0.3).max(0.0);
            Vec3::new(p.x, 0.0, p.z).normalize_or_zero() * 0.05 * f
        })
        .collect();
    let def = Deformation {
        rotations: &zero,
        translations: &zero,
        displacements: &bulge,
    };
    let mut images: Vec<Vec<RgbImage>> = Vec::new();
    let mut silhouettes: Vec<Vec<SilhouetteImage>> = Vec::new();
    for dofs in &POSES {
        let v = ch
            .pose_deformed(dofs, Vec3::ZERO, &def, Skinning::Dqs)
            .unwrap();
        let normals = ch.mesh.vertex_normals(&v);
        let surface = Surface {
            positions: &v,
            faces: &ch.mesh.faces,
            normals: &normals,
            albedo: Albedo::Texture {
                uvs: &ch.mesh.uvs,
                face_uvs: &ch.mesh.face_uvs,
                texture: &tex_f,
            },
        };
        let shaded: Vec<_> = cameras
            .iter()
            .map(|c| {
                render_rgb(
                    c,
                    &surface,
                    &ShLighting::identity(),
                    &RenderOptions::default(),
                )
            })
            .collect();
        silhouettes.push(
            shaded
                .iter()
                .map(|s| SilhouetteImage::from_mask(&s.mask))
                .collect(),
        );
        images.push(shaded.into_iter().map(|s| s.rgb).collect());
    }
    let samples: Vec<DeltaSample> = POSES
        .iter()
        .map(|d| DeltaSample {
            features: posed_mesh_features(&ch, &[&d[..], &d[..], &d[..]], Skinning::Dqs).unwrap(),
            dofs: d.to_vec(),
            z: Vec3::ZERO,
            a: zero.clone(),
            t: zero.clone(),
        })
        .collect();
    let views = (0..POSES.len())
        .flat_map(|f| {
            let (images, silhouettes) = (&images, &silhouettes);
            cameras.iter().enumerate().map(move |(c, cam)| DeltaView {
                camera_index: c,
                camera: cam,
                sample: f,
                silhouette: &silhouettes[f][c],
                image: &images[f][c],
            })
        })
        .collect();
    let batch = DeltaBatch { samples, views };
    let identity: [f32; 27] = std::array::from_fn(|i| ShLighting::identity().coeffs[i / 3][i % 3]);
    let lighting = vec![identity; 3];
    let config = DeltaConfig {
        learning_rate: 3e-3,
        ..DeltaConfig::default()
    };
    let mut stage = StageDelta::new(ch.clone(), config.clone(), &lighting, &dev).unwrap();
    let mut history = Vec::new();
    for i in 0..30 {
        let l = stage.step(&batch).unwrap();
        if i % 5 == 0 || i == 29 {
            println!(
                "step {i:2}: total {:.3} chroma {:.4} silhouette {:.3} laplacian {:.3e} pixels {}",
                l.total, l.chroma, l.silhouette, l.laplacian, l.pixels
            );
        }
        history.push(l);
    }
    let (first, last) = (history[0], history[29]);
    println!(
        "silhouette first {:.3}, last {:.3}; total first {:.3}, last {:.3}",
        first.silhouette, last.silhouette, first.total, last.total
    );
    assert!(
        last.silhouette < 0.9 * first.silhouette,
        "silhouette did not drop by 10 %: {} → {}",
        first.silhouette,
        last.silhouette
    );
    assert!(
        last.total < first.total,
        "total rose: {} → {}",
        first.total,
        last.total
    );

    let dir = std::env::temp_dir().join(format!("ddc-stages-delta-{}", std::process::id()));
    stage.save(&dir).unwrap();
    let loaded = StageDelta::new(ch.clone(), config.clone(), &lighting, &dev)
        .unwrap()
        .load(&dir)
        .unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(loaded.steps(), 30);
    let (d0, d1) = (
        stage.predict(&batch.samples).unwrap(),
        loaded.predict(&batch.samples).unwrap(),
    );
    let d = values(d0)
        .iter()
        .zip(values(d1))
        .map(|(p, q)| (p - q).abs())
        .fold(0.0f32, f32::max);
    println!("D after reload: max abs diff {d:.3e}");
    assert!(d <= 1e-6, "reloaded DeltaNet differs by {d}");

    // Standardised inputs: kept by the checkpoint, folded into the shipped weights.
    {
        use ddc_sagc::InputStandardisation;
        let raw: Vec<Vec<f32>> = batch.samples.iter().map(|s| s.features.clone()).collect();
        let standard = InputStandardisation::of(&raw, config.net.input).unwrap();
        let mut st = StageDelta::new(ch.clone(), config.clone(), &lighting, &dev).unwrap();
        st.set_input_standardisation(Some(standard.clone()))
            .unwrap();
        for _ in 0..2 {
            st.step(&batch).unwrap();
        }
        let dir = tempfile::tempdir().unwrap();
        st.save(dir.path()).unwrap();
        let back = StageDelta::new(ch.clone(), config.clone(), &lighting, &dev)
            .unwrap()
            .load(dir.path())
            .unwrap();
        assert_eq!(back.input_standardisation(), Some(&standard));
        fold_common::assert_shipped_weights_fold(
            &dir.path().join("deltanet.safetensors"),
            st.net(),
            &standard,
            &raw,
        );
    }

    // Bad inputs.
    let mut bad = batch.clone();
    bad.samples[0].a.pop();
    assert!(matches!(stage.step(&bad), Err(StageError::Batch(_))));
    let mut bad = batch.clone();
    bad.views[0].camera_index = 9;
    assert!(stage.step(&bad).is_err());
    assert!(
        StageDelta::new(tiny_character(8, 4, 6), config, &lighting, &dev).is_err(),
        "no texture"
    );
}
