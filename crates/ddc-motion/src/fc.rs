//! The input of the fully connected ablation baseline (paper Sec. 4, "Ablation", the "Fully Connected" row): the normalised
//! motion angles of the window, `[(F+1)·D']`.
//!
//! Layout: frame-major, oldest first: element `f·D' + j` is DOF `dofs()[j]` of window row f.
//! [`FcLayout::without_global`] (the default choice) drops the four DOFs the geometry
//! normalisation rewrites (translation x, y, z and rotation y), D' = D − 4: the paper feeds
//! "normalized motion angles", and at the current frame those four are zero by construction.
//! [`FcLayout::all`] keeps them (D' = D), which keeps the root's relative velocity.

use crate::error::{check_len, MotionError, Result};
use crate::root::RootDofs;
use crate::window::Window;
use serde::{Deserialize, Serialize};

/// Which DOFs of a window the FC baseline sees, in order.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FcLayout {
    dof_count: usize,
    dofs: Vec<usize>,
}

impl FcLayout {
    /// Every DOF: D' = D.
    pub fn all(dof_count: usize) -> FcLayout {
        FcLayout {
            dof_count,
            dofs: (0..dof_count).collect(),
        }
    }

    /// Every DOF but the global translation and rotation y: D' = D − 4.
    pub fn without_global(dof_count: usize, root: &RootDofs) -> FcLayout {
        let global = root.global_dofs();
        FcLayout {
            dof_count,
            dofs: (0..dof_count).filter(|d| !global.contains(d)).collect(),
        }
    }

    /// An explicit DOF list (each < `dof_count`).
    pub fn from_dofs(dof_count: usize, dofs: Vec<usize>) -> Result<FcLayout> {
        if let Some(&bad) = dofs.iter().find(|&&d| d >= dof_count) {
            return Err(MotionError::IndexOutOfRange {
                what: "fc layout dof",
                index: bad,
                bound: dof_count,
            });
        }
        Ok(FcLayout { dof_count, dofs })
    }

    /// D, the DOF count of the windows it reads.
    pub fn dof_count(&self) -> usize {
        self.dof_count
    }

    /// The selected DOF indices `[D']`.
    pub fn dofs(&self) -> &[usize] {
        &self.dofs
    }

    /// D'.
    pub fn width(&self) -> usize {
        self.dofs.len()
    }

    /// (F+1)·D'.
    pub fn input_len(&self, frames_before: usize) -> usize {
        (frames_before + 1) * self.dofs.len()
    }

    /// The FC input of a normalised `window` into `out: [(F+1)·D']` (no allocation).
    pub fn features_into(&self, window: &Window, out: &mut [f32]) -> Result<()> {
        check_len("fc layout dofs (D)", self.dof_count, window.dof_count())?;
        check_len(
            "fc input buffer",
            self.input_len(window.frames_before()),
            out.len(),
        )?;
        let w = self.dofs.len();
        for (row, dst) in window.frames().zip(out.chunks_exact_mut(w.max(1))) {
            for (o, &d) in dst.iter_mut().zip(&self.dofs) {
                *o = row[d];
            }
        }
        Ok(())
    }

    /// [`FcLayout::features_into`], allocating.
    pub fn features(&self, window: &Window) -> Result<Vec<f32>> {
        let mut out = vec![0.0; self.input_len(window.frames_before())];
        self.features_into(window, &mut out)?;
        Ok(out)
    }
}
