//! Stage `tex` on a tiny scene: the textured bending cylinder rendered by `ddc-render` under a
//! lighting the static texture does not have, in 3 views at 64², TexNet at the `tiny`
//! architecture (64²): one step lowers the photometric loss of its batch, and the unlit
//! render of the differentiable path with the static texture passed as the "dynamic" one is
//! the plain renderer's static render, pixel for pixel (catches flipped uvs or a transposed
//! texture layout).

#[path = "../../ddc-learn/tests/model_common/mod.rs"]
mod model_common;

use burn::tensor::{Tensor, TensorData};
use ddc_character::{Deformation, Skinning};
use ddc_core::glam::Vec3;
use ddc_render::procedural::orbit_cameras;
use ddc_render::uvmaps::{input_channels, texnet_input_into, UvAtlas};
use ddc_render::{
    rasterize, render_rgb, shade, Albedo, Mask, RasterOptions, RenderOptions, RgbImage, ShLighting,
    ShadeOptions, Surface,
};
use ddc_texnet::TexNetArch;
use ddc_train::stages::tex::{render_unlit, static_planar};
use ddc_train::stages::{StageTex, TexConfig, TexSample};
use model_common::*;

/// Two bent poses of the cylinder.
fn frames(ch: &ddc_character::Character) -> Vec<Vec<Vec3>> {
    let zero = vec![Vec3::ZERO; ch.graph.node_count()];
    let def = Deformation {
        rotations: &zero,
        translations: &zero,
        displacements: &[],
    };
    [[0.0, 0.3, 0.25], [0.05, -0.5, -0.3]]
        .iter()
        .map(|d| {
            ch.pose_deformed(d, Vec3::ZERO, &def, Skinning::Dqs)
                .unwrap()
        })
        .collect()
}

#[test]
fn static_texture_as_the_dynamic_one_renders_pixel_identical_to_the_static_render() {
    let dev = device();
    let ch = tiny_character(16, 10, 20);
    let mesh = with_uvs(ch.mesh.clone());
    let tex = texture(32);
    let tex_f = float_texture(&tex);
    let cameras = orbit_cameras(3, 64, 48, 40f32.to_radians(), Vec3::ZERO, 2.6, 0.5);
    let poses = frames(&ch);
    let views: Vec<(&ddc_core::Camera, &[Vec3])> = cameras
        .iter()
        .zip(poses.iter().cycle())
        .map(|(c, v)| (c, v.as_slice()))
        .collect();
    let planar = static_planar(&tex, 32);
    let layers: Vec<f32> = (0..views.len()).flat_map(|_| planar.clone()).collect();
    let textures = Tensor::from_data(TensorData::new(layers, [views.len(), 3, 32, 32]), &dev);
    let (pixels, rendered) = render_unlit(&mesh, &views, (64, 48), textures).unwrap();
    let images = values(pixels.scatter(rendered));
    let mut compared = 0;
    for (v, (camera, verts)) in views.iter().enumerate() {
        let raster = rasterize(camera, verts, &mesh.faces, &RasterOptions::default());
        let normals = mesh.vertex_normals(verts);
        let surface = Surface {
            positions: verts,
            faces: &mesh.faces,
            normals: &normals,
            albedo: Albedo::Texture {
                uvs: &mesh.uvs,
                face_uvs: &mesh.face_uvs,
                texture: &tex_f,
            },
        };
        let plain = shade(
            &raster,
            camera,
            &surface,
            &ShLighting::identity(),
            &ShadeOptions::default(),
        );
        for (i, want) in plain.rgb.data.iter().enumerate() {
            let got = &images[3 * (v * 64 * 48 + i)..3 * (v * 64 * 48 + i) + 3];
            for c in 0..3 {
                let (g, w) = (got[c], want[c]);
                assert!(
                    (g - w).abs() < 1e-5 && (g * 255.0).round() == (w * 255.0).round(),
                    "view {v} pixel {i} channel {c}: differentiable {g}, plain {w} (diff {:e})",
                    (g - w).abs()
                );
            }
            compared += plain.mask.data[i] as usize;
        }
    }
    assert!(compared > 300, "{compared} covered pixels compared");
}

#[test]
fn one_tex_step_lowers_its_loss() {
    let dev = device();
    let ch = tiny_character(16, 10, 20);
    let mesh = with_uvs(ch.mesh.clone());
    let tex = texture(32);
    let tex_f = float_texture(&tex);
    let cameras = orbit_cameras(3, 64, 64, 40f32.to_radians(), Vec3::ZERO, 2.6, 0.5);
    let poses = frames(&ch);
    // The images: the static texture under a tinted, directional light (what TexNet, unlit,
    // must learn to bake in).
    let mut light = ShLighting::identity();
    for ch in 0..3 {
        light.coeffs[0][ch] *= [1.2, 0.9, 0.7][ch];
        light.coeffs[1][ch] = 0.3;
    }
    let arch = TexNetArch::tiny();
    let atlas = UvAtlas::new(&mesh.face_uvs, &mesh.uvs, arch.size as u32);
    let mut images: Vec<(RgbImage, Mask)> = Vec::new();
    let mut inputs: Vec<Vec<f32>> = Vec::new();
    for (c, cam) in cameras.iter().enumerate() {
        let verts = &poses[c % 2];
        let normals = mesh.vertex_normals(verts);
        let surface = Surface {
            positions: verts,
            faces: &mesh.faces,
            normals: &normals,
            albedo: Albedo::Texture {
                uvs: &mesh.uvs,
                face_uvs: &mesh.face_uvs,
                texture: &tex_f,
            },
        };
        let shaded = render_rgb(cam, &surface, &light, &RenderOptions::default());
        images.push((shaded.rgb, shaded.mask));
        let mut input = vec![0.0; input_channels(2) * atlas.plane()];
        let window = [normals.as_slice(), &normals, &normals];
        texnet_input_into(
            &atlas,
            &mesh.faces,
            &window,
            verts,
            cam.center(),
            &mut input,
        )
        .unwrap();
        inputs.push(input);
    }
    let samples: Vec<TexSample<'_>> = (0..3)
        .map(|c| TexSample {
            input: &inputs[c],
            vertices: &poses[c % 2],
            camera: &cameras[c],
            image: &images[c].0,
            mask: &images[c].1,
        })
        .collect();
    let config = TexConfig {
        arch,
        learning_rate: 1e-3,
        erosion: 1,
        photometric_weight: 1.0,
        seed: 7,
    };
    let mut stage = StageTex::new(mesh.clone(), &tex, config, &dev).unwrap();
    let before = stage.evaluate(&samples).unwrap();
    let step = stage.step(&samples).unwrap();
    let after = stage.evaluate(&samples).unwrap();
    println!(
        "photometric loss: before {:.5}, step (dropout on) {:.5}, after {:.5} over {} pixels",
        before.photometric, step.photometric, after.photometric, after.pixels
    );
    assert!(before.pixels > 300 && before.pixels == after.pixels);
    assert!(
        before.photometric > 0.01,
        "the light is visible: {before:?}"
    );
    assert!(
        after.photometric < before.photometric,
        "one step did not lower the loss: {} → {}",
        before.photometric,
        after.photometric
    );
    // The untrained TexNet reproduces the static texture: its render is the static one.
    let fresh = StageTex::new(mesh.clone(), &tex, stage.config().clone(), &dev).unwrap();
    let out = ddc_runtime_texture(&fresh, &inputs[0], &tex);
    let want = static_planar(&tex, 64);
    let worst = out
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(
        worst < 2e-3,
        "untrained TexNet differs from T_st by {worst}"
    );
}

/// TexNet's texture for `input` through the plain runtime on the stage's exported weights.
fn ddc_runtime_texture(stage: &StageTex, input: &[f32], tex: &image::RgbImage) -> Vec<f32> {
    let w = stage.plain_weights().unwrap();
    let mut net = ddc_texnet::PlainTexNet::new(w.clone()).unwrap();
    let planar = static_planar(tex, w.arch.size);
    let mut out = vec![0.0; planar.len()];
    net.forward(input, &planar, &mut out).unwrap();
    out
}
