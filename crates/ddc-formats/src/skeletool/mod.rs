//! The Skeletool text formats used by DynaCap/DeepCap-style captures: `.character`,
//! `.skeleton`, `.motion` (plain and normalised), `.skin`, `.calibration`,
//! `segmentation.txt`, and ddc's `.graph` (the embedded graph). Files are in millimetres; everything returned is in metres (see each
//! reader for the exact conversions). Writers invert the readers and write atomically.

mod calibration;
mod character;
mod graph;
mod motion;
mod segmentation;
mod skeleton;
mod skin;

pub use calibration::{read_calibration, write_calibration};
pub use character::{
    read_character, write_character, CharacterFiles, CharacterPaths, SEGMENTATION_FILE,
};
pub use graph::{read_graph, write_graph, GraphFile, MAX_GRAPH_NODES};
pub use motion::{
    read_motion, read_motion_windows, write_motion, write_motion_windows, MotionWindows,
    SKELETOOL_FPS,
};
pub use segmentation::{read_segmentation, write_segmentation, MAX_LABEL};
pub use skeleton::{parse_skeleton, read_skeleton, write_skeleton};
pub use skin::{read_skin, resolve_bones, write_skin, MAX_INFLUENCES};

use ddc_core::error::Result;
use std::path::Path;

/// Shortest text that parses back to the same `f32`.
pub(crate) fn fmt_f32(v: f32) -> String {
    // `{}` on f32 is the shortest round-tripping decimal; normalise -0 for tidier files.
    if v == 0.0 {
        "0".to_string()
    } else {
        v.to_string()
    }
}

/// Writes `text` to `path` atomically.
pub(crate) fn write_lines(path: &Path, text: &str) -> Result<()> {
    ddc_core::atomic::write_atomic(path, |w| w.write_all(text.as_bytes()))
}
