//! Filming one frame: anti-aliased RGB (texture × SH lighting of the camera × fold darkening,
//! plus a Blinn–Phong specular term) and the binary foreground mask, both from ddc-render's
//! rasterizer. The mask is the pixel-centre coverage of the ground-truth mesh at image
//! resolution; the RGB is supersampled and box-filtered.

use crate::cameras::CameraLight;
use ddc_core::{Camera, Mesh};
use ddc_render::raster::{rasterize, RasterOptions, BACKGROUND};
use ddc_render::sh::sh_basis;
use ddc_render::texture::sample_texture;
use glam::{Vec2, Vec3};

/// What is drawn: template topology and uvs, posed positions `[N]`, posed normals `[N]`, and
/// a per-vertex shading factor `[N]` (fold darkening, 1 = none).
pub struct Scene<'a> {
    /// Template topology and uvs.
    pub mesh: &'a Mesh,
    /// Posed positions `[N]`, metres.
    pub positions: &'a [Vec3],
    /// Posed unit normals `[N]`.
    pub normals: &'a [Vec3],
    /// Shading factor per vertex `[N]` (fold darkening).
    pub occlusion: &'a [f32],
    /// Albedo texture.
    pub texture: &'a ddc_render::RgbImage,
}

/// Converts an 8-bit texture into ddc-render's float image.
pub fn float_texture(t: &image::RgbImage) -> ddc_render::RgbImage {
    ddc_render::RgbImage::from_image(t)
}

/// Per-vertex fold darkening of the `garment` vertices at `positions`: vertices lying below
/// the mean of their neighbours (valleys of folds) darken with the depth of the valley.
pub fn fold_occlusion(
    adj: &[Vec<u32>],
    positions: &[Vec3],
    normals: &[Vec3],
    garment: &[bool],
) -> Vec<f32> {
    positions
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            if !garment.get(i).copied().unwrap_or(false) || adj[i].is_empty() {
                return 1.0;
            }
            let mean =
                adj[i].iter().map(|&j| positions[j as usize]).sum::<Vec3>() / adj[i].len() as f32;
            let depth = (mean - p).dot(normals[i]);
            (1.0 - 12.0 * depth.max(0.0)).clamp(0.55, 1.0)
        })
        .collect()
}

/// Renders `scene` into `camera` with `light`, `ss × ss` supersampled. Returns 8-bit RGB and
/// the mask (255 foreground).
pub fn film(
    camera: &Camera,
    scene: &Scene,
    light: &CameraLight,
    ss: u32,
) -> (image::RgbImage, image::GrayImage) {
    let opts = RasterOptions::default();
    let ss = ss.max(1);
    let big = camera.rescaled(camera.width * ss, camera.height * ss);
    let r = rasterize(&big, scene.positions, &scene.mesh.faces, &opts);
    let eye = camera.center();
    let bw = big.width as usize;
    let shade = |i: usize| -> [f32; 3] {
        let tri = r.tri_id[i];
        if tri == BACKGROUND {
            return light.background;
        }
        let b = r.bary[i];
        let f = scene.mesh.faces[tri as usize];
        let lerp = |v: &[Vec3]| {
            v[f[0] as usize] * b[0] + v[f[1] as usize] * b[1] + v[f[2] as usize] * b[2]
        };
        let uv = match scene.mesh.face_uvs.get(tri as usize) {
            Some(fu) => {
                let t = |k: usize| {
                    scene
                        .mesh
                        .uvs
                        .get(fu[k] as usize)
                        .copied()
                        .unwrap_or(Vec2::ZERO)
                };
                t(0) * b[0] + t(1) * b[1] + t(2) * b[2]
            }
            None => Vec2::ZERO,
        };
        let albedo = sample_texture(scene.texture, uv);
        let mut n = lerp(scene.normals).normalize_or(Vec3::Y);
        let p = lerp(scene.positions);
        let view = (eye - p).normalize_or(Vec3::Z);
        // Back faces (inside of the skirt) are lit as seen.
        if n.dot(view) < 0.0 {
            n = -n;
        }
        let occ = scene.occlusion[f[0] as usize] * b[0]
            + scene.occlusion[f[1] as usize] * b[1]
            + scene.occlusion[f[2] as usize] * b[2];
        let y = sh_basis(n);
        let hv = (light.key_dir + view).normalize_or(Vec3::Y);
        let spec = light.specular * n.dot(hv).max(0.0).powf(light.shininess);
        std::array::from_fn(|c| {
            let e: f32 = (0..9).map(|j| light.sh[j][c] * y[j]).sum();
            albedo[c] * e * occ + spec * light.white_balance[c]
        })
    };
    let (w, h) = (camera.width, camera.height);
    let inv = 1.0 / (ss * ss) as f32;
    let rgb = image::RgbImage::from_fn(w, h, |x, y| {
        let mut acc = [0.0f32; 3];
        for dy in 0..ss {
            for dx in 0..ss {
                let i = (y * ss + dy) as usize * bw + (x * ss + dx) as usize;
                let c = shade(i);
                for k in 0..3 {
                    acc[k] += c[k];
                }
            }
        }
        image::Rgb(acc.map(|v| ((v * inv).clamp(0.0, 1.0) * 255.0).round() as u8))
    });
    let m = if ss == 1 {
        r
    } else {
        rasterize(camera, scene.positions, &scene.mesh.faces, &opts)
    };
    let mask = image::GrayImage::from_fn(w, h, |x, y| {
        let covered = m.tri_id[(y * w + x) as usize] != BACKGROUND;
        image::Luma([if covered { 255 } else { 0 }])
    });
    (rgb, mask)
}
