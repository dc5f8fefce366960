//! Stage `light` on a tiny scene: the textured bending cylinder rendered by `ddc-render`
//! under a known, camera-specific SH lighting (tinted, directional) in 3 views at 64²;
//! starting from the identity lighting, Adam steps must lower the lighting loss.
//!
//! lr 2e-2 instead of the paper's 1e-4 so that 40 steps show the effect.

// The tensor-character tests' helpers (a bending cylinder with an embedded graph).
#[path = "../../ddc-learn/tests/model_common/mod.rs"]
mod model_common;

use ddc_character::{Deformation, Skinning};
use ddc_core::glam::Vec3;
use ddc_render::procedural::orbit_cameras;
use ddc_render::{render_rgb, Albedo, RenderOptions, RgbImage, ShLighting, Surface};
use ddc_train::stages::{LightBatch, LightConfig, LightView, StageError, StageLight};
use model_common::*;

/// The ground-truth lighting of camera `c`: a tint and a directional term.
fn truth(c: usize) -> ShLighting {
    let mut l = ShLighting::identity();
    let tint = [1.15 - 0.1 * c as f32, 0.95, 0.8 + 0.1 * c as f32];
    for (ch, t) in tint.iter().enumerate() {
        l.coeffs[0][ch] *= t;
        l.coeffs[1][ch] = 0.25;
        l.coeffs[3][ch] = -0.15;
    }
    l
}

#[test]
fn fitting_lowers_the_lighting_loss() {
    let dev = device();
    let ch = tiny_character(16, 10, 20);
    let mesh = with_uvs(ch.mesh.clone());
    let tex = texture(32);
    let tex_f: RgbImage = RgbImage {
        width: 32,
        height: 32,
        data: tex
            .pixels()
            .map(|p| p.0.map(|c| c as f32 / 255.0))
            .collect(),
    };
    let cameras = orbit_cameras(3, 64, 64, 40f32.to_radians(), Vec3::ZERO, 2.6, 0.5);
    let k = ch.graph.node_count();
    let zero = vec![Vec3::ZERO; k];
    let def = Deformation {
        rotations: &zero,
        translations: &zero,
        displacements: &[],
    };
    let frames: Vec<Vec<Vec3>> = [[0.0, 0.3, 0.25], [0.05, -0.5, -0.3]]
        .iter()
        .map(|d| {
            ch.pose_deformed(d, Vec3::ZERO, &def, Skinning::Dqs)
                .unwrap()
        })
        .collect();
    let images: Vec<Vec<RgbImage>> = frames
        .iter()
        .map(|v| {
            let normals = mesh.vertex_normals(v);
            let surface = Surface {
                positions: v,
                faces: &mesh.faces,
                normals: &normals,
                albedo: Albedo::Texture {
                    uvs: &mesh.uvs,
                    face_uvs: &mesh.face_uvs,
                    texture: &tex_f,
                },
            };
            cameras
                .iter()
                .enumerate()
                .map(|(c, cam)| render_rgb(cam, &surface, &truth(c), &RenderOptions::default()).rgb)
                .collect()
        })
        .collect();
    let views = (0..2)
        .flat_map(|f| {
            let images = &images;
            cameras.iter().enumerate().map(move |(c, cam)| LightView {
                camera_index: c,
                camera: cam,
                frame: f,
                image: &images[f][c],
            })
        })
        .collect();
    let batch = LightBatch {
        frames: frames.clone(),
        views,
    };
    let config = LightConfig {
        learning_rate: 2e-2,
    };
    let mut stage = StageLight::new(mesh.clone(), &tex, 3, config.clone(), &dev).unwrap();
    let mut losses = Vec::new();
    for i in 0..40 {
        let l = stage.step(&batch).unwrap();
        if i % 10 == 0 || i == 39 {
            println!(
                "step {i:2}: lighting loss {:.4} over {} pixels",
                l.lighting, l.pixels
            );
        }
        assert!(l.pixels > 0);
        losses.push(l.lighting);
    }
    let (first, last) = (losses[0], losses[39]);
    println!(
        "lighting loss first {first:.4}, last {last:.4} ({:.1} %)",
        100.0 * last / first
    );
    assert!(
        last < 0.5 * first,
        "lighting loss did not halve: {first} → {last}"
    );
    let fitted = stage.lighting().unwrap();
    println!(
        "camera 0 DC: fitted {:?}, truth {:?}",
        &fitted[0][..3],
        truth(0).coeffs[0]
    );

    let dir = std::env::temp_dir().join(format!("ddc-stages-light-{}", std::process::id()));
    stage.save(&dir).unwrap();
    let loaded = StageLight::new(mesh.clone(), &tex, 3, config.clone(), &dev)
        .unwrap()
        .load(&dir)
        .unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(loaded.steps(), 40);
    assert_eq!(loaded.lighting().unwrap(), fitted);
    // The restored Adam state gives the same next update.
    let mut resumed = loaded;
    stage.step(&batch).unwrap();
    resumed.step(&batch).unwrap();
    let (a, b) = (stage.lighting().unwrap(), resumed.lighting().unwrap());
    let d = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    println!("after one resumed step: max abs diff {d:.3e}");
    assert!(d <= 1e-6, "resumed lighting differs by {d}");

    // Bad inputs.
    let mut bad = batch.clone();
    bad.views[0].camera_index = 3;
    assert!(matches!(stage.step(&bad), Err(StageError::Batch(_))));
    let mut bad = batch.clone();
    bad.views[1].frame = 5;
    assert!(stage.step(&bad).is_err());
    assert!(
        StageLight::new(ch.mesh.clone(), &tex, 3, config, &dev).is_err(),
        "no uvs"
    );
}
