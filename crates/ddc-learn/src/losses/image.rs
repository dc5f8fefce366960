//! Dense rendering losses: lighting (Eq. 13, `eq:losslight`), chroma (Eq. 16, unlabelled),
//! photometric (Eq. 18, `eq:lossTexture`).
//!
//! All take colour rows `[M, 3]`: either the full image stack of
//! [`crate::shading::Shaded::to_images`] (`M = V · H · W`, the paper's sums over all pixels
//! `u ∈ R`, with the renderer's background 0), or the covered pixels only
//! ([`crate::shading::PixelSet::gather`] of the target). Values are sums, as in the paper;
//! weights and any averaging are the training stage's choice.

use super::{check_rows, LossError};
use burn::tensor::Tensor;
use burn::tensor::{Device, TensorData};

/// BT.601 analogue YUV: `U = 0.492 (B − Y)`, `V = 0.877 (R − Y)` with
/// `Y = 0.299 R + 0.587 G + 0.114 B`; rows are the U and V coefficients of (R, G, B).
pub const BT601_UV: [[f32; 3]; 2] = [
    [-0.147_108, -0.288_804, 0.435_912],
    [0.614_777, -0.514_799, -0.099_978],
];

/// The chroma transform `g` of the chroma loss: RGB rows `[M, 3]` → UV rows `[M, 2]`
/// ([`BT601_UV`]).
pub fn rgb_to_uv(rgb: Tensor<2>) -> Tensor<2> {
    let device = rgb.device();
    rgb.matmul(uv_matrix_t(&device))
}

fn uv_matrix_t(device: &Device) -> Tensor<2> {
    let m = BT601_UV;
    let t = vec![m[0][0], m[1][0], m[0][1], m[1][1], m[0][2], m[1][2]];
    Tensor::from_data(TensorData::new(t, [3, 2]), device)
}

/// Lighting loss (Eq. 13, `eq:losslight`): `Σ_u ‖Φ_u − I_u‖²` over rows `[M, 3]`; a scalar
/// `[1]`.
pub fn lighting_loss(rendered: Tensor<2>, target: Tensor<2>) -> Result<Tensor<1>, LossError> {
    check_rows("lighting target", &rendered, &target)?;
    Ok((rendered - target).square().sum())
}

/// Chroma loss (Eq. 16, unlabelled, Sec. 3.5.2): `Σ_u ‖g(Φ_u) − g(I_u)‖²` with
/// `g` = [`rgb_to_uv`], which makes the loss insensitive to shading that only changes brightness
/// (self-shadows the renderer does not model). Rows `[M, 3]`; a scalar `[1]`.
pub fn chroma_loss(rendered: Tensor<2>, target: Tensor<2>) -> Result<Tensor<1>, LossError> {
    check_rows("chroma target", &rendered, &target)?;
    // g is linear, so g(Φ) − g(I) = g(Φ − I): one matmul instead of two.
    Ok(rgb_to_uv(rendered - target).square().sum())
}

/// Photometric loss (Eq. 18, `eq:lossTexture`): `Σ_u |F̂_u (Φ_u − I_u)|`, the L1 norm over
/// channels, with the eroded foreground mask `mask: [M, 1]` in {0, 1} (see [`erode_mask`]). A
/// scalar `[1]`.
pub fn photometric_loss(
    rendered: Tensor<2>,
    target: Tensor<2>,
    mask: Tensor<2>,
) -> Result<Tensor<1>, LossError> {
    check_rows("photometric target", &rendered, &target)?;
    let [m, _] = rendered.dims();
    if mask.dims() != [m, 1] {
        return Err(LossError::Shape {
            what: "photometric mask",
            expected: vec![m, 1],
            got: mask.dims().to_vec(),
        });
    }
    Ok(((rendered - target) * mask).abs().sum())
}

/// Erodes a row-major foreground mask `[H · W]` by a disc of `radius` pixels: a pixel stays
/// foreground only if every pixel within the disc is foreground (outside the image counts as
/// background). The paper erodes so that background colours near a misaligned silhouette are
/// not baked into the dynamic texture.
pub fn erode_mask(
    mask: &[bool],
    width: usize,
    height: usize,
    radius: usize,
) -> Result<Vec<bool>, LossError> {
    if mask.len() != width * height {
        return Err(LossError::Shape {
            what: "mask pixels",
            expected: vec![width * height],
            got: vec![mask.len()],
        });
    }
    let r = radius as isize;
    let offsets: Vec<(isize, isize)> = (-r..=r)
        .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
        .filter(|(dx, dy)| dx * dx + dy * dy <= r * r)
        .collect();
    let (w, h) = (width as isize, height as isize);
    let out = (0..height * width)
        .map(|i| {
            let (x, y) = ((i % width) as isize, (i / width) as isize);
            mask[i]
                && offsets.iter().all(|&(dx, dy)| {
                    let (u, v) = (x + dx, y + dy);
                    u >= 0 && v >= 0 && u < w && v < h && mask[(v * w + u) as usize]
                })
        })
        .collect();
    Ok(out)
}
