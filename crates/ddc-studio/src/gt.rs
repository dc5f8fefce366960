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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_bad_input() {
        let frames = vec![
            vec![Vec3::new(1.0, 2.0, 3.0), Vec3::new(-0.5, 0.25, 1e-3)],
            vec![Vec3::ZERO, Vec3::splat(7.5)],
        ];
        let b = encode(&frames, 40);
        assert_eq!(b.len(), 24 + 2 * 2 * 12);
        let d = decode(&b).unwrap();
        assert_eq!(d.first_frame, 40);
        assert_eq!(d.frames, frames);
        assert!(decode(&b[..b.len() - 1]).is_err());
        assert!(decode(b"not a ground truth file at all").is_err());
        let mut huge = b.clone();
        huge[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode(&huge).is_err());
    }
}
