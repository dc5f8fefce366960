//! Tait–Bryan angles for rotations given to the 1-DOF joint chain.
//!
//! An order `[i, j, k]` means R = R_i(θ₀)·R_j(θ₁)·R_k(θ₂) (intrinsic: a chain of three revolute
//! joints about the local axes i, j, k). The middle angle is gimbal-locked at ±90°, so the
//! importer picks per node the order that keeps it farthest from ±90° over all sampled frames,
//! and picks per frame the one of the two equivalent solutions (and 2π shifts) closest to the
//! previous frame, so angle curves stay continuous.

use glam::{DMat3, DVec3};
use std::f64::consts::{PI, TAU};

/// Axis indices (0 = x, 1 = y, 2 = z) of the three chained rotations.
pub(crate) type Order = [usize; 3];

/// Orders tried, in order of preference on ties.
pub(crate) const ORDERS: [Order; 6] = [
    [0, 1, 2],
    [2, 1, 0],
    [1, 0, 2],
    [0, 2, 1],
    [1, 2, 0],
    [2, 0, 1],
];

fn sign(o: Order) -> f64 {
    if o[1] == (o[0] + 1) % 3 {
        1.0
    } else {
        -1.0
    }
}

/// Element (row r, column c) of a column-major matrix.
fn e(m: &DMat3, r: usize, c: usize) -> f64 {
    m.col(c)[r]
}

fn axis_rot(axis: usize, angle: f64) -> DMat3 {
    DMat3::from_axis_angle(DVec3::AXES[axis], angle)
}

/// R_i(a)·R_j(b)·R_k(c).
#[cfg(test)]
pub(crate) fn compose(o: Order, a: [f64; 3]) -> DMat3 {
    axis_rot(o[0], a[0]) * axis_rot(o[1], a[1]) * axis_rot(o[2], a[2])
}

/// |cos θ₁| of the canonical decomposition: 0 at gimbal lock.
pub(crate) fn margin(m: &DMat3, o: Order) -> f64 {
    let s = (sign(o) * e(m, o[0], o[2])).clamp(-1.0, 1.0);
    (1.0 - s * s).sqrt()
}

/// The decomposition with θ₁ ∈ [-π/2, π/2]. At gimbal lock θ₂ is taken from `c_hint`.
fn canonical(m: &DMat3, o: Order, c_hint: f64) -> [f64; 3] {
    let [i, j, k] = o;
    let s = sign(o);
    let b = (s * e(m, i, k)).clamp(-1.0, 1.0).asin();
    if b.cos() > 1e-9 {
        let a = (-s * e(m, j, k)).atan2(e(m, k, k));
        let c = (-s * e(m, i, j)).atan2(e(m, i, i));
        return [a, b, c];
    }
    // Gimbal lock: only θ₀ ± θ₂ is determined; keep θ₂ and solve R_i(θ₀) = R·R_k(-θ₂)·R_j(-θ₁).
    let r = *m * axis_rot(k, -c_hint) * axis_rot(j, -b);
    let (p, q) = ((i + 1) % 3, (i + 2) % 3);
    let a = (e(&r, q, p) - e(&r, p, q)).atan2(e(&r, p, p) + e(&r, q, q));
    [a, b, c_hint]
}

fn unwrap_to(x: f64, reference: f64) -> f64 {
    x + TAU * ((reference - x) / TAU).round()
}

/// Angles of `m` in order `o`, the solution closest to `prev` (or to zero without one).
pub(crate) fn decompose_near(m: &DMat3, o: Order, prev: Option<[f64; 3]>) -> [f64; 3] {
    let reference = prev.unwrap_or([0.0; 3]);
    let c0 = canonical(m, o, reference[2]);
    let alt = [c0[0] + PI, PI - c0[1], c0[2] + PI];
    let fit = |cand: [f64; 3]| -> ([f64; 3], f64) {
        let v: [f64; 3] = std::array::from_fn(|d| unwrap_to(cand[d], reference[d]));
        let dist = (0..3).map(|d| (v[d] - reference[d]).powi(2)).sum();
        (v, dist)
    };
    let (a, da) = fit(c0);
    let (b, db) = fit(alt);
    if db < da {
        b
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decompositions_recompose_for_all_orders() {
        let angles = [
            [0.3, -0.7, 1.2],
            [2.9, 1.4, -3.0],
            [0.0, std::f64::consts::FRAC_PI_2, 0.5],
            [-1.0, -1.5, 2.0],
        ];
        for o in ORDERS {
            for a in angles {
                let m = compose(o, a);
                let back = decompose_near(&m, o, None);
                let err = (compose(o, back) - m)
                    .to_cols_array()
                    .iter()
                    .fold(0.0f64, |x, v| x.max(v.abs()));
                assert!(
                    err < 1e-6,
                    "order {o:?} angles {a:?} -> {back:?}: error {err}"
                );
            }
        }
    }

    #[test]
    fn continuity_picks_nearby_solution() {
        let o = [0, 1, 2];
        let prev = [3.0, 0.2, -3.1];
        let next = [3.05 - TAU, 0.25, -3.05 + TAU];
        let got = decompose_near(&compose(o, next), o, Some(prev));
        for d in 0..3 {
            assert!(
                (got[d] - prev[d]).abs() < 0.2,
                "axis {d}: {got:?} far from {prev:?}"
            );
        }
    }
}
