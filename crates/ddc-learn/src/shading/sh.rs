//! Second-order real spherical harmonics lighting (Eq. 12, unlabelled).

use super::{const_f32, PixelSet};
use burn::tensor::{Device, Tensor};

pub use ddc_render::sh::{SH_C0, SH_C1, SH_C2, SH_C3, SH_C4};

/// Quadratic features of unit normals `n: [P, 3]`: `[P, 13]` =
/// `(1, x, y, z, n_a n_b for a, b in x, y, z)` (the outer product row-major). Every SH basis
/// function of order ≤ 2 is a linear map of them ([`basis_matrix`]).
fn features(n: Tensor<2>) -> Tensor<2> {
    let [p, _] = n.dims();
    let outer = (n.clone().reshape([p, 3, 1]) * n.clone().reshape([p, 1, 3])).reshape([p, 9]);
    Tensor::cat(vec![Tensor::ones([p, 1], &n.device()), n, outer], 1)
}

/// The constant `[13, 9]` matrix taking [`features`] to the SH basis.
fn basis_matrix(device: &Device) -> Tensor<2> {
    // The one table of SH constants: ddc-render's.
    let m = ddc_render::sh::SH_QUADRATIC_TO_BASIS
        .as_flattened()
        .to_vec();
    const_f32(m, [13, 9], device)
}

/// The 9 real SH basis functions of unit normals `n: [P, 3]`: `[P, 9]`, in the order
/// `Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22` =
/// `C0, C1 y, C1 z, C1 x, C2 xy, C2 yz, C3 (3z² − 1), C2 xz, C4 (x² − y²)`
/// (the order and constants of [`ddc_render::sh`]).
pub fn sh_basis(n: Tensor<2>) -> Tensor<2> {
    let device = n.device();
    features(n).matmul(basis_matrix(&device))
}

/// Irradiance `i_{c,u} = Σ_j l_{c,j} SH_j(n_{c,u})` (Eq. 12, unlabelled) at the covered pixels: `[P, 3]`.
///
/// `normal: [P, 3]` unit normals, `lighting: [V, 27]` with coefficient `j` of colour channel
/// `c` at column `3 j + c` (the paper's `l_c ∈ R^{9×3}`, row-major); each pixel uses the
/// lighting of its view.
pub fn sh_irradiance(normal: Tensor<2>, lighting: Tensor<2>, pixels: &PixelSet) -> Tensor<2> {
    let [p, _] = normal.dims();
    let device = normal.device();
    let f = features(normal);
    let m = basis_matrix(&device);
    let off = pixels.view_offsets();
    // Pixels are grouped by view, so each view is one [P_v, 13] × [13, 3] product with the
    // view's basis-times-lighting matrix: a handful of large operations instead of a gather
    // of 27 coefficients per pixel (and its scatter in the backward).
    let parts: Vec<Tensor<2>> = (0..pixels.view_count())
        .filter(|&v| off[v + 1] > off[v])
        .map(|v| {
            let l = lighting.clone().slice([v..v + 1, 0..27]).reshape([9, 3]);
            f.clone()
                .slice([off[v]..off[v + 1], 0..13])
                .matmul(m.clone().matmul(l))
        })
        .collect();
    if parts.is_empty() {
        return Tensor::zeros([p, 3], &device);
    }
    Tensor::cat(parts, 0)
}

/// The identity lighting `I_sh` (Eq. 18, `eq:lossTexture`): irradiance 1 in every channel for every normal,
/// `[V, 27]` (only `l_0 = 1 / C0` is nonzero).
pub fn identity_lighting(views: usize, device: &Device) -> Tensor<2> {
    let mut v = vec![0.0f32; views * 27];
    for row in v.chunks_mut(27) {
        row[..3].fill(ddc_render::sh::SH_IDENTITY_L0);
    }
    const_f32(v, [views, 27], device)
}
