//! The per-bone solve: the DOFs of one bone's joint chain that best reproduce a wanted world
//! rotation, by damped Gauss–Newton on the rotation error vector (f64).

use glam::{DQuat, DVec3};

/// One joint of a bone's chain: its axis and the DOFs that drive it.
#[derive(Debug, Clone)]
pub(crate) struct ChainJoint {
    /// Unit axis (joint frame); `None` for a prismatic joint (no rotation).
    pub axis: Option<DVec3>,
    /// `(dof, weight)` pairs.
    pub drivers: Vec<(usize, f64)>,
}

/// Rotation of the chain `Π R(axis_j, θ_j)` for DOF values `x`.
pub(crate) fn chain_rotation(chain: &[ChainJoint], x: &[f64]) -> DQuat {
    let mut q = DQuat::IDENTITY;
    for j in chain {
        if let Some(axis) = j.axis {
            let theta: f64 = j.drivers.iter().map(|&(d, w)| w * x[d]).sum();
            q *= DQuat::from_axis_angle(axis, theta);
        }
    }
    q
}

/// Rotation error vector (axis · angle) of `q` against `want`, angle in [0, π].
pub(crate) fn rotation_error(q: DQuat, want: DQuat) -> DVec3 {
    let mut d = want.inverse() * q;
    if d.w < 0.0 {
        d = -d;
    }
    let v = DVec3::new(d.x, d.y, d.z);
    let s = v.length();
    if s < 1e-12 {
        return v * 2.0;
    }
    v / s * (2.0 * s.atan2(d.w))
}

/// Solves `k × k` `a · x = b` in place by Gaussian elimination with partial pivoting; `false`
/// when singular.
pub(crate) fn solve_dense(a: &mut [f64], b: &mut [f64], k: usize) -> bool {
    for c in 0..k {
        let p = (c..k)
            .max_by(|&i, &j| a[i * k + c].abs().total_cmp(&a[j * k + c].abs()))
            .unwrap_or(c);
        if a[p * k + c].abs() < 1e-14 {
            return false;
        }
        if p != c {
            for i in 0..k {
                a.swap(p * k + i, c * k + i);
            }
            b.swap(p, c);
        }
        for r in c + 1..k {
            let f = a[r * k + c] / a[c * k + c];
            for i in c..k {
                a[r * k + i] -= f * a[c * k + i];
            }
            b[r] -= f * b[c];
        }
    }
    for c in (0..k).rev() {
        let mut s = b[c];
        for i in c + 1..k {
            s -= a[c * k + i] * b[i];
        }
        b[c] = s / a[c * k + c];
    }
    true
}

/// Minimises `|residual(x)|²` over the DOFs `free` of `x` (others held), starting at `x`:
/// Levenberg–Marquardt with a central-difference Jacobian. Returns the final `|residual|`.
pub(crate) fn least_squares(
    x: &mut [f64],
    free: &[usize],
    residual: &dyn Fn(&[f64]) -> DVec3,
) -> f64 {
    let k = free.len();
    let mut r = residual(x);
    if k == 0 {
        return r.length();
    }
    let mut lambda = 1e-6;
    let h = 1e-6;
    let mut jac = vec![DVec3::ZERO; k];
    for _ in 0..40 {
        if r.length() < 1e-9 {
            break;
        }
        for (c, &d) in free.iter().enumerate() {
            let keep = x[d];
            x[d] = keep + h;
            let rp = residual(x);
            x[d] = keep - h;
            let rm = residual(x);
            x[d] = keep;
            jac[c] = (rp - rm) / (2.0 * h);
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut a = vec![0.0; k * k];
            let mut b = vec![0.0; k];
            for i in 0..k {
                for j in 0..k {
                    a[i * k + j] = jac[i].dot(jac[j]);
                }
                a[i * k + i] += lambda * (1.0 + a[i * k + i]);
                b[i] = -jac[i].dot(r);
            }
            if !solve_dense(&mut a, &mut b, k) {
                lambda *= 10.0;
                continue;
            }
            let old: Vec<f64> = free.iter().map(|&d| x[d]).collect();
            for (c, &d) in free.iter().enumerate() {
                x[d] += b[c];
            }
            let rn = residual(x);
            if rn.length_squared() < r.length_squared() {
                r = rn;
                lambda = (lambda * 0.3).max(1e-9);
                improved = true;
                break;
            }
            for (c, &d) in free.iter().enumerate() {
                x[d] = old[c];
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    r.length()
}

/// Starting points for a fresh solve of `k` DOFs: every combination of 0, ±π/2 and π
/// (at most 64; above three DOFs only zero).
pub(crate) fn starts(k: usize) -> Vec<Vec<f64>> {
    use std::f64::consts::{FRAC_PI_2, PI};
    let vals = [0.0, FRAC_PI_2, -FRAC_PI_2, PI];
    if k > 3 {
        return vec![vec![0.0; k]];
    }
    let mut out = vec![Vec::new()];
    for _ in 0..k {
        out = out
            .into_iter()
            .flat_map(|v: Vec<f64>| {
                vals.iter().map(move |&a| {
                    let mut w = v.clone();
                    w.push(a);
                    w
                })
            })
            .collect();
    }
    out
}
