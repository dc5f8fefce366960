//! Barycentrics recomputed on tensors, and what they interpolate (uv, normals).

use super::{const_idx, PixelSet};
use burn::tensor::{Device, IndexingUpdateOp, Tensor};

/// Guards the edge-function denominators: covered pixels belong to triangles of nonzero
/// screen area, but a sliver can round to zero in f32.
const MIN_AREA: f32 = 1e-12;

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
/// The three projected corners of each pixel's triangle give screen-space barycentrics by edge
/// functions at the pixel centre, `λ_i = E_i(p) / E(a, b, c)`; perspective correction divides by
/// the corner depths and renormalises, `b_i = (λ_i / z_i) / Σ_j λ_j / z_j`, which is the
/// barycentric of the 3-D surface point seen through the pixel (the `t_{c,u}` of Eq. 11).
/// Everything after the (constant) triangle choice is differentiable in the vertex positions.
pub fn barycentrics(projected: Tensor<3>, pixels: &PixelSet) -> Tensor<2> {
    let [v, n, _] = projected.dims();
    let c = corners(projected.reshape([v * n, 3]), pixels.corner_proj());
    let p = c.dims()[0];
    let u = c.clone().slice([0..p, 0..3, 0..1]).reshape([p, 3]);
    let w = c.clone().slice([0..p, 0..3, 1..2]).reshape([p, 3]);
    let z = c.slice([0..p, 0..3, 2..3]).reshape([p, 3]);
    let xy = pixels.xy();
    let px = xy.clone().slice([0..p, 0..1]);
    let py = xy.slice([0..p, 1..2]);
    let col = |t: &Tensor<2>, i: usize| t.clone().slice([0..p, i..i + 1]);
    let (ax, bx, cx) = (col(&u, 0), col(&u, 1), col(&u, 2));
    let (ay, by, cy) = (col(&w, 0), col(&w, 1), col(&w, 2));
    // E(q, r, s) = (r - q) × (s - q): twice the signed area of (q, r, s).
    let edge = |qx: Tensor<2>, qy: Tensor<2>, rx: Tensor<2>, ry: Tensor<2>, sx, sy| {
        (rx - qx.clone()) * (sy - qy.clone()) - (ry - qy) * (sx - qx)
    };
    let e0 = edge(
        bx.clone(),
        by.clone(),
        cx.clone(),
        cy.clone(),
        px.clone(),
        py.clone(),
    );
    let e1 = edge(
        cx.clone(),
        cy.clone(),
        ax.clone(),
        ay.clone(),
        px.clone(),
        py.clone(),
    );
    let e2 = edge(ax.clone(), ay.clone(), bx.clone(), by.clone(), px, py);
    let area = edge(ax, ay, bx, by, cx, cy);
    let tiny = area.clone().abs().lower_elem(MIN_AREA);
    let area = area.mask_fill(tiny, MIN_AREA);
    let screen = Tensor::cat(vec![e0, e1, e2], 1) / area;
    let q = screen / z;
    q.clone() / q.sum_dim(1)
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
    let c = verts.clone().select(1, idx.clone()).reshape([b, f, 3, 3]);
    let p0 = c.clone().slice([0..b, 0..f, 0..1, 0..3]);
    let p1 = c.clone().slice([0..b, 0..f, 1..2, 0..3]);
    let p2 = c.slice([0..b, 0..f, 2..3, 0..3]);
    let fnorm = (p1 - p0.clone()).cross(p2 - p0, 3); // [B, F, 1, 3]
    let per_corner = fnorm.repeat_dim(2, 3).reshape([b, 3 * f, 3]);
    let acc = Tensor::zeros([b, n, 3], &verts.device()).select_assign(
        1,
        idx,
        per_corner,
        IndexingUpdateOp::Add,
    );
    normalize3(acc)
}

/// Unit normals at the covered pixels, `normalize(Σ_i b_i n_i)`: `[P, 3]` from vertex normals
/// `[B, N, 3]` and `bary: [P, 3]` (the `n_{c,u}` of Eq. 12, in world coordinates).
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
