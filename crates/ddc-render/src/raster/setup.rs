//! Triangle setup for homogeneous rasterization (Olano & Greer 1997).
//!
//! Each vertex is taken to homogeneous pixel coordinates `P = K (R p + t)` (so `P.z` is the
//! camera depth). For a triangle with `M = [P_a P_b P_c]`, the pixel `p̃ = (x, y, 1)` has
//! `M⁻¹ p̃ = w`, and `w_i / Σw` are the *perspective-correct* barycentrics of the point where
//! the pixel ray meets the triangle's plane, at camera depth `1 / Σw`. The rows of `adj(M)`
//! (`P_b × P_c`, `P_c × P_a`, `P_a × P_b`) are linear edge functions in `(x, y)`; a pixel is
//! covered (and the hit point is in front of the camera) iff all three have the sign of
//! `det M`. No projection of vertices behind the camera is ever needed, so triangles crossing
//! the near plane need no clipping for coverage, only for their screen bounding box.
//!
//! Watertightness: the edge row of a shared edge is `P_b × P_c` in one triangle and
//! `P_c × P_b` in the other, which are exact negations in IEEE arithmetic; the edge is
//! evaluated as `A·x + (B·y + C)` in both, so the two values are exact negations too, and
//! the tie rule below gives a pixel exactly on the edge to exactly one of the two.

use super::{CullMode, RasterOptions};
use glam::{DVec2, DVec3, Vec3};

/// Per-triangle constants of the inner loop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TriSetup {
    /// Edge rows `(A, B, C)`, sign-normalised so that covered pixels have `A x + B y + C > 0`.
    /// Row `k` is the (unnormalised) barycentric weight of corner `k`.
    pub rows: [[f64; 3]; 3],
    /// Tie rule per edge as a threshold: covered iff `e > thr`, where `thr` is 0 (a zero
    /// edge value is outside) or `−f64::from_bits(1)`, the negative number nearest 0 (so
    /// `e > thr` ⇔ `e ≥ 0`: a zero edge value is inside). One compare instead of three.
    pub thr: [f64; 3],
    /// `1 / |det M|`: `(e0 + e1 + e2) * inv_d` is the inverse camera depth of the hit point.
    pub inv_d: f64,
    /// Inclusive pixel bounding box, already clamped to the image.
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl TriSetup {
    /// The three edge values at pixel centre `(px, py)`. The order of operations must match
    /// the row-incremental form `A * px + r` with `r = B * py + C` used by the band loop.
    #[inline(always)]
    pub fn edges(&self, px: f64, py: f64) -> [f64; 3] {
        let r = &self.rows;
        [
            r[0][0] * px + (r[0][1] * py + r[0][2]),
            r[1][0] * px + (r[1][1] * py + r[1][2]),
            r[2][0] * px + (r[2][1] * py + r[2][2]),
        ]
    }

    /// Inverse depth of the fragment with edge values `e` if the pixel is covered and not
    /// nearer than the near plane (`inv_near = 1 / near`), else `None`.
    #[inline(always)]
    pub fn fragment(&self, e: [f64; 3], inv_near: f64) -> Option<f64> {
        let inside = (e[0] > self.thr[0]) & (e[1] > self.thr[1]) & (e[2] > self.thr[2]);
        let iz = (e[0] + e[1] + e[2]) * self.inv_d;
        if inside && iz <= inv_near && iz > 0.0 {
            Some(iz)
        } else {
            None
        }
    }

    /// Barycentrics from edge values: `e_k / Σe` (perspective-correct, sum 1).
    #[inline(always)]
    pub fn bary(e: [f64; 3]) -> [f32; 3] {
        let s = 1.0 / (e[0] + e[1] + e[2]);
        [(e[0] * s) as f32, (e[1] * s) as f32, (e[2] * s) as f32]
    }
}

/// A vertex in homogeneous pixel coordinates, with its projection (used only when the
/// vertex is in front of the near plane) computed once per vertex rather than per face.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HVert {
    /// `K (R p + t)`.
    pub h: DVec3,
    /// `(h.x / h.z, h.y / h.z)`.
    pub screen: DVec2,
}

/// Homogeneous pixel coordinates `K (R p + t)` of every vertex: `[N]`.
/// Computed in f64: the edge values of grazing (nearly edge-on) triangles are small
/// differences of large terms, and f32 would make their depths wrong by centimetres.
pub(crate) fn homogeneous(camera: &ddc_core::Camera, positions: &[Vec3], out: &mut Vec<HVert>) {
    let k = camera.intrinsic.as_dmat3();
    let m = camera.extrinsic.as_dmat4();
    out.clear();
    out.extend(positions.iter().map(|&p| {
        let h = k * m.transform_point3(p.as_dvec3());
        HVert {
            h,
            screen: DVec2::new(h.x / h.z, h.y / h.z),
        }
    }));
}

/// The tie rule: an antisymmetric predicate of the edge normal `(A, B)`, so that of two
/// triangles sharing an edge from opposite sides exactly one owns the pixels on it.
fn tie_rule(a: f64, b: f64) -> bool {
    a > 0.0 || (a == 0.0 && b > 0.0)
}

/// Sets up face `face` over homogeneous vertices `hp`, or `None` when it is skipped: an index
/// out of range, a non-finite coordinate, degenerate (zero area seen from the camera),
/// culled, entirely nearer than the near plane or outside the image.
pub(crate) fn setup(
    hp: &[HVert],
    face: [u32; 3],
    width: u32,
    height: u32,
    opts: &RasterOptions,
    k_sign: f64,
) -> Option<TriSetup> {
    let va = *hp.get(face[0] as usize)?;
    let vb = *hp.get(face[1] as usize)?;
    let vc = *hp.get(face[2] as usize)?;
    let (pa, pb, pc) = (va.h, vb.h, vc.h);
    if !(pa.is_finite() && pb.is_finite() && pc.is_finite()) {
        return None;
    }
    let near = opts.near as f64;
    if pa.z <= near && pb.z <= near && pc.z <= near {
        return None;
    }
    let ra = pb.cross(pc);
    let rb = pc.cross(pa);
    let rc = pa.cross(pb);
    let det = pa.dot(ra);
    if !det.is_finite() || det == 0.0 {
        return None;
    }
    // det M = det K · (a · ((b−a)×(c−a))) in camera space; the face is front-facing (its
    // counter-clockwise normal points at the camera) when a · n < 0.
    let front = det * k_sign < 0.0;
    match opts.cull {
        CullMode::None => {}
        CullMode::Back if !front => return None,
        CullMode::Front if front => return None,
        _ => {}
    }
    let (x0, y0, x1, y1) = bbox([va, vb, vc], near, width, height)?;
    let s = det.signum();
    let rows = [
        [ra.x * s, ra.y * s, ra.z * s],
        [rb.x * s, rb.y * s, rb.z * s],
        [rc.x * s, rc.y * s, rc.z * s],
    ];
    let thr = rows.map(|r| {
        if tie_rule(r[0], r[1]) {
            -f64::from_bits(1)
        } else {
            0.0
        }
    });
    let inv_d = 1.0 / (det * s);
    if !inv_d.is_finite() {
        return None;
    }
    Some(TriSetup {
        rows,
        thr,
        inv_d,
        x0,
        y0,
        x1,
        y1,
    })
}

/// Inclusive pixel range whose centres may be covered: the screen bounds of the triangle
/// clipped to `z ≥ near` (clipping is linear in homogeneous pixel space because `P.z` is
/// the camera depth), widened by a hair so the exact edge test alone decides at the borders.
fn bbox(v: [HVert; 3], near: f64, width: u32, height: u32) -> Option<(u32, u32, u32, u32)> {
    let mut lo = glam::DVec2::splat(f64::INFINITY);
    let mut hi = glam::DVec2::splat(f64::NEG_INFINITY);
    if v.iter().all(|q| q.h.z > near) {
        // Common case: no clipping, projections precomputed.
        for q in v {
            lo = lo.min(q.screen);
            hi = hi.max(q.screen);
        }
    } else {
        clip_near(v.map(|q| q.h), near, &mut |q: DVec3| {
            let s = DVec2::new(q.x / q.z, q.y / q.z);
            lo = lo.min(s);
            hi = hi.max(s);
        });
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return None;
    }
    const HAIR: f64 = 1e-3;
    let (w, h) = (width as f64, height as f64);
    // Clamp in float first so huge coordinates never overflow the integer conversion; after
    // the clamp, truncation toward zero is floor/ceil for the signs that remain.
    let fx0 = ceil_nonneg((lo.x - 0.5 - HAIR).clamp(0.0, w));
    let fy0 = ceil_nonneg((lo.y - 0.5 - HAIR).clamp(0.0, h));
    let fx1 = floor_ge_m1((hi.x - 0.5 + HAIR).clamp(-1.0, w - 1.0));
    let fy1 = floor_ge_m1((hi.y - 0.5 + HAIR).clamp(-1.0, h - 1.0));
    if fx1 < fx0 || fy1 < fy0 {
        return None;
    }
    Some((fx0 as u32, fy0 as u32, fx1 as u32, fy1 as u32))
}

/// `ceil(v)` for `v ≥ 0` (a cast: `f64::ceil` is a library call on baseline x86-64).
fn ceil_nonneg(v: f64) -> i64 {
    let t = v as i64;
    t + ((t as f64) < v) as i64
}

/// `floor(v)` for `v ≥ −1`.
fn floor_ge_m1(v: f64) -> i64 {
    if v < 0.0 {
        -1
    } else {
        v as i64
    }
}

/// Feeds `add` the vertices of the triangle clipped to `z ≥ near`.
fn clip_near(p: [DVec3; 3], near: f64, add: &mut impl FnMut(DVec3)) {
    for i in 0..3 {
        let (a, b) = (p[i], p[(i + 1) % 3]);
        if a.z > near {
            add(a);
        }
        if (a.z > near) != (b.z > near) {
            let t = (near - a.z) / (b.z - a.z);
            let mut q = a + (b - a) * t;
            q.z = near; // exact depth, so the division is well defined
            add(q);
        }
    }
}
