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
    let mut h = Fnv::default();
    match &layout.manifest {
        Some(_) => {
            h.write(b"manifest\0");
            h.write(&guard.read(&root.join(MANIFEST_FILE))?);
        }
        None => h.write(b"no manifest\0"),
    }
    h.write(b"\0calibration\0");
    h.write(&guard.read(&layout.calibration)?);
    Ok(h.0)
}

/// FNV-1a, 64 bits.
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
}
