//! The offline batched path of [`GeometryRuntime`]: [`GeometryRuntime::frames`] evaluates
//! consecutive frames with both networks run once per batch (node-major
//! `[nodes, count, features]`), each frame's inputs and posing in parallel on its own scratch.

use std::time::{Duration, Instant};

use ddc_character::{Deformation, PoseBuffers};
use ddc_motion::{window_frame_indices, InputWorkspace};
use glam::Vec3;
use rayon::prelude::*;

use super::{GeometryRuntime, MAX_WINDOW};
use crate::{Result, RuntimeError};

/// One frame's inputs, network outputs and posing scratch in a batch.
#[derive(Clone)]
pub(super) struct FrameSlot {
    pub(super) ws: InputWorkspace,
    pub(super) eg_in: Vec<f32>,
    pub(super) delta_in: Vec<f32>,
    pub(super) rotations: Vec<Vec3>,
    pub(super) translations: Vec<Vec3>,
    pub(super) displacements: Vec<Vec3>,
    pub(super) pose: PoseBuffers,
}

/// Writes sample `j`'s rows `src: [nodes, width]` into the node-major batch
/// `dst: [nodes, batch, width]`.
fn interleave(src: &[f32], width: usize, batch: usize, j: usize, dst: &mut [f32]) {
    if width == 0 {
        return;
    }
    for (l, row) in src.chunks_exact(width).enumerate() {
        let at = (l * batch + j) * width;
        dst[at..at + width].copy_from_slice(row);
    }
}

impl GeometryRuntime {
    /// Allocates the buffers for [`Self::frames`] batches of up to `capacity` frames (≥ 1).
    pub fn with_batch_capacity(mut self, capacity: usize) -> Self {
        let c = capacity.max(1);
        self.egnet = self.egnet.with_batch_capacity(c);
        self.deltanet = self.deltanet.map(|d| d.with_batch_capacity(c));
        self.eg_batch.resize(self.eg_in.len() * c, 0.0);
        self.delta_batch.resize(self.delta_in.len() * c, 0.0);
        self.batch_vertices
            .resize(self.character.vertex_count() * c, Vec3::ZERO);
        let slot = self.slots[0].clone();
        self.slots.resize(c, slot);
        if let Some(p) = self.posed.first().cloned() {
            self.posed.resize(c + self.inputs.frames_before(), p);
        }
        self
    }

    /// The largest batch [`Self::frames`] accepts (1 unless [`Self::with_batch_capacity`]).
    pub fn batch_capacity(&self) -> usize {
        self.egnet.batch_capacity()
    }

    /// Offline, batched: evaluates frames `t0 .. t0 + count` of `frames: [T][≤ D]` (each with
    /// its own window, first-frame padding as in [`Self::frame`]) and returns their vertices,
    /// frame after frame, `[count · N]`, valid until the next call. Both networks run once for
    /// the batch (node-major `[nodes, count, features]`), so each weight is read once per batch
    /// rather than once per frame; the per-frame results equal [`Self::frame`]'s. Allocates
    /// nothing. [`Self::vertices`], [`Self::deformation`] and the streaming window are not
    /// updated by it; the frames' inputs and posing run in parallel (one scratch per frame).
    pub fn frames(&mut self, frames: &[Vec<f32>], t0: usize, count: usize) -> Result<&[Vec3]> {
        let capacity = self.batch_capacity();
        if count == 0 || count > capacity {
            return Err(RuntimeError::Shape {
                what: "frames per batch (1 ..= batch capacity)",
                expected: capacity,
                got: count,
            });
        }
        let t0_time = Instant::now();
        let (k, n) = (self.rotations.len(), self.displacements.len());
        let (ge, gd) = (self.eg_in.len() / k.max(1), self.delta_in.len() / n.max(1));
        let (inputs, character) = (&self.inputs, &self.character);
        let fb = inputs.frames_before();
        if t0 + count > frames.len() {
            return Err(ddc_motion::MotionError::IndexOutOfRange {
                what: "window frame",
                index: t0 + count - 1,
                bound: frames.len(),
            }
            .into());
        }
        if !self.posed.is_empty() && fb < MAX_WINDOW {
            // Each raw frame of the batch's windows is skinned once (`ddc_motion::posed`).
            let lo = t0.saturating_sub(fb);
            self.posed[..t0 + count - lo]
                .par_iter_mut()
                .enumerate()
                .try_for_each(|(i, p)| inputs.pose_frame_into(character, &frames[lo + i], p))?;
            let posed = &self.posed;
            self.slots[..count]
                .par_iter_mut()
                .enumerate()
                .try_for_each(|(j, f)| -> Result<()> {
                    let t = t0 + j;
                    f.ws.raw.fill(frames, t)?;
                    let mut rows = [&posed[0]; MAX_WINDOW];
                    for (row, u) in rows.iter_mut().zip(window_frame_indices(t, fb)) {
                        *row = &posed[u - lo];
                    }
                    inputs.geometry_from_posed_into(
                        character,
                        &mut f.ws,
                        &rows[..fb + 1],
                        &mut f.eg_in,
                        &mut f.delta_in,
                    )?;
                    Ok(())
                })?;
        } else {
            // The frames are independent: their inputs (and below, their posing) run in
            // parallel.
            self.slots[..count]
                .par_iter_mut()
                .enumerate()
                .try_for_each(|(j, f)| -> Result<()> {
                    f.ws.raw.fill(frames, t0 + j)?;
                    inputs.geometry_from_workspace_into(
                        character,
                        &mut f.ws,
                        &mut f.eg_in,
                        &mut f.delta_in,
                    )?;
                    Ok(())
                })?;
        }
        for (j, f) in self.slots[..count].iter().enumerate() {
            interleave(&f.eg_in, ge, count, j, &mut self.eg_batch);
            interleave(&f.delta_in, gd, count, j, &mut self.delta_batch);
        }
        let t1 = Instant::now();
        // The networks are independent: EGNet (500 nodes, too small to split well over the
        // threads) runs beside DeltaNet; each stage time is its own, the two overlap.
        let (egnet, deltanet) = (&mut self.egnet, &mut self.deltanet);
        let (eg_in, delta_in) = (&self.eg_batch[..k * count * ge], &self.delta_batch);
        let (eg, delta) = rayon::join(
            || -> Result<(&[f32], Duration)> {
                let out = egnet.run_batch(eg_in, count)?;
                Ok((out, t1.elapsed()))
            },
            || -> Result<Option<(&[f32], Duration)>> {
                let Some(d) = deltanet else { return Ok(None) };
                let out = d.run_batch(&delta_in[..n * count * gd], count)?;
                Ok(Some((out, t1.elapsed())))
            },
        );
        let (eg, eg_time) = eg?;
        let delta = delta?;
        let delta_time = delta.map_or(Duration::ZERO, |(_, d)| d);
        let delta = delta.map(|(out, _)| out);
        let t3 = Instant::now();
        let skinning = self.skinning;
        self.slots[..count]
            .par_iter_mut()
            .zip(self.batch_vertices[..count * n].par_chunks_mut(n.max(1)))
            .enumerate()
            .try_for_each(|(j, (f, vertices))| -> Result<()> {
                for (i, (a, t)) in f.rotations.iter_mut().zip(&mut f.translations).enumerate() {
                    let row = &eg[(i * count + j) * 6..(i * count + j + 1) * 6];
                    *a = Vec3::new(row[0], row[1], row[2]);
                    *t = Vec3::new(row[3], row[4], row[5]);
                }
                if let Some(out) = delta {
                    for (i, v) in f.displacements.iter_mut().enumerate() {
                        let row = &out[(i * count + j) * 3..(i * count + j + 1) * 3];
                        *v = Vec3::new(row[0], row[1], row[2]);
                    }
                }
                let deformation = Deformation {
                    rotations: &f.rotations,
                    translations: &f.translations,
                    displacements: if delta.is_some() {
                        &f.displacements
                    } else {
                        &[]
                    },
                };
                character.pose_into(
                    f.ws.raw.current(),
                    Vec3::ZERO,
                    Some(&deformation),
                    skinning,
                    &mut f.pose,
                    vertices,
                )?;
                Ok(())
            })?;
        let t4 = Instant::now();
        let s = &mut self.times;
        s.frames += count as u64;
        s.inputs += t1 - t0_time;
        s.egnet += eg_time;
        s.deltanet += delta_time;
        s.pose += t4 - t3;
        Ok(&self.batch_vertices[..count * n])
    }
}
