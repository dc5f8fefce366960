//! Ground-truth dynamics: the body follows skinning plus pose-space correctives; the garment
//! is cloth-simulated over the whole motion, so its shape depends on the motion's history.

use crate::character::Character;
use crate::cloth::{Cloth, ClothParams};
use crate::rig::lbs;
use ddc_core::Motion;
use glam::Vec3;

/// Per-frame ground truth of one motion.
#[derive(Debug, Clone)]
pub struct GroundTruth {
    /// Positions of every template vertex per frame: `[frames][N]`, metres.
    pub frames: Vec<Vec<Vec3>>,
    /// Pure linear-blend skinning of the template (no corrective, no cloth): `[frames][N]`.
    pub skinned: Vec<Vec<Vec3>>,
    /// Per frame: mean and max relative stretch residual of the cloth after the frame.
    pub stretch_residual: Vec<(f32, f32)>,
    /// Per frame: mean and max relative bending residual.
    pub bend_residual: Vec<(f32, f32)>,
    /// Per frame: deepest penetration of a simulated vertex into a capsule, metres.
    pub max_penetration: Vec<f32>,
}

impl GroundTruth {
    /// Frames `range` of the simulation (the statistics of a cloth-free simulation stay
    /// empty).
    pub fn slice(&self, range: std::ops::Range<usize>) -> GroundTruth {
        let part = |v: &[(f32, f32)]| v.get(range.clone()).unwrap_or_default().to_vec();
        GroundTruth {
            frames: self.frames[range.clone()].to_vec(),
            skinned: self.skinned[range.clone()].to_vec(),
            stretch_residual: part(&self.stretch_residual),
            bend_residual: part(&self.bend_residual),
            max_penetration: self.max_penetration.get(range).unwrap_or_default().to_vec(),
        }
    }

    /// Distances `|gt − skinned|` of the garment vertices over all frames (metres).
    pub fn garment_deviations(&self, garment: &[bool]) -> Vec<f32> {
        let mut d = Vec::new();
        for (g, s) in self.frames.iter().zip(&self.skinned) {
            for (i, _) in garment.iter().enumerate().filter(|x| *x.1) {
                d.push(g[i].distance(s[i]));
            }
        }
        d
    }
}

/// Mean and 95th percentile of `d` (0 for an empty slice).
pub fn mean_p95(d: &[f32]) -> (f32, f32) {
    if d.is_empty() {
        return (0.0, 0.0);
    }
    let mean = (d.iter().map(|&x| x as f64).sum::<f64>() / d.len() as f64) as f32;
    let mut s = d.to_vec();
    s.sort_by(f32::total_cmp);
    let i = ((s.len() as f32 * 0.95) as usize).min(s.len() - 1);
    (mean, s[i])
}

/// Body positions `[N]` at DOF values `[D]`: correctives in the template pose, then LBS.
pub fn body_positions(ch: &Character, dofs: &[f32]) -> Vec<Vec3> {
    let bones = ch.bone_transforms(dofs);
    if ch.correctives.is_empty() {
        return lbs(&ch.mesh.positions, &ch.skin.influences, &bones);
    }
    let garment = ch.garment();
    let mut rest = ch.mesh.positions.clone();
    for c in &ch.correctives {
        let theta = dofs.get(c.dof).copied().unwrap_or(0.0).max(0.0);
        if theta == 0.0 {
            continue;
        }
        for (i, p) in rest.iter_mut().enumerate() {
            if garment[i] {
                continue;
            }
            let d2 = ch.mesh.positions[i].distance_squared(c.center);
            let n = ch.mesh.normals.get(i).copied().unwrap_or(Vec3::ZERO);
            *p += n * (c.gain * theta * (-d2 / (c.sigma * c.sigma)).exp());
        }
    }
    lbs(&rest, &ch.skin.influences, &bones)
}

/// Simulates `motion` on `ch`: frame 0 is the skinned template (the motion starts at rest);
/// every later frame advances the cloth by `1 / fps` seconds.
pub fn simulate(ch: &Character, motion: &Motion, params: &ClothParams) -> GroundTruth {
    let garment = ch.garment();
    let has_cloth = garment.iter().any(|&g| g);
    let mut cloth = Cloth::new(&ch.cloth_rest, &ch.mesh.faces, &garment);
    let dt = 1.0 / if motion.fps > 0.0 { motion.fps } else { 25.0 };
    let mut gt = GroundTruth {
        frames: Vec::with_capacity(motion.frames.len()),
        skinned: Vec::with_capacity(motion.frames.len()),
        stretch_residual: Vec::new(),
        bend_residual: Vec::new(),
        max_penetration: Vec::new(),
    };
    let mut prev: Option<(Vec<Vec3>, Vec<crate::cloth::PosedCapsule>)> = None;
    for dofs in &motion.frames {
        let bones = ch.bone_transforms(dofs);
        let skinned = lbs(&ch.mesh.positions, &ch.skin.influences, &bones);
        let body = body_positions(ch, dofs);
        let caps = ch.posed_capsules(&bones);
        let mut out = body.clone();
        if has_cloth {
            match &prev {
                None => cloth.reset(&skinned),
                Some((b0, c0)) => cloth.step(params, dt, (b0, &body), (c0, &caps)),
            }
            for (s, &i) in cloth.vertex.iter().enumerate() {
                if !cloth.pinned[s] {
                    out[i as usize] = cloth.x[s];
                }
            }
            gt.stretch_residual.push(cloth.stretch_residual());
            gt.bend_residual.push(cloth.bend_residual());
            let pen = cloth
                .x
                .iter()
                .zip(&cloth.pinned)
                .filter(|(_, &p)| !p)
                .flat_map(|(x, _)| caps.iter().map(move |c| c.penetration(*x)))
                .fold(0.0f32, f32::max);
            gt.max_penetration.push(pen);
        }
        gt.frames.push(out);
        gt.skinned.push(skinned);
        prev = Some((body, caps));
    }
    gt
}
