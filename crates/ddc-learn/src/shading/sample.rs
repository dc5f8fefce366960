//! Bilinear sampling composed from gathers, differentiable in the image and the coordinates.

use super::{check_size, PixelSet, ShadeError};
use burn::tensor::{Device, Int, Tensor, TensorData};

/// Bilinear samples of an image stack at continuous pixel coordinates: `[Q, C]`.
///
/// * `images: [L · H · W, C]`, layer-major then row-major (row 0 at the top);
/// * `layer: [Q]` (constant) picks the layer of each sample;
/// * `xy: [Q, 2]` in pixel units with pixel centres at integer + 0.5 (so pixel `(x, y)` is
///   read exactly at `(x + 0.5, y + 0.5)`).
///
/// Outside the image the border value is repeated (clamp-to-edge). Why composed rather than
/// `grid_sample_2d`: the layer can differ per sample (views read different textures or
/// distance images) and under autodiff burn composes `grid_sample_2d` from gathers anyway.
/// The cell of each sample is picked from detached coordinates, so the gradient to `xy` is
/// the piecewise-bilinear one (exact inside a cell).
pub fn sample_bilinear(
    images: Tensor<2>,
    width: usize,
    height: usize,
    layer: Tensor<1, Int>,
    xy: Tensor<2>,
) -> Tensor<2> {
    let [q, _] = xy.dims();
    let x = xy.clone().slice([0..q, 0..1]) - 0.5;
    let y = xy.slice([0..q, 1..2]) - 0.5;
    let x0 = x.clone().detach().floor();
    let y0 = y.clone().detach().floor();
    let fx = x - x0.clone();
    let fy = y - y0.clone();
    let (wmax, hmax) = ((width.max(1) - 1) as f32, (height.max(1) - 1) as f32);
    let base = (layer * (width * height) as i64).reshape([q, 1]);
    let row = |yy: Tensor<2>| yy.clamp(0.0, hmax).int() * width as i64;
    let colx = |xx: Tensor<2>| xx.clamp(0.0, wmax).int();
    let (r0, r1) = (row(y0.clone()), row(y0 + 1.0));
    let (c0, c1) = (colx(x0.clone()), colx(x0 + 1.0));
    let tap = |r: Tensor<2, Int>, c: Tensor<2, Int>| {
        images
            .clone()
            .select(0, (base.clone() + r + c).reshape([q]))
    };
    let v00 = tap(r0.clone(), c0.clone());
    let v01 = tap(r0, c1.clone());
    let v10 = tap(r1.clone(), c0);
    let v11 = tap(r1, c1);
    let gx = fx.clone().neg() + 1.0;
    let top = v00 * gx.clone() + v01 * fx.clone();
    let bottom = v10 * gx + v11 * fx;
    top * (fy.clone().neg() + 1.0) + bottom * fy
}

/// Albedo texture layers as rows `[L · S_h · S_w, 3]` for [`sample_bilinear`].
#[derive(Debug, Clone)]
pub struct Texture {
    /// `[L · S_h · S_w, 3]`, layer-major, row 0 = top row (uv v = 1).
    pub rows: Tensor<2>,
    /// Texture width `S_w`.
    pub width: usize,
    /// Texture height `S_h`.
    pub height: usize,
    /// Number of layers `L`.
    pub layers: usize,
}

impl Texture {
    /// From channel-first images `[L, 3, S_h, S_w]` (a network's output), differentiable.
    pub fn from_nchw(images: Tensor<4>) -> Texture {
        let [l, c, h, w] = images.dims();
        Texture {
            rows: images.permute([0, 2, 3, 1]).reshape([l * h * w, c]),
            width: w,
            height: h,
            layers: l,
        }
    }

    /// One layer from an 8-bit image (a static texture), colours scaled to 0–1.
    pub fn from_image(image: &image::RgbImage, device: &Device) -> Result<Texture, ShadeError> {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let rows: Vec<f32> = image
            .pixels()
            .flat_map(|p| p.0)
            .map(|c| c as f32 / 255.0)
            .collect();
        Texture::from_rows(
            Tensor::from_data(TensorData::new(rows, [w * h, 3]), device),
            w,
            h,
        )
    }

    /// From rows `[L · S_h · S_w, 3]`.
    pub fn from_rows(rows: Tensor<2>, width: usize, height: usize) -> Result<Texture, ShadeError> {
        let [m, c] = rows.dims();
        check_size("texture channels", 3, c)?;
        let per = width * height;
        if per == 0 || m % per != 0 {
            return Err(ShadeError::Size {
                what: "texture rows",
                expected: per,
                got: m,
            });
        }
        Ok(Texture {
            rows,
            width,
            height,
            layers: m / per,
        })
    }

    /// Albedo at texture coordinates `uv: [P, 2]` of the covered pixels: `[P, 3]`.
    ///
    /// `u` runs left → right, `v` bottom → top, so the pixel position is `(u S_w, (1 − v) S_h)`.
    pub fn sample_uv(&self, uv: Tensor<2>, pixels: &PixelSet) -> Result<Tensor<2>, ShadeError> {
        for &l in pixels.texture_layers() {
            if l as usize >= self.layers {
                return Err(ShadeError::Index {
                    what: "texture layer",
                    index: l as usize,
                    len: self.layers,
                });
            }
        }
        let [p, _] = uv.dims();
        let u = uv.clone().slice([0..p, 0..1]) * self.width as f32;
        let v = (uv.slice([0..p, 1..2]).neg() + 1.0) * self.height as f32;
        let layer_of_view = super::const_idx(pixels.texture_layers(), pixels.device());
        let layer = layer_of_view.select(0, pixels.view_idx());
        Ok(sample_bilinear(
            self.rows.clone(),
            self.width,
            self.height,
            layer,
            Tensor::cat(vec![u, v], 1),
        ))
    }
}
