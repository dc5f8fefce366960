//! [`PosedMemo`]: the raw frames of recent windows, posed once each, for
//! [`super::GeometryRuntime::frame`].
//!
//! A window of F + 1 frames shares F of them with the window of the next frame. Posing a raw
//! frame (`ddc_motion::posed`) is a function of its DOFs alone, so a frame whose DOFs equal a
//! remembered one's (bit for bit) re-uses that posing, and the result is the same whatever
//! was evaluated before: a frame costs one FK pass and skinning of one pose instead of F + 1.

use ddc_character::Character;
use ddc_motion::{MotionInputs, PosedFrame};

use crate::Result;

/// Posed raw frames with the DOFs they were posed from (F + 2 slots: a window's F + 1 rows
/// and the one that leaves as the next window enters).
pub(super) struct PosedMemo {
    keys: Vec<Vec<f32>>,
    frames: Vec<PosedFrame>,
    /// The call that last used each slot (0: empty).
    used: Vec<u64>,
    calls: u64,
}

impl PosedMemo {
    /// Slots for windows of `rows` frames of `dofs` DOFs (none when `rows` is 0).
    pub(super) fn new(character: &Character, rows: usize, dofs: usize) -> Self {
        let slots = if rows == 0 { 0 } else { rows + 1 };
        Self {
            keys: vec![vec![0.0; dofs]; slots],
            frames: vec![PosedFrame::new(character); slots],
            used: vec![0; slots],
            calls: 0,
        }
    }

    /// Whether there are slots.
    pub(super) fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The slot holding `dofs: [D]` posed, posing it into the least recently used slot that
    /// this call has not used when no slot holds it. Call [`Self::begin`] once per window.
    pub(super) fn slot(
        &mut self,
        inputs: &MotionInputs,
        character: &Character,
        dofs: &[f32],
    ) -> Result<usize> {
        let same = |k: &[f32]| {
            k.len() == dofs.len() && k.iter().zip(dofs).all(|(a, b)| a.to_bits() == b.to_bits())
        };
        let hit = (0..self.keys.len()).find(|&i| self.used[i] != 0 && same(&self.keys[i]));
        let i = match hit {
            Some(i) => i,
            None => {
                let free = (0..self.used.len())
                    .filter(|&i| self.used[i] != self.calls)
                    .min_by_key(|&i| self.used[i])
                    .unwrap_or(0);
                // Marked empty first: a failed posing leaves no stale key behind.
                self.used[free] = 0;
                inputs.pose_frame_into(character, dofs, &mut self.frames[free])?;
                self.keys[free].copy_from_slice(dofs);
                free
            }
        };
        self.used[i] = self.calls;
        Ok(i)
    }

    /// Starts a window.
    pub(super) fn begin(&mut self) {
        self.calls += 1;
    }

    /// The posed frame of slot `i`.
    pub(super) fn frame(&self, i: usize) -> &PosedFrame {
        &self.frames[i]
    }
}
