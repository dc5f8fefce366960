//! Camera projection with its Jacobian, and rescaling for supersampling.
//!
//! The projection is [`ddc_core::Camera::project`]: world point `p` → camera point
//! `c = R p + t` → pixel `u = (fx c.x + s c.y) / c.z + cx`, `v = fy c.y / c.z + cy`, with pixel
//! centres at integer + 0.5 (pixel `(0,0)` covers `[0,1)²`).

use ddc_core::Camera;
use glam::{Mat3, Vec2, Vec3};

/// A projected point with the derivative of its pixel position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Pixel coordinates `(u, v)`.
    pub uv: Vec2,
    /// Camera-space depth `c.z` in metres (positive in front of the camera).
    pub depth: f32,
    /// `d(u, v) / d(world point)`: row 0 is `∂u/∂p`, row 1 is `∂v/∂p` (a 2×3 matrix).
    pub jacobian: [Vec3; 2],
}

/// The rotation part `R` of the camera's world→camera extrinsic.
pub fn rotation(camera: &Camera) -> Mat3 {
    Mat3::from_mat4(camera.extrinsic)
}

/// Projects `p` (world, metres) and differentiates the pixel position with respect to it.
///
/// With `c = R p + t`: `∂u/∂c = (fx/z, s/z, −(fx x + s y)/z²)`, `∂v/∂c = (0, fy/z, −fy y/z²)`,
/// and `∂(u,v)/∂p = ∂(u,v)/∂c · R`. Returns `None` when the point is not strictly in front of
/// the camera (`c.z ≤ 1e-9`) or anything is non-finite.
pub fn project_with_jacobian(camera: &Camera, p: Vec3) -> Option<Projection> {
    let c = camera.to_camera(p);
    if !c.is_finite() || c.z <= 1e-9 {
        return None;
    }
    let (fx, fy, cx, cy, s) = camera.focal_center();
    let iz = 1.0 / c.z;
    let uv = Vec2::new((fx * c.x + s * c.y) * iz + cx, fy * c.y * iz + cy);
    let du_dc = Vec3::new(fx * iz, s * iz, -(fx * c.x + s * c.y) * iz * iz);
    let dv_dc = Vec3::new(0.0, fy * iz, -fy * c.y * iz * iz);
    // Row vector times R is Rᵀ times the column vector.
    let rt = rotation(camera).transpose();
    let jacobian = [rt * du_dc, rt * dv_dc];
    if !uv.is_finite() || !jacobian[0].is_finite() || !jacobian[1].is_finite() {
        return None;
    }
    Some(Projection {
        uv,
        depth: c.z,
        jacobian,
    })
}

/// The camera for an image `factor` times larger in each axis (for supersampling); the
/// continuous pixel coordinates scale by `factor`, so block `(x, y)` of `factor × factor`
/// pixels covers exactly pixel `(x, y)` of the original. `factor = 0` is treated as 1.
pub fn supersampled(camera: &Camera, factor: u32) -> Camera {
    let f = factor.max(1);
    camera.rescaled(camera.width * f, camera.height * f)
}
