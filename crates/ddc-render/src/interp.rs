//! Interpolation of per-vertex and per-corner attributes over a [`Raster`].
//!
//! All functions use the raster's perspective-correct barycentrics:
//! `value(pixel) = Σ_k bary[k] · attr[face[k]]`. Background pixels (and faces whose indices
//! are out of range for the attribute) get the zero value.

use crate::image::Image;
use crate::raster::{Raster, BACKGROUND};
use glam::{Vec2, Vec3};

/// Interpolates per-vertex `values: [N]` (positions, colours, normals...) over `faces: [F]`:
/// an image of the interpolated values, zero on background.
pub fn interpolate_vertex(raster: &Raster, faces: &[[u32; 3]], values: &[Vec3]) -> Image<Vec3> {
    per_pixel(raster, |tri, b| {
        let f = faces.get(tri as usize)?;
        let v = [
            values.get(f[0] as usize)?,
            values.get(f[1] as usize)?,
            values.get(f[2] as usize)?,
        ];
        Some(*v[0] * b[0] + *v[1] * b[1] + *v[2] * b[2])
    })
}

/// Interpolates per-vertex normals and renormalises them: unit normals, zero on background.
pub fn interpolate_normals(raster: &Raster, faces: &[[u32; 3]], normals: &[Vec3]) -> Image<Vec3> {
    let mut img = interpolate_vertex(raster, faces, normals);
    for n in &mut img.data {
        *n = n.normalize_or_zero();
    }
    img
}

/// Interpolates per-corner texture coordinates (`face_uvs: [F]` indexing `uvs: [U]`, as in
/// [`ddc_core::Mesh`]): zero on background.
pub fn interpolate_uvs(raster: &Raster, face_uvs: &[[u32; 3]], uvs: &[Vec2]) -> Image<Vec2> {
    per_pixel(raster, |tri, b| {
        let f = face_uvs.get(tri as usize)?;
        let t = [
            uvs.get(f[0] as usize)?,
            uvs.get(f[1] as usize)?,
            uvs.get(f[2] as usize)?,
        ];
        Some(*t[0] * b[0] + *t[1] * b[1] + *t[2] * b[2])
    })
}

fn per_pixel<T: Default + Clone>(
    raster: &Raster,
    f: impl Fn(u32, [f32; 3]) -> Option<T>,
) -> Image<T> {
    let data = raster
        .tri_id
        .iter()
        .zip(&raster.bary)
        .map(|(&t, &b)| {
            if t == BACKGROUND {
                T::default()
            } else {
                f(t, b).unwrap_or_default()
            }
        })
        .collect();
    Image {
        width: raster.width,
        height: raster.height,
        data,
    }
}
