//! Bilinear sampling of textures (uv space) and of float images (pixel space).

use crate::image::{GrayImage, RgbImage};
use glam::Vec2;

/// Samples `texture` bilinearly at `uv`, with uv `(0, 0)` at the **bottom-left** of the image
/// as in OBJ/OpenGL and [`ddc_core::Mesh::uvs`]: since image rows run top to bottom, the
/// continuous pixel position is `x = u·W − 0.5`, `y = (1 − v)·H − 0.5` (texel centres at
/// integer + 0.5). Clamps to the edge texels outside `[0, 1]²`; an empty texture or a
/// non-finite uv samples black.
pub fn sample_texture(texture: &RgbImage, uv: Vec2) -> [f32; 3] {
    if texture.data.len() != texture.pixel_count() || texture.data.is_empty() || !uv.is_finite() {
        return [0.0; 3];
    }
    let x = uv.x * texture.width as f32 - 0.5;
    let y = (1.0 - uv.y) * texture.height as f32 - 0.5;
    let (i0, j0, i1, j1, fx, fy) = taps(x, y, texture.width, texture.height);
    let w = texture.width as usize;
    let at = |i: usize, j: usize| texture.data[j * w + i];
    let (a, b, c, d) = (at(i0, j0), at(i1, j0), at(i0, j1), at(i1, j1));
    std::array::from_fn(|k| {
        let top = a[k] + (b[k] - a[k]) * fx;
        let bot = c[k] + (d[k] - c[k]) * fx;
        top + (bot - top) * fy
    })
}

/// Samples `image` bilinearly at continuous pixel coordinates `(x, y)` (pixel centres at
/// integer + 0.5, the convention of [`ddc_core::Camera::project`]), clamping to the border.
/// Returns `+inf` for an empty image or a non-finite position.
pub fn sample_gray(image: &GrayImage, x: f32, y: f32) -> f32 {
    if image.data.len() != image.pixel_count()
        || image.data.is_empty()
        || !(x.is_finite() && y.is_finite())
    {
        return f32::INFINITY;
    }
    let (i0, j0, i1, j1, fx, fy) = taps(x - 0.5, y - 0.5, image.width, image.height);
    let w = image.width as usize;
    let at = |i: usize, j: usize| image.data[j * w + i];
    let top = at(i0, j0) + (at(i1, j0) - at(i0, j0)) * fx;
    let bot = at(i0, j1) + (at(i1, j1) - at(i0, j1)) * fx;
    top + (bot - top) * fy
}

/// Clamped integer taps and fractions for position `(x, y)` in texel-centre coordinates.
fn taps(x: f32, y: f32, w: u32, h: u32) -> (usize, usize, usize, usize, f32, f32) {
    let clamp = |v: f32, n: u32| v.clamp(0.0, (n - 1) as f32);
    let (x, y) = (clamp(x, w), clamp(y, h));
    let (i0, j0) = (x.floor() as usize, y.floor() as usize);
    let i1 = (i0 + 1).min(w as usize - 1);
    let j1 = (j0 + 1).min(h as usize - 1);
    (i0, j0, i1, j1, x - i0 as f32, y - j0 as f32)
}
