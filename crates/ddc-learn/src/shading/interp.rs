//! Barycentrics recomputed on tensors, and what they interpolate (uv, normals).

use super::{const_idx, PixelSet};
use burn::tensor::{Device, Tensor};

/// Guards the barycentric denominator: covered pixels belong to triangles of nonzero screen
/// area, but a sliver can round to zero in f32.
const MIN_DENOM: f32 = 1e-20;

/// Guards normalisation of zero-length normals.
const NORMAL_EPS: f32 = 1e-20;

/// Gathers rows `[3 P]` of `table: [M, C]` and reshapes them to the corners `[P, 3, C]`.
fn corners(table: Tensor<2>, rows: burn::tensor::Tensor<1, burn::tensor::Int>) -> Tensor<3> {
    let c = table.dims()[1];
    let g = table.select(0, rows);
    let p = g.dims()[0] / 3;
    g.reshape([p, 3, c])
}

/// Perspective-correct barycentrics of the covered pixels: `[P, 3]`.
///
/// `projected: [V, N, 3]` holds `(u, v, z)` per view and vertex ([`super::ViewCameras::project`]).
/// The three projected corners `(a, b, c)` of each pixel's triangle give screen-space
/// barycentrics by edge functions at the pixel centre `p`,
/// `λ_0 = E(b, c, p) / E(a, b, c)` and cyclically, with `E(q, r, s) = (r − q) × (s − q)`.
/// Perspective correction divides by the corner depths and renormalises,
/// `b_i = (λ_i / z_i) / Σ_j λ_j / z_j`, the barycentric of the 3-D surface point seen through
/// the pixel (the `t_{c,u}` of Eq. 11, unlabelled). The area `E(a, b, c)` cancels in that
/// ratio, so only the three sub-triangle edge functions are computed. Everything after the
/// (constant) triangle choice is differentiable in the vertex positions. `projected` must have
/// the `V` views and `N` vertices `pixels` was built for ([`super::shade`] checks this).
pub fn barycentrics(projected: Tensor<3>, pixels: &PixelSet) -> Tensor<2> {
    let [v, n, _] = projected.dims();
    let c = corners(projected.reshape([v * n, 3]), pixels.corner_proj());
    let p = c.dims()[0];
    let device = c.device();
    // Corner i's edge function uses the next (q) and previous (r) corners: E(q, r, pixel).
    let next = c.clone().select(1, const_idx(&[1, 2, 0], &device));
    let prev = c.clone().select(1, const_idx(&[2, 0, 1], &device));
    let part = |t: &Tensor<3>, k: usize| t.clone().slice([0..p, 0..3, k..k + 1]);
    let xy = pixels.xy().reshape([p, 1, 2]);
    let (px, py) = (
        xy.clone().slice([0..p, 0..1, 0..1]),
        xy.slice([0..p, 0..1, 1..2]),
    );
    let (qx, qy) = (part(&next, 0), part(&next, 1));
    let e = (part(&prev, 0) - qx.clone()) * (py - qy.clone()) - (part(&prev, 1) - qy) * (px - qx);
    let q = (e / part(&c, 2)).reshape([p, 3]);
    let den = q.clone().sum_dim(1);
    let tiny = den.clone().abs().lower_elem(MIN_DENOM);
    q / den.mask_fill(tiny, MIN_DENOM)
}

/// Texture coordinates at the covered pixels, `Σ_i b_i uv_i`: `[P, 2]` from `bary: [P, 3]`.
pub fn interpolate_uv(bary: Tensor<2>, pixels: &PixelSet) -> Tensor<2> {
    let [p, _] = bary.dims();
    (pixels.corner_uv() * bary.reshape([p, 3, 1]))
        .sum_dim(1)
        .reshape([p, 2])
}

/// Area-weighted unit vertex normals of `verts: [B, N, 3]`: `[B, N, 3]`, differentiable.
///
/// The same rule as [`ddc_core::Mesh::vertex_normals`]: each vertex sums the unnormalised
/// cross products of its faces (counter-clockwise faces give outward normals).
pub fn vertex_normals(verts: Tensor<3>, faces: &[[u32; 3]], device: &Device) -> Tensor<3> {
    let [b, n, _] = verts.dims();
    let f = faces.len();
    let flat: Vec<u32> = faces.iter().flatten().copied().collect();
    let idx = const_idx(&flat, device);
    let c = crate::rows::select(verts.clone(), 1, idx.clone()).reshape([b, f, 3, 3]);
    let p0 = c.clone().slice([0..b, 0..f, 0..1, 0..3]);
    let p1 = c.clone().slice([0..b, 0..f, 1..2, 0..3]);
    let p2 = c.slice([0..b, 0..f, 2..3, 0..3]);
    let fnorm = (p1 - p0.clone()).cross(p2 - p0, 3); // [B, F, 1, 3]
    let per_corner = fnorm.repeat_dim(2, 3).reshape([b, 3 * f, 3]);
    let acc = crate::rows::select_add(
        Tensor::zeros([b, n, 3], &verts.device()),
        1,
        idx,
        per_corner,
    );
    normalize3(acc)
}

/// Unit normals at the covered pixels, `normalize(Σ_i b_i n_i)`: `[P, 3]` from vertex normals
/// `[B, N, 3]` and `bary: [P, 3]` (the `n_{c,u}` of Eq. 12, unlabelled, in world coordinates).
pub fn interpolate_normals(normals: Tensor<3>, bary: Tensor<2>, pixels: &PixelSet) -> Tensor<2> {
    let [b, n, _] = normals.dims();
    let [p, _] = bary.dims();
    let c = corners(normals.reshape([b * n, 3]), pixels.corner_vert());
    let m = (c * bary.reshape([p, 3, 1])).sum_dim(1).reshape([1, p, 3]);
    normalize3(m).reshape([p, 3])
}

/// Normalises the last axis (size 3) of `[B, M, 3]`.
fn normalize3(x: Tensor<3>) -> Tensor<3> {
    let len = (x.clone().square().sum_dim(2) + NORMAL_EPS).sqrt();
    x / len
}
