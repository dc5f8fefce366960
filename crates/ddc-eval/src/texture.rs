//! The static-texture metrics of one view: the character's static texture rendered on a
//! geometry with a lighting, against the captured image (MSE over the union of the
//! silhouettes, SSIM with everything outside that union black in both images).

use crate::error::EvalError;
use ddc_character::Character;
use ddc_core::glam::Vec3;
use ddc_core::Camera;
use ddc_render::metrics::{mse, ssim};
use ddc_render::{shade, Albedo, Mask, RgbImage, ShLighting, ShadeOptions, Surface};
use ddc_train::capture::{Capture, Split, View};

/// The lighting of each camera of an evaluation capture: training cameras their fitted row
/// (the evaluation capture lists them in the training capture's order), held-out cameras the
/// mean of all rows. `None` without a fitted table.
pub(crate) fn split_lighting(
    table: Option<&[[f32; 27]]>,
    capture: &Capture,
    cameras: Split,
) -> Option<Vec<ShLighting>> {
    let table = table.filter(|t| !t.is_empty())?;
    let n = capture.cameras().len();
    if cameras == Split::Train && table.len() == n {
        return Some(table.iter().map(ShLighting::from_flat).collect());
    }
    let mut mean = [0.0f32; 27];
    for row in table {
        for (m, v) in mean.iter_mut().zip(row) {
            *m += v / table.len() as f32;
        }
    }
    Some(vec![ShLighting::from_flat(&mean); n])
}

/// The character's texture with channels in `[0, 1]`.
pub(crate) fn float_texture(t: &image::RgbImage) -> RgbImage {
    ddc_render::Image {
        width: t.width(),
        height: t.height(),
        data: t.pixels().map(|p| p.0.map(|c| c as f32 / 255.0)).collect(),
    }
}

/// MSE (union of silhouettes, 0–255) and SSIM (outside the union black in both) of the static
/// texture on `verts: [N]` (rasterized into `raster`) shaded with `light` against the view's
/// image.
pub(crate) fn texture_error(
    camera: &Camera,
    character: &Character,
    verts: &[Vec3],
    raster: &ddc_render::Raster,
    texture: &RgbImage,
    light: &ShLighting,
    view: &View,
) -> Result<(f64, f64), EvalError> {
    let mesh = &character.mesh;
    let normals = mesh.vertex_normals(verts);
    let surface = Surface {
        positions: verts,
        faces: &mesh.faces,
        normals: &normals,
        albedo: Albedo::Texture {
            uvs: &mesh.uvs,
            face_uvs: &mesh.face_uvs,
            texture,
        },
    };
    let shaded = shade(raster, camera, &surface, light, &ShadeOptions::default());
    let union = Mask {
        width: view.mask.width,
        height: view.mask.height,
        data: (shaded.mask.data.iter().zip(&view.mask.data))
            .map(|(&a, &b)| a || b)
            .collect(),
    };
    let e = mse(&shaded.rgb, &view.image, Some(&union))?;
    let masked = |img: &RgbImage| RgbImage {
        width: img.width,
        height: img.height,
        data: (img.data.iter().zip(&union.data))
            .map(|(&p, &u)| if u { p } else { [0.0; 3] })
            .collect(),
    };
    let s = ssim(&masked(&shaded.rgb), &masked(&view.image))?;
    Ok((e, s))
}
