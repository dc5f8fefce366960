//! The texture metrics of one view: a texture (the static one, or TexNet's) rendered on a
//! geometry with a lighting, against the captured image (MSE over the union and over the
//! intersection of the silhouettes, SSIM with everything outside the union black in both
//! images, PSNR of the union MSE).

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
    Some(vec![ShLighting::mean_of(table)?; n])
}

/// The texture metrics of one view ([`texture_error`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TextureScores {
    /// MSE (0–255) over the union of the rendered and the image silhouette.
    pub mse: f64,
    /// MSE (0–255) over their intersection; `None` when they do not overlap.
    pub mse_inner: Option<f64>,
    /// SSIM, outside the union black in both images.
    pub ssim: f64,
    /// `10 log10(255² / mse)` dB; `None` for a perfect match.
    pub psnr: Option<f64>,
}

/// The texture metrics ([`TextureScores`]) of `texture` on `verts: [N]` (rasterized into
/// `raster`) shaded with `light` against the view's image.
pub(crate) fn texture_error(
    camera: &Camera,
    character: &Character,
    verts: &[Vec3],
    raster: &ddc_render::Raster,
    texture: &RgbImage,
    light: &ShLighting,
    view: &View,
) -> Result<TextureScores, EvalError> {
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
    let combine = |f: fn(bool, bool) -> bool| Mask {
        width: view.mask.width,
        height: view.mask.height,
        data: (shaded.mask.data.iter().zip(&view.mask.data))
            .map(|(&a, &b)| f(a, b))
            .collect(),
    };
    let union = combine(|a, b| a || b);
    let inner = combine(|a, b| a && b);
    let e = mse(&shaded.rgb, &view.image, Some(&union))?;
    let mse_inner = (inner.count() > 0)
        .then(|| mse(&shaded.rgb, &view.image, Some(&inner)))
        .transpose()?;
    let masked = |img: &RgbImage| RgbImage {
        width: img.width,
        height: img.height,
        data: (img.data.iter().zip(&union.data))
            .map(|(&p, &u)| if u { p } else { [0.0; 3] })
            .collect(),
    };
    let s = ssim(&masked(&shaded.rgb), &masked(&view.image))?;
    Ok(TextureScores {
        mse: e,
        mse_inner,
        ssim: s,
        psnr: (e > 0.0).then(|| 10.0 * (255.0f64 * 255.0 / e).log10()),
    })
}
