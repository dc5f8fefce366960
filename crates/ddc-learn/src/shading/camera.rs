//! The pinhole projection π_c of [`ddc_core::Camera`], written on tensors.

use super::{const_f32, const_idx, ShadeError};
use burn::tensor::{Device, Int, Tensor};
use ddc_core::glam::{Mat3, Vec3};
use ddc_core::Camera;

/// The cameras of `V` views, each looking at one frame of a `[B, N, 3]` vertex batch.
///
/// The projection is folded into one affine map per view, `p ↦ K (R p + t)`, so projecting a
/// whole batch is one batched matmul; pixel coordinates follow by dividing by the last
/// component, which is the camera depth because K's last row is `(0, 0, 1)`.
#[derive(Debug, Clone)]
pub struct ViewCameras {
    /// `(K R)^T` per view: `[V, 3, 3]` (row vectors times it give `K R p`).
    kr_t: Tensor<3>,
    /// `K t` per view: `[V, 1, 3]`.
    kt: Tensor<3>,
    frame_idx: Tensor<1, Int>,
    frame_of_view: Vec<u32>,
    frames: usize,
    sizes: Vec<(u32, u32)>,
}

impl ViewCameras {
    /// Cameras for views where view `v` shows frame `frame_of_view[v]` through `cameras[v]`.
    pub fn new(
        cameras: &[Camera],
        frame_of_view: &[u32],
        device: &Device,
    ) -> Result<ViewCameras, ShadeError> {
        super::check_size("frame per camera", cameras.len(), frame_of_view.len())?;
        let v = cameras.len();
        let (mut kr_t, mut kt) = (Vec::with_capacity(9 * v), Vec::with_capacity(3 * v));
        for (i, cam) in cameras.iter().enumerate() {
            if cam.width == 0 || cam.height == 0 {
                return Err(ShadeError::Camera {
                    view: i,
                    why: "zero image size",
                });
            }
            let k = cam.intrinsic;
            if k.determinant().abs() < f32::MIN_POSITIVE || !k.is_finite() {
                return Err(ShadeError::Camera {
                    view: i,
                    why: "singular intrinsics",
                });
            }
            let e = cam.extrinsic;
            let r = Mat3::from_cols(
                e.x_axis.truncate(),
                e.y_axis.truncate(),
                e.z_axis.truncate(),
            );
            let t = Vec3::new(e.w_axis.x, e.w_axis.y, e.w_axis.z);
            let m = k * r;
            // Row-major storage of M^T is column-major storage of M.
            kr_t.extend(m.to_cols_array());
            kt.extend((k * t).to_array());
        }
        Ok(ViewCameras {
            kr_t: const_f32(kr_t, [v, 3, 3], device),
            kt: const_f32(kt, [v, 1, 3], device),
            frame_idx: const_idx(frame_of_view, device),
            frame_of_view: frame_of_view.to_vec(),
            frames: frame_of_view
                .iter()
                .map(|&f| f as usize + 1)
                .max()
                .unwrap_or(0),
            sizes: cameras.iter().map(|c| (c.width, c.height)).collect(),
        })
    }

    /// Number of views `V`.
    pub fn view_count(&self) -> usize {
        self.sizes.len()
    }

    /// Smallest frame count `B` the views refer to.
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// Frame shown by each view: `[V]`.
    pub fn frame_of_view(&self) -> &[u32] {
        &self.frame_of_view
    }

    /// Image size `(W, H)` of each view.
    pub fn sizes(&self) -> &[(u32, u32)] {
        &self.sizes
    }

    /// Projects `verts: [B, N, 3]` (world metres) into every view: `[V, N, 3]` holding
    /// `(u, v, z)`, pixel coordinates and camera depth in metres (π_c of Eq. 8,
    /// `eq:lossSil`).
    ///
    /// Points at or behind the camera plane (`z ≤ 0`) give unbounded coordinates; the callers
    /// only project vertices the rasterizer saw in front of the camera.
    pub fn project(&self, verts: Tensor<3>) -> Tensor<3> {
        let [_, n, _] = verts.dims();
        let v = self.view_count();
        let per_view = crate::rows::select(verts, 0, self.frame_idx.clone());
        let h = per_view.matmul(self.kr_t.clone()) + self.kt.clone();
        let xy = h.clone().slice([0..v, 0..n, 0..2]);
        let z = h.slice([0..v, 0..n, 2..3]);
        Tensor::cat(vec![xy / z.clone(), z], 2)
    }
}
