//! Differentiable shading on burn tensors (paper Sec. 3.4, Eq. 10–12: `eq:renderingfunction`,
//! then the albedo and the SH irradiance, both unlabelled; equation numbers count the numbered
//! equations of the paper's source).
//!
//! Visibility is a constant of each gradient step (the paper fixes it per step): a framework-free
//! rasterizer decides which triangle covers which pixel, [`PixelSet`] records that as constant
//! index tensors, and everything after it is written on tensors so that gradients reach the
//! vertex positions, the texture and the lighting:
//!
//! 1. [`ViewCameras::project`]: world vertices → pixel coordinates and depth per view;
//! 2. [`barycentrics`]: the three projected corners of each covered pixel, screen-space edge
//!    functions and perspective correction;
//! 3. [`interpolate_uv`], [`vertex_normals`], [`interpolate_normals`];
//! 4. [`sample_bilinear`] of the texture (the albedo `a` of Eq. 11, unlabelled);
//! 5. [`sh_irradiance`] with 9 real SH coefficients per channel and camera (Eq. 12, unlabelled);
//! 6. [`shade`]: the pixel colour `Φ = a · i` (Eq. 10, `eq:renderingfunction`), and
//!    [`Shaded::to_images`].
//!
//! Conventions: OpenCV pinhole cameras (x right, y down, z forward), pixel centres at
//! integer + 0.5 (see [`ddc_core::Camera`]); uv (0,0) is the bottom-left corner of a texture
//! whose row 0 is its top row.

mod camera;
mod interp;
mod pixels;
mod sample;
mod sh;

pub use camera::ViewCameras;
pub use interp::{barycentrics, interpolate_normals, interpolate_uv, vertex_normals};
pub use pixels::{PixelSet, ViewRaster};
pub use sample::{sample_bilinear, Texture};
pub use sh::{identity_lighting, sh_basis, sh_irradiance, SH_C0, SH_C1, SH_C2, SH_C3, SH_C4};

use burn::tensor::Device;
use burn::tensor::{Int, Tensor, TensorData};

/// Errors of the shading inputs: wrong sizes or indices out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShadeError {
    /// Two inputs that must agree in size do not.
    #[error("{what}: expected {expected}, got {got}")]
    Size {
        /// The input.
        what: &'static str,
        /// The size it must have.
        expected: usize,
        /// The size it has.
        got: usize,
    },
    /// An index (triangle, vertex, uv, frame, texture) points outside its table.
    #[error("{what}: index {index} out of range (< {len})")]
    Index {
        /// The table indexed.
        what: &'static str,
        /// The index.
        index: usize,
        /// The table's length.
        len: usize,
    },
    /// A camera whose projection is unusable (zero size, singular intrinsics).
    #[error("camera {view}: {why}")]
    Camera {
        /// The view.
        view: usize,
        /// What is wrong with its camera.
        why: &'static str,
    },
}

/// Checks `got == expected`, naming the input in the error.
pub(crate) fn check_size(
    what: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), ShadeError> {
    if expected == got {
        Ok(())
    } else {
        Err(ShadeError::Size {
            what,
            expected,
            got,
        })
    }
}

/// A constant float tensor of `shape` from `values` (row-major).
pub(crate) fn const_f32<const D: usize>(
    values: Vec<f32>,
    shape: [usize; D],
    device: &Device,
) -> Tensor<D> {
    Tensor::from_data(TensorData::new(values, shape), device)
}

/// A constant 1-D index tensor.
pub(crate) fn const_idx(values: &[u32], device: &Device) -> Tensor<1, Int> {
    let v: Vec<i64> = values.iter().map(|&i| i as i64).collect();
    let n = v.len();
    Tensor::from_data(TensorData::new(v, [n]), device)
}

/// All inputs of one differentiable shading pass.
pub struct ShadeInputs<'a> {
    /// Posed vertex positions, world metres: `[B, N, 3]`.
    pub verts: Tensor<3>,
    /// The cameras of the views and the frame each view shows.
    pub cameras: &'a ViewCameras,
    /// The covered pixels of every view (constant for the step).
    pub pixels: &'a PixelSet,
    /// Albedo texture(s); a view `v` reads texture `pixels.texture_of_view[v]`.
    pub texture: &'a Texture,
    /// SH lighting per view, `[V, 27]`: coefficient `j` of channel `c` at `3 j + c` (Eq. 12,
    /// unlabelled).
    pub lighting: Tensor<2>,
}

/// Per-pixel results of [`shade`]; every tensor has one row per covered pixel `P`.
#[derive(Debug, Clone)]
pub struct Shaded {
    /// Perspective-correct barycentrics: `[P, 3]`.
    pub bary: Tensor<2>,
    /// Interpolated texture coordinates: `[P, 2]`.
    pub uv: Tensor<2>,
    /// Interpolated unit world normals `n_{c,u}`: `[P, 3]`.
    pub normal: Tensor<2>,
    /// Albedo `a_{c,u}` sampled from the texture: `[P, 3]`.
    pub albedo: Tensor<2>,
    /// Irradiance `i_{c,u}` (Eq. 12, unlabelled): `[P, 3]`.
    pub irradiance: Tensor<2>,
    /// Colour `Φ_{c,u} = a · i` (Eq. 10, `eq:renderingfunction`): `[P, 3]`.
    pub color: Tensor<2>,
}

impl Shaded {
    /// Scatters the colours into full images, background 0 (the visibility indicator `v` of
    /// Eq. 11, unlabelled): `[V · H · W, 3]`, row `(v · H + y) · W + x`.
    pub fn to_images(&self, pixels: &PixelSet) -> Tensor<2> {
        pixels.scatter(self.color.clone())
    }
}

/// The differentiable renderer Φ (Eq. 10–12: `eq:renderingfunction` and two unlabelled) at the
/// covered pixels of every view.
///
/// Gradients flow to `verts` (through the projected corners, the barycentrics and the normals),
/// to the texture and to `lighting`.
pub fn shade(inputs: ShadeInputs<'_>) -> Result<Shaded, ShadeError> {
    let ShadeInputs {
        verts,
        cameras,
        pixels,
        texture,
        lighting,
    } = inputs;
    let [b, n, _] = verts.dims();
    check_size("verts frames", cameras.frame_count(), b)?;
    check_size("verts per frame", pixels.vertex_count(), n)?;
    check_size("lighting views", cameras.view_count(), lighting.dims()[0])?;
    check_size("lighting coefficients", 27, lighting.dims()[1])?;
    let projected = cameras.project(verts.clone());
    let bary = barycentrics(projected, pixels);
    let uv = interpolate_uv(bary.clone(), pixels);
    let normals = vertex_normals(verts, pixels.faces(), pixels.device());
    let normal = interpolate_normals(normals, bary.clone(), pixels);
    let albedo = texture.sample_uv(uv.clone(), pixels)?;
    let irradiance = sh_irradiance(normal.clone(), lighting, pixels);
    let color = albedo.clone() * irradiance.clone();
    Ok(Shaded {
        bary,
        uv,
        normal,
        albedo,
        irradiance,
        color,
    })
}
