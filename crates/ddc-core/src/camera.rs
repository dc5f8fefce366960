//! Calibrated pinhole cameras (OpenCV convention: x right, y down, z forward).

use glam::{Mat3, Mat4, Vec3, Vec4Swizzles};

/// Largest image side in pixels a calibration, a capture manifest or a training
/// configuration may state (16384: a 16k × 16k RGBA image is already 1 GiB).
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// A calibrated camera. Pixel centres are at integer + 0.5 (pixel (0,0) covers [0,1)²).
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Camera name (Skeletool calibrations number them `0 … C−1`).
    pub name: String,
    /// Sensor size in mm, as the calibration file states it (informational).
    pub sensor: [f32; 2],
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Intrinsics K: `[[fx, s, cx], [0, fy, cy], [0, 0, 1]]` (stored column-major by glam).
    pub intrinsic: Mat3,
    /// World → camera rigid transform, translation in metres.
    pub extrinsic: Mat4,
}

impl Camera {
    /// `(fx, fy, cx, cy, skew)`.
    pub fn focal_center(&self) -> (f32, f32, f32, f32, f32) {
        let k = self.intrinsic;
        (k.x_axis.x, k.y_axis.y, k.z_axis.x, k.z_axis.y, k.y_axis.x)
    }

    /// World point → camera coordinates (metres).
    pub fn to_camera(&self, p: Vec3) -> Vec3 {
        self.extrinsic.transform_point3(p)
    }

    /// World point → `(u, v, z)`: pixel coordinates and camera depth in metres.
    pub fn project(&self, p: Vec3) -> Vec3 {
        let c = self.to_camera(p);
        let (fx, fy, cx, cy, s) = self.focal_center();
        Vec3::new(
            fx * c.x / c.z + s * c.y / c.z + cx,
            fy * c.y / c.z + cy,
            c.z,
        )
    }

    /// Camera centre in world coordinates.
    pub fn center(&self) -> Vec3 {
        self.extrinsic.inverse().w_axis.xyz()
    }

    /// The same camera for an image resized to `width × height` (intrinsics scaled per axis).
    pub fn rescaled(&self, width: u32, height: u32) -> Camera {
        let sx = width as f32 / self.width as f32;
        let sy = height as f32 / self.height as f32;
        let scale = Mat3::from_diagonal(Vec3::new(sx, sy, 1.0));
        Camera {
            width,
            height,
            intrinsic: scale * self.intrinsic,
            ..self.clone()
        }
    }
}
