//! The ground-truth file format: one compact little-endian binary per motion,
//! `groundTruth/<motion>.gtmesh`, holding every template vertex's position per frame.
//!
//! ```text
//! bytes 0..8    magic "DDCGT\0\x01\0"
//! bytes 8..12   u32 frame count F
//! bytes 12..16  u32 vertex count N
//! bytes 16..20  i64-low u32 first global frame index (frames are consecutive)
//! bytes 20..24  u32 reserved (0)
//! then F × N × 3 f32: positions in metres, frame-major
//! ```

use crate::{Result, StudioError};
use glam::Vec3;
use std::path::Path;

/// The 8-byte magic of a ground-truth file.
pub const MAGIC: &[u8; 8] = b"DDCGT\0\x01\0";

/// Encodes `frames: [F][N]` whose first frame has global index `first`.
pub fn encode(frames: &[Vec<Vec3>], first: u32) -> Vec<u8> {
    let n = frames.first().map_or(0, Vec::len);
    let mut b = Vec::with_capacity(24 + frames.len() * n * 12);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&(frames.len() as u32).to_le_bytes());
    b.extend_from_slice(&(n as u32).to_le_bytes());
    b.extend_from_slice(&first.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    for f in frames {
        for p in f.iter().take(n) {
            for c in p.to_array() {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    b
}

/// A decoded ground-truth file.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruthFile {
    /// Global index of the first frame.
    pub first_frame: u32,
    /// Positions `[F][N]`, metres.
    pub frames: Vec<Vec<Vec3>>,
}

/// Decodes bytes written by [`encode`]; [`StudioError::Invalid`] on a bad header or size.
pub fn decode(bytes: &[u8]) -> Result<GroundTruthFile> {
    let bad = |m: &str| StudioError::Invalid(format!("ground truth: {m}"));
    if bytes.len() < 24 || &bytes[..8] != MAGIC {
        return Err(bad("bad magic"));
    }
    let u = |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let (f, n, first) = (u(8) as usize, u(12) as usize, u(16));
    let need = f
        .checked_mul(n)
        .and_then(|x| x.checked_mul(12))
        .and_then(|x| x.checked_add(24));
    if need != Some(bytes.len()) {
        return Err(bad("size does not match the header"));
    }
    let fl = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let frames = (0..f)
        .map(|k| {
            (0..n)
                .map(|i| {
                    let o = 24 + (k * n + i) * 12;
                    Vec3::new(fl(o), fl(o + 4), fl(o + 8))
                })
                .collect()
        })
        .collect();
    Ok(GroundTruthFile {
        first_frame: first,
        frames,
    })
}

/// Reads a ground-truth file.
pub fn read(path: &Path) -> Result<GroundTruthFile> {
    let bytes = std::fs::read(path).map_err(|e| StudioError::io(path, e))?;
    decode(&bytes)
}
