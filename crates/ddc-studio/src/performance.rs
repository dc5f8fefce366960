//! Continuous performances: the studio films each split of a capture (train, test,
//! unseen-kind) as one take. The actor starts at rest, performs for a pre-roll of
//! [`PRE_ROLL_SECONDS`] that is simulated but not filmed, then goes from one motion of the
//! split to the next without a cut: the first [`BLEND_SECONDS`] of every later motion blend
//! from the previous motion, which keeps going meanwhile, into the new one. The cloth is
//! simulated over the whole take and never reset, so the garment's state at any filmed frame
//! is the result of the motions before it — what a window of past poses can learn — and not
//! of how long ago a clip began.

use crate::character::Character;
use crate::cloth::ClothParams;
use crate::dataset::NamedMotion;
use crate::dynamics::{simulate, GroundTruth};
use crate::motions::{smooth, FPS};
use ddc_core::{JointKind, Motion, Skeleton};
use std::f32::consts::TAU;

/// Seconds the actor performs from rest before a take's first filmed frame.
pub const PRE_ROLL_SECONDS: f32 = 2.0;

/// Seconds over which one motion of a take blends into the next.
pub const BLEND_SECONDS: f32 = 1.0;

/// Frames of `seconds` at the studio's frame rate.
pub fn frames_of(seconds: f32) -> usize {
    (seconds * FPS).round() as usize
}

/// One take: the frames simulated before filming, then the filmed motions in order.
#[derive(Debug, Clone)]
pub struct Take {
    /// DOFs `[P][D]` simulated before the first filmed frame, starting at rest.
    pub pre_roll: Vec<Vec<f32>>,
    /// The filmed motions, their first frames blended from the previous motion.
    pub motions: Vec<NamedMotion>,
}

impl Take {
    /// Every frame of the take in time order: the pre-roll, then each motion's frames
    /// `[P + Σ T_k][D]`.
    pub fn all_frames(&self) -> Vec<Vec<f32>> {
        let mut out = self.pre_roll.clone();
        for m in &self.motions {
            out.extend(m.motion.frames.iter().cloned());
        }
        out
    }
}

/// The DOFs that are plain angles: every joint they drive is revolute with weight ±1 and they
/// have no limits, so adding a whole turn (2π) to them changes nothing the body does.
pub fn angle_dofs(skeleton: &Skeleton) -> Vec<bool> {
    skeleton
        .dofs
        .iter()
        .map(|d| {
            d.limits.is_none()
                && !d.joints.is_empty()
                && d.joints.iter().all(|&(j, w)| {
                    (w.abs() - 1.0).abs() < 1e-6
                        && skeleton
                            .joints
                            .get(j)
                            .is_some_and(|joint| joint.kind == JointKind::Revolute)
                })
        })
        .collect()
}

fn lerp(a: &[f32], b: &[f32], w: f32) -> Vec<f32> {
    a.iter().zip(b).map(|(&a, &b)| a + (b - a) * w).collect()
}

/// Adds `offset[d]` to DOF `d` of every frame.
fn shift(frames: &mut [Vec<f32>], offset: &[f32]) {
    for f in frames {
        for (x, o) in f.iter_mut().zip(offset) {
            *x += o;
        }
    }
}

/// Whole turns that bring each angle DOF of `next` closest to `prev` (0 for other DOFs).
fn unwrap_offset(prev: &[f32], next: &[f32], angles: &[bool]) -> Vec<f32> {
    prev.iter()
        .zip(next)
        .zip(angles)
        .map(|((&p, &n), &a)| {
            if a {
                TAU * ((p - n) / TAU).round()
            } else {
                0.0
            }
        })
        .collect()
}

/// Joins `motions` (one split, in order) into a take for `skeleton`, starting from the DOFs
/// `rest`.
///
/// The pre-roll is the last [`PRE_ROLL_SECONDS`] of the first motion's `lead_in` (its own
/// frames before the filmed ones) where it has that many; otherwise the actor blends from
/// `rest` into the first filmed frame over the pre-roll. Each later motion's first
/// [`BLEND_SECONDS`] (at most its length) blend, with smoothstep weights, from the previous
/// motion's `lead_out` (its own continuation; its last frame held where the continuation
/// ends) into the motion. Angle DOFs ([`angle_dofs`]) of each motion are first shifted by whole
/// turns to continue the previous motion's (a turn that ended at 12 rad is not unwound).
/// Motions keep their frame counts; their frames are replaced by what the actor does.
pub fn take(motions: &[NamedMotion], skeleton: &Skeleton, rest: &[f32]) -> Take {
    let angles = angle_dofs(skeleton);
    let pre = frames_of(PRE_ROLL_SECONDS);
    let blend = frames_of(BLEND_SECONDS);
    let mut out: Vec<NamedMotion> = Vec::with_capacity(motions.len());
    let mut pre_roll = Vec::new();
    for (k, m) in motions.iter().enumerate() {
        let mut m = m.clone();
        if m.motion.frames.is_empty() {
            out.push(m);
            continue;
        }
        let reference = match out.last().and_then(|p| p.motion.frames.last()) {
            Some(last) => last.clone(),
            None => rest.to_vec(),
        };
        let offset = unwrap_offset(&reference, &m.motion.frames[0], &angles);
        shift(&mut m.motion.frames, &offset);
        shift(&mut m.lead_in, &offset);
        shift(&mut m.lead_out, &offset);
        if k == 0 {
            pre_roll = if m.lead_in.len() >= pre {
                m.lead_in[m.lead_in.len() - pre..].to_vec()
            } else {
                let first = &m.motion.frames[0];
                (0..pre)
                    .map(|p| lerp(rest, first, smooth(p as f32 / pre as f32)))
                    .collect()
            };
        } else if let Some(prev) = out.last() {
            let held = prev.motion.frames.last().cloned().unwrap_or_default();
            let n = blend.min(m.motion.frames.len());
            for j in 0..n {
                let from = prev.lead_out.get(j).unwrap_or(&held);
                let w = smooth((j + 1) as f32 / (n + 1) as f32);
                m.motion.frames[j] = lerp(from, &m.motion.frames[j], w);
            }
        }
        out.push(m);
    }
    Take {
        pre_roll,
        motions: out,
    }
}

/// Simulates `take` on `ch` in one run from rest (the cloth is never reset) and returns the
/// ground truth of each filmed motion, in order; the pre-roll is simulated, not returned.
pub fn simulate_take(ch: &Character, take: &Take, params: &ClothParams) -> Vec<GroundTruth> {
    let all = Motion {
        fps: FPS,
        frame_ids: Vec::new(),
        frames: take.all_frames(),
        dof_names: Vec::new(),
    };
    let g = simulate(ch, &all, params);
    let mut at = take.pre_roll.len();
    take.motions
        .iter()
        .map(|m| {
            let n = m.motion.frames.len();
            at += n;
            g.slice(at - n..at)
        })
        .collect()
}
