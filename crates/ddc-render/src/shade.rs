//! Lambertian shading with SH lighting (Eq. 10–12: `eq:renderingfunction` and two unlabelled
//! equations of `sec:lighting`) and supersampled image synthesis.
//!
//! `pixel = albedo · E(n)` per channel ([`crate::sh`]), where the albedo comes from a
//! texture (bilinear, uv bottom-left, see [`crate::texture::sample_texture`]), per-vertex
//! colours or a constant, and `n` is the interpolated, renormalised per-vertex normal. Both
//! sides of a face shade with the same normal (no flipping). Values are not clamped;
//! [`crate::io::write_rgb_png`] clamps to `[0, 1]` when saving.

use crate::camera::rotation;
use crate::image::{GrayImage, Image, Mask, RgbImage};
use crate::raster::{rasterize, Raster, RasterOptions, BACKGROUND};
use crate::sh::ShLighting;
use crate::texture::sample_texture;
use ddc_core::Camera;
use glam::{Mat3, Vec2, Vec3};
use rayon::prelude::*;

/// Where the albedo of a surface point comes from.
#[derive(Debug, Clone, Copy)]
pub enum Albedo<'a> {
    /// One colour everywhere (linear RGB in `[0, 1]`).
    Constant([f32; 3]),
    /// Per-vertex colours `[N]`, interpolated.
    Vertex(&'a [Vec3]),
    /// A texture sampled at interpolated per-corner uvs (`face_uvs: [F]` into `uvs: [U]`).
    Texture {
        /// Texture coordinates `[U]`, (0,0) bottom-left.
        uvs: &'a [Vec2],
        /// Per-corner uv indices `[F]`.
        face_uvs: &'a [[u32; 3]],
        /// The texture image.
        texture: &'a RgbImage,
    },
}

/// The geometry and material to draw: positions `[N]` (world, metres), faces `[F]`,
/// per-vertex normals `[N]` (world frame; e.g. [`ddc_core::Mesh::vertex_normals`] of the
/// posed positions) and the albedo.
#[derive(Debug, Clone, Copy)]
pub struct Surface<'a> {
    /// Vertex positions `[N]`.
    pub positions: &'a [Vec3],
    /// Triangles `[F]`.
    pub faces: &'a [[u32; 3]],
    /// Per-vertex normals `[N]`, world frame.
    pub normals: &'a [Vec3],
    /// Albedo source.
    pub albedo: Albedo<'a>,
}

impl<'a> Surface<'a> {
    /// The surface of `mesh` with its own normals (`mesh.normals`, which must be filled —
    /// e.g. with [`ddc_core::Mesh::vertex_normals`]) and the best albedo it has: `texture`
    /// at the mesh's uvs when both exist, else its vertex colours, else mid grey.
    pub fn of_mesh(mesh: &'a ddc_core::Mesh, texture: Option<&'a RgbImage>) -> Surface<'a> {
        let albedo = match texture {
            Some(texture) if mesh.has_uvs() => Albedo::Texture {
                uvs: &mesh.uvs,
                face_uvs: &mesh.face_uvs,
                texture,
            },
            _ if mesh.colors.len() == mesh.positions.len() && !mesh.colors.is_empty() => {
                Albedo::Vertex(&mesh.colors)
            }
            _ => Albedo::Constant([0.5; 3]),
        };
        Surface {
            positions: &mesh.positions,
            faces: &mesh.faces,
            normals: &mesh.normals,
            albedo,
        }
    }
}

/// The frame the SH lighting is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NormalSpace {
    /// Normals as given (world frame): one lighting is valid for every camera.
    #[default]
    World,
    /// Normals rotated into the camera frame (x right, y down, z forward) first.
    Camera,
}

/// Options of [`shade`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadeOptions {
    /// Colour of uncovered pixels; default black.
    pub background: [f32; 3],
    /// Frame of the normals fed to the SH basis; default [`NormalSpace::World`].
    pub normal_space: NormalSpace,
}

impl Default for ShadeOptions {
    fn default() -> Self {
        ShadeOptions {
            background: [0.0; 3],
            normal_space: NormalSpace::World,
        }
    }
}

/// A shaded image with its silhouette.
#[derive(Debug, Clone, PartialEq)]
pub struct Shaded {
    /// Colours `[H * W]`, unclamped, background where uncovered.
    pub rgb: RgbImage,
    /// `true` where covered (for supersampled renders: coverage ≥ 0.5).
    pub mask: Mask,
    /// Covered fraction of each pixel in `[0, 1]` (0 or 1 without supersampling).
    pub coverage: GrayImage,
}

/// Shades `raster` (made from `surface` and `camera`) with `light`; see the module docs.
/// Faces or vertices missing from the attribute arrays shade as black; an inconsistent
/// raster ([`Raster::is_consistent`]) gives an empty image; never panics.
pub fn shade(
    raster: &Raster,
    camera: &Camera,
    surface: &Surface,
    light: &ShLighting,
    opts: &ShadeOptions,
) -> Shaded {
    if !raster.is_consistent() {
        // A hand-made raster with mismatched buffers: draw nothing rather than panic.
        let mask = Mask::new(raster.width, raster.height, false);
        return Shaded {
            rgb: Image::new(raster.width, raster.height, opts.background),
            coverage: mask.map(|_| 0.0),
            mask,
        };
    }
    let rot = match opts.normal_space {
        NormalSpace::World => Mat3::IDENTITY,
        NormalSpace::Camera => rotation(camera),
    };
    let w = raster.width.max(1) as usize;
    let mut rgb = vec![opts.background; raster.tri_id.len()];
    rgb.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let tri = raster.tri_id[i];
            if tri != BACKGROUND {
                *px = shade_fragment(surface, light, rot, tri, raster.bary[i]);
            }
        }
    });
    let mask = raster.mask();
    let coverage = mask.map(|&m| m as u8 as f32);
    Shaded {
        rgb: Image {
            width: raster.width,
            height: raster.height,
            data: rgb,
        },
        mask,
        coverage,
    }
}

/// Colour of one fragment: albedo · E(n).
fn shade_fragment(s: &Surface, light: &ShLighting, rot: Mat3, tri: u32, b: [f32; 3]) -> [f32; 3] {
    let Some(face) = s.faces.get(tri as usize) else {
        return [0.0; 3];
    };
    let lerp3 = |v: &[Vec3]| -> Option<Vec3> {
        let a = v.get(face[0] as usize)?;
        let bb = v.get(face[1] as usize)?;
        let c = v.get(face[2] as usize)?;
        Some(*a * b[0] + *bb * b[1] + *c * b[2])
    };
    let albedo = match s.albedo {
        Albedo::Constant(c) => Some(c),
        Albedo::Vertex(colors) => lerp3(colors).map(|c| c.to_array()),
        Albedo::Texture {
            uvs,
            face_uvs,
            texture,
        } => face_uvs.get(tri as usize).and_then(|fu| {
            let t = [
                uvs.get(fu[0] as usize)?,
                uvs.get(fu[1] as usize)?,
                uvs.get(fu[2] as usize)?,
            ];
            Some(sample_texture(
                texture,
                *t[0] * b[0] + *t[1] * b[1] + *t[2] * b[2],
            ))
        }),
    };
    let (Some(albedo), Some(n)) = (albedo, lerp3(s.normals)) else {
        return [0.0; 3];
    };
    let e = light.irradiance(rot * n);
    [albedo[0] * e[0], albedo[1] * e[1], albedo[2] * e[2]]
}

/// Options of [`render_rgb`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Supersampling factor `s ≥ 1`: render at `s·W × s·H` and box-filter `s × s` blocks
    /// down (0 is treated as 1). Default 1.
    pub supersample: u32,
    /// Rasterizer options.
    pub raster: RasterOptions,
    /// Shading options.
    pub shade: ShadeOptions,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            supersample: 1,
            raster: RasterOptions::default(),
            shade: ShadeOptions::default(),
        }
    }
}

/// Rasterises and shades `surface` into `camera`'s image with `s×s` supersampled
/// anti-aliasing: colours are the mean of the subsamples (background included), coverage is
/// the covered fraction, and the mask is `coverage ≥ 0.5`.
pub fn render_rgb(
    camera: &Camera,
    surface: &Surface,
    light: &ShLighting,
    opts: &RenderOptions,
) -> Shaded {
    let s = opts.supersample.max(1);
    let big = crate::camera::supersampled(camera, s);
    let raster = rasterize(&big, surface.positions, surface.faces, &opts.raster);
    let hi = shade(&raster, &big, surface, light, &opts.shade);
    if s == 1 {
        return hi;
    }
    downsample(&hi, s, camera.width, camera.height)
}

/// Box filter of `s × s` blocks of a supersampled render.
fn downsample(hi: &Shaded, s: u32, w: u32, h: u32) -> Shaded {
    let (s, wu, hw) = (s as usize, w as usize, hi.rgb.width as usize);
    let inv = 1.0 / (s * s) as f32;
    let mut rgb = vec![[0.0f32; 3]; wu * h as usize];
    let mut cov = vec![0.0f32; wu * h as usize];
    rgb.par_chunks_mut(wu.max(1))
        .zip(cov.par_chunks_mut(wu.max(1)))
        .enumerate()
        .for_each(|(y, (row, crow))| {
            for x in 0..wu {
                let (mut acc, mut c) = ([0.0f32; 3], 0.0f32);
                for dy in 0..s {
                    let base = (y * s + dy) * hw + x * s;
                    for dx in 0..s {
                        let p = hi.rgb.data[base + dx];
                        acc = [acc[0] + p[0], acc[1] + p[1], acc[2] + p[2]];
                        c += hi.coverage.data[base + dx];
                    }
                }
                row[x] = acc.map(|v| v * inv);
                crow[x] = c * inv;
            }
        });
    let coverage = Image {
        width: w,
        height: h,
        data: cov,
    };
    Shaded {
        mask: coverage.map(|&c| c >= 0.5),
        rgb: Image {
            width: w,
            height: h,
            data: rgb,
        },
        coverage,
    }
}
