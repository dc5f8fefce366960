//! Second-order real spherical harmonics lighting (Eq. 12).

use super::{const_f32, PixelSet};
use burn::tensor::{Device, Tensor};

/// `Y_0^0 = 1 / (2 √π)`.
pub const SH_C0: f32 = 0.282_094_8;
/// Band 1: `Y_1^{-1} = C1 y`, `Y_1^0 = C1 z`, `Y_1^1 = C1 x`, `C1 = √(3 / 4π)`.
pub const SH_C1: f32 = 0.488_602_5;
/// Band 2 products: `Y_2^{-2} = C2 x y`, `Y_2^{-1} = C2 y z`, `Y_2^1 = C2 x z`, `C2 = √(15 / 4π)`.
pub const SH_C2: f32 = 1.092_548_4;
/// `Y_2^0 = C3 (3 z² − 1)`, `C3 = √(5 / 16π)`.
pub const SH_C3: f32 = 0.315_391_57;
/// `Y_2^2 = C4 (x² − y²)`, `C4 = √(15 / 16π)`.
pub const SH_C4: f32 = 0.546_274_2;

/// The 9 real SH basis functions of unit normals `n: [P, 3]`: `[P, 9]`, in the order
/// `Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22` =
/// `C0, C1 y, C1 z, C1 x, C2 xy, C2 yz, C3 (3z² − 1), C2 xz, C4 (x² − y²)`.
pub fn sh_basis(n: Tensor<2>) -> Tensor<2> {
    let [p, _] = n.dims();
    let x = n.clone().slice([0..p, 0..1]);
    let y = n.clone().slice([0..p, 1..2]);
    let z = n.slice([0..p, 2..3]);
    Tensor::cat(
        vec![
            x.ones_like() * SH_C0,
            y.clone() * SH_C1,
            z.clone() * SH_C1,
            x.clone() * SH_C1,
            x.clone() * y.clone() * SH_C2,
            y.clone() * z.clone() * SH_C2,
            (z.clone().square() * 3.0 - 1.0) * SH_C3,
            x.clone() * z * SH_C2,
            (x.square() - y.square()) * SH_C4,
        ],
        1,
    )
}

/// Irradiance `i_{c,u} = Σ_j l_{c,j} SH_j(n_{c,u})` (Eq. 12) at the covered pixels: `[P, 3]`.
///
/// `normal: [P, 3]` unit normals, `lighting: [V, 27]` with coefficient `j` of colour channel
/// `c` at column `3 j + c` (the paper's `l_c ∈ R^{9×3}`, row-major); each pixel uses the
/// lighting of its view.
pub fn sh_irradiance(normal: Tensor<2>, lighting: Tensor<2>, pixels: &PixelSet) -> Tensor<2> {
    let [p, _] = normal.dims();
    let basis = sh_basis(normal);
    let off = pixels.view_offsets();
    // Pixels are grouped by view, so each view is one [P_v, 9] × [9, 3] product: cheaper
    // than gathering 27 coefficients per pixel (and scattering them back in the backward).
    let parts: Vec<Tensor<2>> = (0..pixels.view_count())
        .filter(|&v| off[v + 1] > off[v])
        .map(|v| {
            let b = basis.clone().slice([off[v]..off[v + 1], 0..9]);
            let l = lighting.clone().slice([v..v + 1, 0..27]).reshape([9, 3]);
            b.matmul(l)
        })
        .collect();
    if parts.is_empty() {
        return Tensor::zeros([p, 3], &basis.device());
    }
    Tensor::cat(parts, 0)
}

/// The identity lighting `I_sh` (Eq. 18): irradiance 1 in every channel for every normal,
/// `[V, 27]` (only `l_0 = 1 / C0` is nonzero).
pub fn identity_lighting(views: usize, device: &Device) -> Tensor<2> {
    let mut v = vec![0.0f32; views * 27];
    for row in v.chunks_mut(27) {
        row[..3].fill(1.0 / SH_C0);
    }
    const_f32(v, [views, 27], device)
}
