//! Motion windows M_t = {S_{t−F}, …, S_t} (paper Sec. 3.2).
//!
//! A [`Window`] holds F+1 DOF vectors of length D, **oldest first**: row f (0 ≤ f ≤ F) is frame
//! t−F+f, so row F is the current frame t. Frames before the start of the sequence (t−F+f < 0)
//! repeat the first frame: the paper's networks always see F+1 poses, and a motion that "starts
//! at rest" has zero velocity, which a copy of frame 0 expresses.

use crate::error::{check_len, MotionError, Result};

/// F+1 DOF vectors, row-major `[(F+1), D]`, oldest first (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    frames_before: usize,
    dof_count: usize,
    values: Vec<f32>,
    /// False until the first [`Window::push`] (which then pads every row).
    primed: bool,
}

/// Frame indices of the window ending at frame `t`, oldest first: `[F+1]` values
/// `max(t−F+f, 0)` (first-frame padding).
pub fn window_frame_indices(t: usize, frames_before: usize) -> impl Iterator<Item = usize> {
    (0..=frames_before).map(move |f| (t + f).saturating_sub(frames_before))
}

impl Window {
    /// A zero window of `frames_before + 1` frames of `dof_count` DOFs.
    pub fn new(frames_before: usize, dof_count: usize) -> Window {
        Window {
            frames_before,
            dof_count,
            values: vec![0.0; (frames_before + 1) * dof_count],
            primed: false,
        }
    }

    /// The window ending at frame `t` of `frames: [T][≤ D]` (see [`Window::fill`]).
    pub fn from_frames(
        frames: &[Vec<f32>],
        t: usize,
        frames_before: usize,
        dof_count: usize,
    ) -> Result<Window> {
        let mut w = Window::new(frames_before, dof_count);
        w.fill(frames, t)?;
        Ok(w)
    }

    /// F, the number of frames before the current one.
    pub fn frames_before(&self) -> usize {
        self.frames_before
    }

    /// F+1, the number of rows.
    pub fn frame_count(&self) -> usize {
        self.frames_before + 1
    }

    /// D, the DOFs per row.
    pub fn dof_count(&self) -> usize {
        self.dof_count
    }

    /// All values, `[(F+1), D]` row-major, oldest first.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// All values, mutable, `[(F+1), D]`.
    pub fn values_mut(&mut self) -> &mut [f32] {
        &mut self.values
    }

    /// The rows, oldest first: F+1 slices `[D]`. (Empty rows when D = 0.)
    pub fn frames(&self) -> impl Iterator<Item = &[f32]> {
        let d = self.dof_count;
        (0..self.frame_count()).map(move |f| &self.values[f * d..(f + 1) * d])
    }

    /// Row `f` (0 = oldest, F = current), or `None` when f > F.
    pub fn frame(&self, f: usize) -> Option<&[f32]> {
        let d = self.dof_count;
        self.values.get(f * d..(f + 1) * d)
    }

    /// The current frame S_t (row F): `[D]`.
    pub fn current(&self) -> &[f32] {
        let d = self.dof_count;
        &self.values[self.frames_before * d..]
    }

    /// Overwrites row `f` with `dofs: [≤ D]` (missing trailing DOFs are zero, as in
    /// [`ddc_core::Skeleton::joint_params`]); rejects longer or non-finite vectors.
    pub fn set_frame(&mut self, f: usize, dofs: &[f32]) -> Result<()> {
        let d = self.dof_count;
        if f > self.frames_before {
            return Err(MotionError::IndexOutOfRange {
                what: "window row",
                index: f,
                bound: self.frame_count(),
            });
        }
        check_dofs(dofs, d)?;
        let row = &mut self.values[f * d..(f + 1) * d];
        row[..dofs.len()].copy_from_slice(dofs);
        row[dofs.len()..].fill(0.0);
        Ok(())
    }

    /// Fills the window ending at frame `t` of `frames: [T][≤ D]` with first-frame padding
    /// (no allocation). Errors when `t ≥ T` or a frame is too long or not finite.
    pub fn fill(&mut self, frames: &[Vec<f32>], t: usize) -> Result<()> {
        if t >= frames.len() {
            return Err(MotionError::IndexOutOfRange {
                what: "window frame",
                index: t,
                bound: frames.len(),
            });
        }
        for (f, src) in window_frame_indices(t, self.frames_before).enumerate() {
            self.set_frame(f, &frames[src])?;
        }
        self.primed = true;
        Ok(())
    }

    /// Streaming: shifts the window by one frame and appends `dofs: [≤ D]` as the current
    /// frame (no allocation). The first push after [`Window::new`] or [`Window::reset`] copies
    /// the frame into every row, which is the first-frame padding of [`Window::fill`].
    pub fn push(&mut self, dofs: &[f32]) -> Result<()> {
        check_dofs(dofs, self.dof_count)?;
        if self.primed {
            self.values.copy_within(self.dof_count.., 0);
            self.set_frame(self.frames_before, dofs)?;
        } else {
            for f in 0..self.frame_count() {
                self.set_frame(f, dofs)?;
            }
            self.primed = true;
        }
        Ok(())
    }

    /// Forgets the history: the next [`Window::push`] pads again.
    pub fn reset(&mut self) {
        self.primed = false;
    }

    /// Copies `other` into `self` (same F and D; no allocation).
    pub fn copy_from(&mut self, other: &Window) -> Result<()> {
        check_shape(self, other)?;
        self.values.copy_from_slice(&other.values);
        self.primed = other.primed;
        Ok(())
    }
}

/// `Err` unless both windows have the same F and D.
pub(crate) fn check_shape(a: &Window, b: &Window) -> Result<()> {
    check_len("window frames (F+1)", a.frame_count(), b.frame_count())?;
    check_len("window dofs (D)", a.dof_count(), b.dof_count())
}

fn check_dofs(dofs: &[f32], d: usize) -> Result<()> {
    if dofs.len() > d {
        return Err(MotionError::Length {
            what: "dof vector",
            expected: d,
            got: dofs.len(),
        });
    }
    match dofs.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(MotionError::Invalid {
            what: "dof vector",
            message: format!("dof {i} is {}", dofs[i]),
        }),
        None => Ok(()),
    }
}
