//! `ddc bench texture`: textured frames of new poses from new views at the `demo` preset's
//! scale (the studio's demo character, 128² images, TexNet at 256²) — geometry runtime →
//! TexNet → render with the dynamic texture — against the baseline of the same frames rendered
//! with the static texture (geometry and render, no TexNet), in the same process; TexNet's
//! forward pass alone, its multiply-adds, the throughput of its convolutions and the FMA peak
//! measured in the same run.

use std::time::Instant;

use anyhow::{bail, Result};
use ddc_core::glam::Vec3;
use ddc_render::procedural::orbit_cameras;
use ddc_render::{render_rgb, Albedo, RenderOptions, RgbImage, ShLighting, Surface};
use ddc_runtime::{
    GeometryRuntime, IsaLevel, NetSource, RuntimeOptions, TextureRuntime, TexturedRuntime,
};
use ddc_studio::Preset;
use ddc_texnet::{TexNetArch, TexNetWeights};
use serde::{Deserialize, Serialize};

use super::peak::{cpu_model, fma_peak};
use super::serve::{studio_character, studio_networks};

/// What to measure.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TextureBenchConfig {
    /// Character preset (`demo`).
    pub preset: String,
    /// Image side of the rendered frames.
    pub image: u32,
    /// Frames rendered per measurement.
    pub frames: usize,
    /// Measurements (the best is reported).
    pub rounds: usize,
}

impl Default for TextureBenchConfig {
    fn default() -> Self {
        TextureBenchConfig {
            preset: "demo".into(),
            image: 128,
            frames: 24,
            rounds: 3,
        }
    }
}

/// The measured figures.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TextureBench {
    /// The CPU's model name.
    pub cpu: String,
    /// TexNet's instruction set.
    pub isa: String,
    /// Vertices of the character.
    pub vertices: usize,
    /// Rendered image side.
    pub image: u32,
    /// TexNet's texture side S.
    pub texture: usize,
    /// Textured frames per second: geometry → TexNet → render (each frame from a new view).
    pub fps: f64,
    /// The baseline: the same frames with the static texture (geometry → render).
    pub fps_static: f64,
    /// `fps / fps_static`.
    pub ratio_to_static: f64,
    /// TexNet's forward pass alone, ms.
    pub texnet_ms: f64,
    /// TexNet's multiply-adds per forward pass.
    pub texnet_multiply_adds: u64,
    /// TexNet's parameters.
    pub texnet_parameters: usize,
    /// TexNet's arithmetic throughput in its forward pass, GFLOP/s (1 multiply-add = 2 FLOP).
    pub texnet_gflops: f64,
    /// The FMA peak of the machine measured in the same run, GFLOP/s.
    pub fma_peak_gflops: f64,
    /// `texnet_gflops / fma_peak_gflops`.
    pub peak_fraction: f64,
    /// The goal: at least this many textured frames per second.
    pub goal_fps: f64,
    /// `fps ≥ goal_fps`.
    pub meets_goal: bool,
}

/// Frames per second of `render(t)` over `frames` frames, best of `rounds`.
fn best_fps(
    rounds: usize,
    frames: usize,
    mut render: impl FnMut(usize) -> Result<()>,
) -> Result<f64> {
    let mut best = 0f64;
    for r in 0..rounds.max(1) {
        let t0 = Instant::now();
        for t in 0..frames {
            render(r * frames + t)?;
        }
        best = best.max(frames as f64 / t0.elapsed().as_secs_f64().max(1e-9));
    }
    Ok(best)
}

/// Measures textured and static frames of the studio character with random networks.
pub fn bench_texture(config: &TextureBenchConfig) -> Result<TextureBench> {
    let preset = Preset::parse(&config.preset)
        .ok_or_else(|| anyhow::anyhow!("unknown preset {:?}", config.preset))?;
    let arch = match preset {
        Preset::Tiny => TexNetArch::tiny(),
        Preset::Demo => TexNetArch::demo(),
        Preset::Paper => TexNetArch::paper(),
    };
    let (character, motions) = studio_character(preset)?;
    let Some(tex) = character.texture.clone() else {
        bail!("the studio character has no texture");
    };
    let (eg, delta) = studio_networks(&character)?;
    let frames = &motions[0].frames;
    let needed = config.frames * config.rounds.max(1);
    let motion: Vec<Vec<f32>> = (0..needed)
        .map(|t| frames[t % frames.len()].clone())
        .collect();
    let geometry = || {
        GeometryRuntime::new(
            character.clone(),
            NetSource::Weights(&eg),
            Some(NetSource::Weights(&delta)),
            RuntimeOptions::default(),
        )
    };
    let weights = TexNetWeights::random(&arch, 1)?;
    let parameters = weights.tensors().iter().map(|(_, _, v)| v.len()).sum();
    let planar = ddc_render::uvmaps::static_planar(&tex, arch.size);
    let mut textured = TexturedRuntime::new(
        geometry()?,
        TextureRuntime::new(&character.mesh, planar.clone(), &weights)?,
    );
    let cameras = orbit_cameras(
        16,
        config.image,
        config.image,
        40f32.to_radians(),
        Vec3::new(0.0, 0.9, 0.0),
        3.5,
        0.3,
    );
    let options = RenderOptions::default();
    let fps = best_fps(config.rounds, config.frames, |t| {
        textured.render(&motion, t, &cameras[t % cameras.len()], &options)?;
        Ok(())
    })?;

    // The baseline: geometry and render with the static texture.
    let mut runtime = geometry()?;
    let texture = RgbImage::from_image(&tex);
    let mesh = &character.mesh;
    let fps_static = best_fps(config.rounds, config.frames, |t| {
        let verts = runtime.frame(&motion, t)?.to_vec();
        let normals = mesh.vertex_normals(&verts);
        let surface = Surface {
            positions: &verts,
            faces: &mesh.faces,
            normals: &normals,
            albedo: Albedo::Texture {
                uvs: &mesh.uvs,
                face_uvs: &mesh.face_uvs,
                texture: &texture,
            },
        };
        render_rgb(
            &cameras[t % cameras.len()],
            &surface,
            &ShLighting::identity(),
            &options,
        );
        Ok(())
    })?;

    // TexNet alone, on one frame's input.
    let mut alone = TextureRuntime::new(mesh, planar, &weights)?;
    let verts = runtime.frame(&motion, 0)?.to_vec();
    let normals = mesh.vertex_normals(&verts);
    let window = vec![normals.as_slice(); alone.window()];
    let centre = cameras[0].center();
    alone.texture(&window, &verts, centre)?;
    // The forward pass alone: the input maps of that frame are built once, outside the timing.
    let (input, static_planar) = alone.last_input();
    let (input, static_planar) = (input.to_vec(), static_planar.to_vec());
    let mut out = vec![0.0; static_planar.len()];
    let mut texnet_ms = f64::INFINITY;
    for _ in 0..config.rounds.max(1) * 3 {
        let t0 = Instant::now();
        alone.network().forward(&input, &static_planar, &mut out)?;
        texnet_ms = texnet_ms.min(t0.elapsed().as_secs_f64() * 1e3);
    }
    let macs = alone.multiply_adds();
    let texnet_gflops = 2.0 * macs as f64 / (texnet_ms * 1e-3) / 1e9;
    let level = match alone.isa_name() {
        "avx2" => IsaLevel::Avx2,
        _ => IsaLevel::Portable,
    };
    let fma_peak_gflops = 2.0 * fma_peak(level, 2_000_000) / 1e9;
    let goal_fps = 15.0;
    Ok(TextureBench {
        cpu: cpu_model(),
        isa: alone.isa_name().to_string(),
        vertices: mesh.vertex_count(),
        image: config.image,
        texture: arch.size,
        fps,
        fps_static,
        ratio_to_static: fps / fps_static.max(1e-9),
        texnet_ms,
        texnet_multiply_adds: macs,
        texnet_parameters: parameters,
        texnet_gflops,
        fma_peak_gflops,
        peak_fraction: texnet_gflops / fma_peak_gflops.max(1e-9),
        goal_fps,
        meets_goal: fps >= goal_fps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_runs_at_tiny_scale() {
        let r = bench_texture(&TextureBenchConfig {
            preset: "tiny".into(),
            image: 32,
            frames: 2,
            rounds: 1,
        })
        .unwrap();
        assert!(
            r.fps > 0.0 && r.fps_static > 0.0 && r.texnet_ms > 0.0,
            "{r:?}"
        );
        assert_eq!(r.texture, 64);
        assert_eq!(r.texnet_multiply_adds, TexNetArch::tiny().multiply_adds());
        assert!(r.peak_fraction > 0.0 && r.peak_fraction < 1.5, "{r:?}");
    }
}
