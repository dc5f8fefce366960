//! Linear blend skinning and dual-quaternion skinning (paper Eq. 3, `eq:vi`; Kavan et
//! al. 2007).
//!
//! Per-bone skinning transforms S_b = G_joint(b)(θ) · B_b come from
//! [`crate::kinematics::skinning_transforms_into`]; [`SkinningPose`] caches them together with
//! their dual quaternions so each bone is converted once per pose, not once per vertex.
//! Per point i with influences (b, w_ib):
//! - LBS: p' = (Σ_b w_ib S_b) · p;
//! - DQS: p' = normalise(Σ_b ±w_ib q_b) · p, where q_b's sign is flipped when
//!   q_b.real · q_ref.real < 0 and q_ref is the point's **first** influence (antipodality fix).
//!
//! The blended per-point transform is the (R_sk, t_sk) of Eq. 3 (`eq:vi`), which the networks'
//! inputs M_eg need for the posed graph nodes. Evaluation is parallel over points with rayon.

use crate::dualquat::DualQuat;
use crate::error::{check_csr, check_len, CharacterError, Result};
use ddc_core::Skin;
use glam::{Affine3A, Mat3A, Vec3, Vec3A};
use rayon::prelude::*;

/// Below this many points per rayon task, splitting costs more than it saves.
const MIN_POINTS_PER_TASK: usize = 256;

/// Which skinning method poses points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Skinning {
    /// Dual-quaternion skinning (the paper's choice).
    #[default]
    Dqs,
    /// Linear blend skinning.
    Lbs,
}

/// Per-point skinning weights in CSR form, normalised to sum 1 per point.
///
/// `offsets: [N+1]`, `bones: [nnz]`, `weights: [nnz]`; point i's influences are
/// `offsets[i]..offsets[i+1]`, in the order of the source file (the first is the DQS sign
/// reference).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SkinWeights {
    /// Row starts `[N+1]`.
    pub offsets: Vec<u32>,
    /// Bone index per influence `[nnz]` (< `bone_count`).
    pub bones: Vec<u16>,
    /// Normalised weight per influence `[nnz]`.
    pub weights: Vec<f32>,
    /// Number of bones the indices refer to.
    pub bone_count: usize,
}

impl SkinWeights {
    /// From a [`Skin`]: checks bone indices (< `skin.bones.len()`), finite non-negative weights
    /// with a positive sum per vertex, and normalises each vertex's weights to sum 1.
    pub fn from_skin(skin: &Skin) -> Result<SkinWeights> {
        Self::from_influences(&skin.influences, skin.bones.len())
    }

    /// From per-point `(bone, weight)` lists `[N][*]` over `bone_count` bones (see
    /// [`SkinWeights::from_skin`]).
    pub fn from_influences(
        influences: &[Vec<(u16, f32)>],
        bone_count: usize,
    ) -> Result<SkinWeights> {
        let nnz: usize = influences.iter().map(Vec::len).sum();
        let mut out = SkinWeights {
            offsets: Vec::with_capacity(influences.len() + 1),
            bones: Vec::with_capacity(nnz),
            weights: Vec::with_capacity(nnz),
            bone_count,
        };
        out.offsets.push(0);
        for (i, inf) in influences.iter().enumerate() {
            let mut sum = 0.0f32;
            for &(b, w) in inf {
                if b as usize >= bone_count {
                    return Err(CharacterError::IndexOutOfRange {
                        what: "vertex influences",
                        index: i,
                        value: b as usize,
                        bound: bone_count,
                    });
                }
                if !w.is_finite() || w < 0.0 {
                    return Err(CharacterError::Invalid {
                        what: "vertex influences",
                        index: i,
                        message: format!("weight {w} is negative or not finite"),
                    });
                }
                sum += w;
            }
            if sum.is_nan() || sum <= 0.0 {
                return Err(CharacterError::Invalid {
                    what: "vertex influences",
                    index: i,
                    message: "no influence with positive weight".into(),
                });
            }
            for &(b, w) in inf {
                out.bones.push(b);
                out.weights.push(w / sum);
            }
            out.offsets.push(out.bones.len() as u32);
        }
        Ok(out)
    }

    /// Checks the CSR invariants (monotone offsets ending at `nnz`, equal array lengths, bone
    /// indices < `bone_count`), so evaluation never indexes out of range even when the public
    /// fields were edited by hand. O(N + nnz), far below the cost of skinning.
    pub fn validate(&self) -> Result<()> {
        check_csr(
            "skin weights",
            &self.offsets,
            self.bones.len(),
            self.weights.len(),
        )?;
        match self
            .bones
            .iter()
            .position(|&b| b as usize >= self.bone_count)
        {
            Some(e) => Err(CharacterError::IndexOutOfRange {
                what: "skin weight entry",
                index: e,
                value: self.bones[e] as usize,
                bound: self.bone_count,
            }),
            None => Ok(()),
        }
    }

    /// Number of points `N`.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Point i's `(bones, weights)`. Panics when i ≥ `len()`, like slice indexing.
    pub fn influences(&self, i: usize) -> (&[u16], &[f32]) {
        let r = self.offsets[i] as usize..self.offsets[i + 1] as usize;
        (&self.bones[r.clone()], &self.weights[r])
    }

    /// The weights of the listed points, in that order: `[points.len()]`. Graph nodes use the
    /// weights of the template vertex they are snapped to.
    pub fn gather(&self, points: &[u32]) -> Result<SkinWeights> {
        let mut out = SkinWeights {
            offsets: vec![0],
            bone_count: self.bone_count,
            ..Default::default()
        };
        for (k, &p) in points.iter().enumerate() {
            if p as usize >= self.len() {
                return Err(CharacterError::IndexOutOfRange {
                    what: "gathered point",
                    index: k,
                    value: p as usize,
                    bound: self.len(),
                });
            }
            let (b, w) = self.influences(p as usize);
            out.bones.extend_from_slice(b);
            out.weights.extend_from_slice(w);
            out.offsets.push(out.bones.len() as u32);
        }
        Ok(out)
    }
}

/// The per-bone skinning transforms of one pose, as matrices and dual quaternions: `[B]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SkinningPose {
    /// S_b as affine matrices `[B]` (used by LBS).
    pub matrices: Vec<Affine3A>,
    /// S_b as unit dual quaternions `[B]` (used by DQS).
    pub dual_quats: Vec<DualQuat>,
}

impl SkinningPose {
    /// From per-bone skinning transforms S_b `[B]`.
    pub fn new(transforms: &[Affine3A]) -> SkinningPose {
        let mut p = SkinningPose {
            matrices: vec![Affine3A::IDENTITY; transforms.len()],
            dual_quats: vec![DualQuat::IDENTITY; transforms.len()],
        };
        p.matrices.copy_from_slice(transforms);
        for (q, m) in p.dual_quats.iter_mut().zip(transforms) {
            *q = DualQuat::from_affine(m);
        }
        p
    }

    /// Identity transforms for `bones` bones (a buffer to [`SkinningPose::set`] later).
    pub fn identity(bones: usize) -> SkinningPose {
        SkinningPose {
            matrices: vec![Affine3A::IDENTITY; bones],
            dual_quats: vec![DualQuat::IDENTITY; bones],
        }
    }

    /// Overwrites with new transforms of the same bone count (no allocation).
    pub fn set(&mut self, transforms: &[Affine3A]) -> Result<()> {
        check_len("skinning pose", self.matrices.len(), transforms.len())?;
        self.matrices.copy_from_slice(transforms);
        for (q, m) in self.dual_quats.iter_mut().zip(transforms) {
            *q = DualQuat::from_affine(m);
        }
        Ok(())
    }

    /// Number of bones `B`.
    pub fn len(&self) -> usize {
        self.matrices.len()
    }

    /// True when there are no bones.
    pub fn is_empty(&self) -> bool {
        self.matrices.is_empty()
    }
}

/// The blended dual quaternion of point i (antipodality fix against its first influence).
#[inline]
fn blend_dq(weights: &SkinWeights, pose: &SkinningPose, i: usize) -> DualQuat {
    let (bones, ws) = weights.influences(i);
    DualQuat::blend(
        bones
            .iter()
            .zip(ws)
            .map(|(&b, &w)| (pose.dual_quats[b as usize], w)),
    )
}

/// The blended LBS matrix of point i.
#[inline]
fn blend_lbs(weights: &SkinWeights, pose: &SkinningPose, i: usize) -> Affine3A {
    let (bones, ws) = weights.influences(i);
    let mut m = Mat3A::ZERO;
    let mut t = Vec3A::ZERO;
    for (&b, &w) in bones.iter().zip(ws) {
        let s = &pose.matrices[b as usize];
        m += s.matrix3 * w;
        t += s.translation * w;
    }
    Affine3A {
        matrix3: m,
        translation: t,
    }
}

/// The blended transform (R_sk, t_sk) of point i. For DQS the linear part is a rotation; for
/// LBS it is the weighted matrix sum (generally not a rotation).
#[inline]
pub fn point_transform(
    weights: &SkinWeights,
    pose: &SkinningPose,
    method: Skinning,
    i: usize,
) -> Affine3A {
    match method {
        Skinning::Dqs => blend_dq(weights, pose, i).to_affine(),
        Skinning::Lbs => blend_lbs(weights, pose, i),
    }
}

fn check_inputs(weights: &SkinWeights, pose: &SkinningPose, n: usize) -> Result<()> {
    weights.validate()?;
    check_len("skinning pose bones", weights.bone_count, pose.len())?;
    check_len(
        "skinning pose dual quaternions",
        pose.len(),
        pose.dual_quats.len(),
    )?;
    check_len("skinned points", weights.len(), n)
}

/// Skins `points: [N]` into `out: [N]` (no allocation, parallel).
pub fn skin_points_into(
    weights: &SkinWeights,
    pose: &SkinningPose,
    method: Skinning,
    points: &[Vec3],
    out: &mut [Vec3],
) -> Result<()> {
    check_inputs(weights, pose, points.len())?;
    check_len("skinned point buffer", points.len(), out.len())?;
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_POINTS_PER_TASK)
        .for_each(|(i, o)| {
            *o = match method {
                Skinning::Dqs => blend_dq(weights, pose, i).transform_point(points[i]),
                Skinning::Lbs => blend_lbs(weights, pose, i).transform_point3(points[i]),
            }
        });
    Ok(())
}

/// Skins `points: [N]`, returning the posed points `[N]`.
pub fn skin_points(
    weights: &SkinWeights,
    pose: &SkinningPose,
    method: Skinning,
    points: &[Vec3],
) -> Result<Vec<Vec3>> {
    let mut out = vec![Vec3::ZERO; points.len()];
    skin_points_into(weights, pose, method, points, &mut out)?;
    Ok(out)
}

/// The blended per-point transforms (R_sk, t_sk of Eq. 3, `eq:vi`) into `out: [N]` (no
/// allocation).
pub fn skin_transforms_into(
    weights: &SkinWeights,
    pose: &SkinningPose,
    method: Skinning,
    out: &mut [Affine3A],
) -> Result<()> {
    check_inputs(weights, pose, out.len())?;
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_POINTS_PER_TASK)
        .for_each(|(i, o)| *o = point_transform(weights, pose, method, i));
    Ok(())
}

/// The blended per-point transforms (R_sk, t_sk of Eq. 3, `eq:vi`): `[N]`.
pub fn skin_transforms(
    weights: &SkinWeights,
    pose: &SkinningPose,
    method: Skinning,
) -> Result<Vec<Affine3A>> {
    let mut out = vec![Affine3A::IDENTITY; weights.len()];
    skin_transforms_into(weights, pose, method, &mut out)?;
    Ok(out)
}

/// Skins `points: [N]` and also returns each point's blended transform: `(posed [N],
/// transforms [N])` written into the two buffers (no allocation).
pub fn skin_points_and_transforms_into(
    weights: &SkinWeights,
    pose: &SkinningPose,
    method: Skinning,
    points: &[Vec3],
    out_points: &mut [Vec3],
    out_transforms: &mut [Affine3A],
) -> Result<()> {
    check_inputs(weights, pose, points.len())?;
    check_len("skinned point buffer", points.len(), out_points.len())?;
    check_len("point transform buffer", points.len(), out_transforms.len())?;
    out_points
        .par_iter_mut()
        .zip(out_transforms.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_POINTS_PER_TASK)
        .for_each(|(i, (p, t))| {
            *t = point_transform(weights, pose, method, i);
            *p = t.transform_point3(points[i]);
        });
    Ok(())
}
