//! The fingerprint of a capture: what identifies it to a run, so `ddc train --resume` can
//! refuse to continue a run on another capture.

use super::error::Result;
use ddc_formats::capture::{Layout, PathGuard, MANIFEST_FILE};
use std::path::Path;

/// A 64-bit hash of the capture's `capture.toml` (when it has one) and its calibration file,
/// read through the ground-truth guard. Two captures with the same manifest and calibration
/// bytes have the same fingerprint; the studio's captures differ in their manifests (seed,
/// preset, motions) and calibrations.
pub fn capture_fingerprint(root: &Path) -> Result<u64> {
    let guard = PathGuard::new(root)?;
    let layout = Layout::discover(root, &guard)?;
    let mut h = ddc_core::hash::Fnv1a::default();
    match &layout.manifest {
        Some(_) => {
            h.write(b"manifest\0");
            h.write(&guard.read(&root.join(MANIFEST_FILE))?);
        }
        None => h.write(b"no manifest\0"),
    }
    h.write(b"\0calibration\0");
    h.write(&guard.read(&layout.calibration)?);
    Ok(h.finish())
}
