//! Three-number encodings of the posed node rotations R_sk in M_eg (paper Sec. 3.3.1).
//!
//! The paper says only "rotation and translation parameters" (6 numbers per node and frame).
//! Two encodings are offered:
//! - [`RotationEncoding::AxisAngle`] (default): the rotation vector ω = angle · axis with
//!   angle ∈ [0, π]. Smooth near the identity, where normalised poses keep most nodes, and
//!   free of gimbal lock; it jumps only at angle π.
//! - [`RotationEncoding::Euler`]: the inverse of [`ddc_character::euler_to_matrix`],
//!   R = Rz(c)·Ry(b)·Rx(a) → (a, b, c), the convention of EGNet's output A, so input and
//!   output share a parameterisation; gimbal lock at b = ±π/2.

use glam::{Mat3, Quat, Vec3};
use serde::{Deserialize, Serialize};

/// How a rotation becomes 3 features.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum RotationEncoding {
    /// Rotation vector angle · axis, angle ∈ [0, π] (radians).
    #[default]
    AxisAngle,
    /// Euler angles (x, y, z) with R = Rz·Ry·Rx (radians).
    Euler,
}

impl RotationEncoding {
    /// The 3 numbers of rotation `m` (assumed orthonormal; see [`orthonormalise`]).
    pub fn encode(self, m: Mat3) -> Vec3 {
        match self {
            RotationEncoding::AxisAngle => axis_angle(m),
            RotationEncoding::Euler => euler_xyz(m),
        }
    }
}

/// The rotation vector of `m`: angle · axis with angle ∈ [0, π].
pub fn axis_angle(m: Mat3) -> Vec3 {
    let mut q = Quat::from_mat3(&m).normalize();
    // q and −q are the same rotation; w ≥ 0 picks the angle in [0, π].
    if q.w < 0.0 {
        q = -q;
    }
    let s = Vec3::new(q.x, q.y, q.z);
    let sin_half = s.length();
    if sin_half < 1e-7 {
        // Near the identity ω ≈ 2·(x, y, z): avoids 0/0.
        return 2.0 * s;
    }
    let angle = 2.0 * sin_half.atan2(q.w);
    s * (angle / sin_half)
}

/// Euler angles (a, b, c) with m = Rz(c)·Ry(b)·Rx(a), the inverse of
/// [`ddc_character::euler_to_matrix`]; at gimbal lock (|b| = π/2) it sets c = 0.
pub fn euler_xyz(m: Mat3) -> Vec3 {
    // Row r, column c of m is m.col(c)[r]; R20 = −sin b, R21 = cos b sin a, R22 = cos b cos a,
    // R10 = sin c cos b, R00 = cos c cos b.
    let r20 = m.x_axis.z.clamp(-1.0, 1.0);
    let b = (-r20).asin();
    if r20.abs() < 1.0 - 1e-6 {
        let a = m.y_axis.z.atan2(m.z_axis.z);
        let c = m.x_axis.y.atan2(m.x_axis.x);
        Vec3::new(a, b, c)
    } else {
        // cos b = 0: only a ∓ c is determined; R01 = sin a sin b cos c − cos a sin c etc.
        // With c = 0: R01 = sin a sin b, R11 = cos a.
        let a = (m.y_axis.x * b.sin()).atan2(m.y_axis.y);
        Vec3::new(a, b, 0.0)
    }
}

/// The nearest-ish rotation to a non-rigid 3×3 (Gram–Schmidt on the columns x, then y); used
/// for LBS, whose blended linear part is not a rotation. DQS matrices pass through unchanged
/// up to rounding.
pub fn orthonormalise(m: Mat3) -> Mat3 {
    let x = m.x_axis.normalize_or(Vec3::X);
    let y = (m.y_axis - x * x.dot(m.y_axis)).normalize_or(x.any_orthonormal_vector());
    Mat3::from_cols(x, y, x.cross(y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ddc_character::euler_to_matrix;

    #[test]
    fn encodings_invert_their_matrices() {
        let angles = [
            Vec3::new(0.3, -0.7, 1.1),
            Vec3::new(-2.0, 0.4, -2.9),
            Vec3::ZERO,
            Vec3::new(1e-5, 0.0, 0.0),
        ];
        for a in angles {
            let m = euler_to_matrix(a);
            let e = euler_xyz(m);
            let err_e = (euler_to_matrix(e) - m)
                .abs()
                .to_cols_array()
                .iter()
                .fold(0f32, |x, y| x.max(*y));
            assert!(err_e < 1e-5, "euler {a:?} -> {e:?}: matrix error {err_e}");
            let w = axis_angle(m);
            let back = Mat3::from_axis_angle(w.normalize_or(Vec3::X), w.length());
            let err_w = (back - m)
                .abs()
                .to_cols_array()
                .iter()
                .fold(0f32, |x, y| x.max(*y));
            assert!(
                err_w < 1e-5,
                "axis-angle {a:?} -> {w:?}: matrix error {err_w}"
            );
            assert!(
                w.length() <= std::f32::consts::PI + 1e-5,
                "angle {} > pi",
                w.length()
            );
        }
    }
}
