//! `.motion` files (Skeletool Motion File V1.0): one line `frameIdx dof_0 … dof_{D-1}` per
//! frame, values in DOF units (radians; translations in metres, which the skeleton's DOF
//! weights convert). Also the "normalised" variant holding three rows per frame
//! (`[t-2, t-1, t]`, translation and rotate-y re-expressed relative to frame `t`).

use super::{fmt_f32, write_lines};
use crate::text::{Line, LineReader};
use ddc_core::error::Result;
use ddc_core::{ErrorKind, InputError, Location, Motion};
use std::fmt::Write as _;
use std::path::Path;

const HEADER: &str = "Skeletool Motion File V1.0";

/// Frame rate given to Skeletool motions, which carry none.
pub const SKELETOOL_FPS: f32 = 25.0;

/// A normalised motion: per frame `t` a window of three DOF rows `[t-2, t-1, t]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MotionWindows {
    /// Frames per second ([`SKELETOOL_FPS`] when read from a file).
    pub fps: f32,
    /// The frame index column of the three rows of each window.
    pub row_ids: Vec<[i64; 3]>,
    /// DOF values: `[windows][3][dofs]`.
    pub windows: Vec<[Vec<f32>; 3]>,
}

impl MotionWindows {
    /// The frame `t` of each window: the index of its last row.
    pub fn frame_ids(&self) -> Vec<i64> {
        self.row_ids.iter().map(|r| r[2]).collect()
    }

    /// Number of windows (frames).
    pub fn window_count(&self) -> usize {
        self.windows.len()
    }

    /// Number of DOFs per row.
    pub fn dof_count(&self) -> usize {
        self.windows.first().map_or(0, |w| w[0].len())
    }
}

/// Reads a plain `.motion` file. Frame indices must increase strictly (gaps are allowed: the
/// Skeletool writer skips invalid frames) and every line must hold the same number of values.
///
/// Errors: [`ErrorKind::BadHeader`], [`ErrorKind::CountMismatch`] (value count differs from the
/// first frame's), [`ErrorKind::InvalidValue`] (frame index not increasing),
/// [`ErrorKind::Syntax`] / [`ErrorKind::NonFinite`].
pub fn read_motion(path: &Path) -> Result<Motion> {
    let text = crate::text::read_text(path)?;
    let mut m = Motion {
        fps: SKELETOOL_FPS,
        ..Motion::default()
    };
    let mut prev: Option<i64> = None;
    for_each_row(path, &text, |l, id, values| {
        if let Some(p) = prev.filter(|&p| id <= p) {
            let msg = format!("frame index {id} does not follow {p}");
            return Err(l.error(ErrorKind::InvalidValue, "frameIdx", msg));
        }
        prev = Some(id);
        m.frame_ids.push(id);
        m.frames.push(values);
        Ok(())
    })?;
    Ok(m)
}

/// Reads the normalised variant: rows grouped in threes. Within a window the indices must not
/// decrease; the windows' frames (last row index) must increase strictly.
///
/// Errors as [`read_motion`], plus [`ErrorKind::Truncated`] when the row count is not a
/// multiple of three.
pub fn read_motion_windows(path: &Path) -> Result<MotionWindows> {
    let text = crate::text::read_text(path)?;
    let mut out = MotionWindows {
        fps: SKELETOOL_FPS,
        ..MotionWindows::default()
    };
    let mut ids = Vec::with_capacity(3);
    let mut rows = Vec::with_capacity(3);
    let mut last_line = 0;
    for_each_row(path, &text, |l, id, values| {
        last_line = l.number;
        if ids.last().is_some_and(|&p| id < p) {
            let msg = format!("row index {id} decreases within a window");
            return Err(l.error(ErrorKind::InvalidValue, "frameIdx", msg));
        }
        ids.push(id);
        rows.push(values);
        if ids.len() == 3 {
            if let Some(p) = out.row_ids.last().map(|r| r[2]).filter(|&p| id <= p) {
                let msg = format!("window frame {id} does not follow {p}");
                return Err(l.error(ErrorKind::InvalidValue, "frameIdx", msg));
            }
            out.row_ids.push([ids[0], ids[1], ids[2]]);
            let [a, b, c]: [Vec<f32>; 3] = std::mem::take(&mut rows)
                .try_into()
                .map_err(|_| l.error(ErrorKind::CountMismatch, "window", "three rows expected"))?;
            out.windows.push([a, b, c]);
            ids.clear();
        }
        Ok(())
    })?;
    if !ids.is_empty() {
        let msg = format!("last window has {} of 3 rows", ids.len());
        return Err(InputError::at_line(
            ErrorKind::Truncated,
            path,
            last_line + 1,
            "window",
            msg,
        ));
    }
    Ok(out)
}

/// Calls `f(line, frame index, values)` for every data line after checking the header and
/// that all lines hold as many values as the first.
fn for_each_row(
    path: &Path,
    text: &str,
    mut f: impl FnMut(&Line, i64, Vec<f32>) -> Result<()>,
) -> Result<()> {
    let mut r = LineReader::new(path, text);
    r.expect_header(HEADER)?;
    let mut width = None;
    while let Some(l) = r.next_line() {
        let w = *width.get_or_insert(l.len());
        if l.len() != w {
            let msg = format!("{} values, the first frame has {}", l.len() - 1, w - 1);
            return Err(l.error(ErrorKind::CountMismatch, "frame", msg));
        }
        let id = l.i64(0, "frameIdx")?;
        let values = (1..l.len())
            .map(|k| l.f32(k, "dof value"))
            .collect::<Result<Vec<_>>>()?;
        f(&l, id, values)?;
    }
    Ok(())
}

/// Writes a plain `.motion` file. Frame indices are `motion.frame_ids` when it has one per
/// frame, else `0, 1, …`. [`ErrorKind::InvalidValue`] when frames differ in length.
pub fn write_motion(path: &Path, motion: &Motion) -> Result<()> {
    let ids: Vec<i64> = if motion.frame_ids.len() == motion.frames.len() {
        motion.frame_ids.clone()
    } else {
        (0..motion.frames.len() as i64).collect()
    };
    let rows: Vec<(i64, &[f32])> = ids
        .iter()
        .copied()
        .zip(motion.frames.iter().map(Vec::as_slice))
        .collect();
    write_rows(path, &rows)
}

/// Writes the normalised three-rows-per-frame variant.
pub fn write_motion_windows(path: &Path, motion: &MotionWindows) -> Result<()> {
    if motion.row_ids.len() != motion.windows.len() {
        let msg = format!(
            "{} row id triples for {} windows",
            motion.row_ids.len(),
            motion.windows.len()
        );
        return Err(InputError::new(
            ErrorKind::InvalidValue,
            path,
            Location::File,
            "row_ids",
            msg,
        ));
    }
    let rows: Vec<(i64, &[f32])> = motion
        .row_ids
        .iter()
        .zip(&motion.windows)
        .flat_map(|(ids, w)| (0..3).map(move |k| (ids[k], w[k].as_slice())))
        .collect();
    write_rows(path, &rows)
}

fn write_rows(path: &Path, rows: &[(i64, &[f32])]) -> Result<()> {
    if let Some((k, (_, r))) = rows
        .iter()
        .enumerate()
        .find(|(_, (_, r))| r.len() != rows[0].1.len())
    {
        let msg = format!(
            "row {k} has {} values, row 0 has {}",
            r.len(),
            rows[0].1.len()
        );
        return Err(InputError::new(
            ErrorKind::InvalidValue,
            path,
            Location::File,
            "frames",
            msg,
        ));
    }
    let mut s = format!("{HEADER}\n");
    for (id, values) in rows {
        let _ = write!(s, "{id}");
        for v in values.iter() {
            let _ = write!(s, " {}", fmt_f32(*v));
        }
        s.push('\n');
    }
    write_lines(path, &s)
}
