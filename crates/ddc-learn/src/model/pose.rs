//! The per-vertex skinning transforms of Eq. 3 (`eq:vi`) as constant tensors.

use super::ModelError;
use burn::tensor::{Device, Tensor, TensorData};
use ddc_character::skinning::skin_transforms;
use ddc_character::{Character, Skinning};
use ddc_core::glam::{Affine3A, Vec3};

/// The blended skinning transforms (R_sk,i, t_sk,i) of `B` frames, with each frame's global
/// translation z folded into the translation. Constants: the pose is data, not learned.
#[derive(Debug, Clone)]
pub struct PoseTransforms {
    /// R_sk,i row-major (`[.., r, c]`): `[B, N, 3, 3]`.
    pub rotation: Tensor<4>,
    /// t_sk,i + z: `[B, N, 3]`.
    pub translation: Tensor<3>,
}

impl PoseTransforms {
    /// From per-frame transforms `frames[b]: [N]` (as `ddc_character::skinning::skin_transforms`
    /// returns them) and per-frame translations `z: [B]`.
    pub fn from_transforms(
        frames: &[Vec<Affine3A>],
        z: &[Vec3],
        device: &Device,
    ) -> Result<PoseTransforms, ModelError> {
        let b = frames.len();
        if z.len() != b {
            return Err(ModelError::Shape {
                what: "global translations z",
                expected: vec![b],
                got: vec![z.len()],
            });
        }
        let n = frames.first().map_or(0, Vec::len);
        let mut rot = Vec::with_capacity(b * n * 9);
        let mut tr = Vec::with_capacity(b * n * 3);
        for (f, zf) in frames.iter().zip(z) {
            if f.len() != n {
                return Err(ModelError::Shape {
                    what: "skinning transforms per frame",
                    expected: vec![n],
                    got: vec![f.len()],
                });
            }
            for x in f {
                // glam stores columns; the tensor wants rows.
                let m = x.matrix3;
                for r in 0..3 {
                    rot.extend([m.x_axis[r], m.y_axis[r], m.z_axis[r]]);
                }
                tr.extend((Vec3::from(x.translation) + *zf).to_array());
            }
        }
        Ok(PoseTransforms {
            rotation: Tensor::from_data(TensorData::new(rot, [b, n, 3, 3]), device),
            translation: Tensor::from_data(TensorData::new(tr, [b, n, 3]), device),
        })
    }

    /// The transforms of `character` posed by `dofs[b]: [≤ D]` with translation `z[b]`,
    /// blended per vertex with `method` (the paper: DQS) in plain f32.
    pub fn from_dofs(
        character: &Character,
        dofs: &[&[f32]],
        z: &[Vec3],
        method: Skinning,
        device: &Device,
    ) -> Result<PoseTransforms, ModelError> {
        let frames = dofs
            .iter()
            .map(|d| {
                let pose = character.skinning_pose(d)?;
                skin_transforms(&character.skin_weights, &pose, method)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::from_transforms(&frames, z, device)
    }

    /// Number of frames B.
    pub fn frame_count(&self) -> usize {
        self.translation.dims()[0]
    }
}
