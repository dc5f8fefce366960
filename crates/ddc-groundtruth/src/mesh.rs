//! The ground-truth mesh file: one compact little-endian binary per motion,
//! `groundTruth/<motion>.gtmesh`, holding every template vertex's position per frame.
//!
//! ```text
//! bytes 0..8    magic "DDCGT\0\x01\0"
//! bytes 8..12   u32 frame count F
//! bytes 12..16  u32 vertex count N
//! bytes 16..20  u32 global index of the first frame (frames are consecutive)
//! bytes 20..24  u32 reserved (0)
//! then F × N × 3 f32: positions in metres, frame-major
//! ```

use crate::error::{DecodeError, GroundTruthError, Result};
use glam::Vec3;
use std::path::Path;

/// The 8-byte magic of a ground-truth mesh file.
pub const MAGIC: &[u8; 8] = b"DDCGT\0\x01\0";

/// Extension of a ground-truth mesh file.
pub const MESH_EXTENSION: &str = "gtmesh";

/// Length of the header in bytes.
const HEADER: usize = 24;

/// Encodes `frames: [F][N]` whose first frame has global index `first`. Every frame is cut to
/// the vertex count of the first.
pub fn encode(frames: &[Vec<Vec3>], first: u32) -> Vec<u8> {
    let n = frames.first().map_or(0, Vec::len);
    let mut b = Vec::with_capacity(HEADER + frames.len() * n * 12);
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

/// A decoded ground-truth mesh file.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruthFile {
    /// Global index of the first frame.
    pub first_frame: u32,
    /// Vertex count N of every frame (from the header).
    pub vertices: usize,
    /// Positions `[F][N]`, metres.
    pub frames: Vec<Vec<Vec3>>,
}

impl GroundTruthFile {
    /// The vertices `[N]` at global frame index `frame_id`, `None` outside the file's frames.
    pub fn positions(&self, frame_id: i64) -> Option<&[Vec3]> {
        let k = usize::try_from(frame_id - self.first_frame as i64).ok()?;
        self.frames.get(k).map(Vec::as_slice)
    }
}

/// Decodes bytes written by [`encode`]: [`DecodeError::Truncated`] below the header,
/// [`DecodeError::Magic`], [`DecodeError::NoVertices`] for frames of zero vertices,
/// [`DecodeError::Size`] when the length is not the header's `24 + F·N·12` bytes (checked
/// before anything is allocated).
pub fn decode(bytes: &[u8]) -> std::result::Result<GroundTruthFile, DecodeError> {
    if bytes.len() < HEADER {
        return Err(DecodeError::Truncated { len: bytes.len() });
    }
    if &bytes[..8] != MAGIC {
        return Err(DecodeError::Magic);
    }
    let u = |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let (f, n, first) = (u(8) as usize, u(12) as usize, u(16));
    if n == 0 && f > 0 {
        // `vec![Vec::new(); f]` for F up to 2³² would be 100 GB of empty frames.
        return Err(DecodeError::NoVertices { frames: f });
    }
    let need = f
        .checked_mul(n)
        .and_then(|x| x.checked_mul(12))
        .and_then(|x| x.checked_add(HEADER));
    if need != Some(bytes.len()) {
        return Err(DecodeError::Size {
            frames: f,
            vertices: n,
            len: bytes.len(),
        });
    }
    let fl = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let frames = (0..f)
        .map(|k| {
            (0..n)
                .map(|i| {
                    let o = HEADER + (k * n + i) * 12;
                    Vec3::new(fl(o), fl(o + 4), fl(o + 8))
                })
                .collect()
        })
        .collect();
    Ok(GroundTruthFile {
        first_frame: first,
        vertices: n,
        frames,
    })
}

/// Reads a ground-truth mesh file.
pub fn read_mesh(path: &Path) -> Result<GroundTruthFile> {
    let bytes = ddc_core::input::read_bounded(path, ddc_core::input::MAX_BINARY_BYTES)
        .map_err(GroundTruthError::input)?;
    decode(&bytes).map_err(|source| GroundTruthError::Mesh {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes `frames: [F][N]` (first global frame index `first`) to `path` atomically
/// (temporary file, then rename): the bytes of [`encode`].
pub fn write_mesh(path: &Path, frames: &[Vec<Vec3>], first: u32) -> Result<()> {
    let bytes = encode(frames, first);
    ddc_core::atomic::write_atomic(path, |w| w.write_all(&bytes))
        .map_err(|e| GroundTruthError::write(path, e))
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
        assert_eq!((d.first_frame, d.vertices), (40, 2));
        assert_eq!(d.frames, frames);
        assert_eq!(d.positions(41), Some(frames[1].as_slice()));
        assert_eq!(d.positions(39), None);
        assert_eq!(d.positions(42), None);
        assert!(matches!(
            decode(&b[..b.len() - 1]),
            Err(DecodeError::Size {
                frames: 2,
                vertices: 2,
                len: 71
            })
        ));
        assert!(matches!(
            decode(b"not a ground truth file at all"),
            Err(DecodeError::Magic)
        ));
        assert!(matches!(
            decode(b"DDCGT"),
            Err(DecodeError::Truncated { len: 5 })
        ));
        let mut huge = b.clone();
        huge[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(decode(&huge), Err(DecodeError::Size { .. })));
    }

    /// Before the fix a header of 2³² − 1 frames of 0 vertices matched its 24-byte length and
    /// the decoder built 4 billion empty frames (about 100 GB) before failing.
    #[test]
    fn regression_gtmesh_zero_vertices_billions_of_frames() {
        let mut b = encode(&[], 0);
        b[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        let t = std::time::Instant::now();
        assert_eq!(
            decode(&b),
            Err(DecodeError::NoVertices {
                frames: u32::MAX as usize
            })
        );
        assert!(t.elapsed().as_secs_f64() < 0.5, "took {:?}", t.elapsed());
        assert_eq!(decode(&encode(&[], 3)).map(|d| d.frames.len()), Ok(0));
    }
}
