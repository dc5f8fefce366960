//! Distance images `D_c` (distance in pixels to the nearest contour pixel of the mask, the
//! image the silhouette loss samples) cached on disk: computing them is the only costly part
//! of preparing a view, and the masks never change.
//!
//! Cache file (`<cache>/distance/<W>x<H>/<camera>/f_<frame>.dt`), little-endian:
//! `b"DDCDT001"`, `u32 width`, `u32 height`, `u64` byte length and `u64` modification time
//! (nanoseconds since the epoch) of the source mask, then `f32 × W·H` row-major (`+inf` for a
//! mask without contour). A file whose size or source stamp disagrees is recomputed. Writes
//! are atomic (temporary file, then rename), so concurrent loaders at worst compute twice.

use super::error::{CaptureError, Result};
use ddc_formats::capture::PathGuard;
use ddc_render::{dt, GrayImage, Image, Mask};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

const MAGIC: &[u8; 8] = b"DDCDT001";
const HEADER: usize = 8 + 4 + 4 + 8 + 8;

/// How many distance images were computed and how many were read back from the cache.
#[derive(Debug, Default)]
pub struct CacheCounters {
    computed: AtomicUsize,
    reused: AtomicUsize,
}

/// A snapshot of [`CacheCounters`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CacheStats {
    /// Distance transforms computed (and written to the cache).
    pub computed: usize,
    /// Distance images read back from the cache.
    pub reused: usize,
}

impl CacheCounters {
    /// The counts so far.
    pub fn stats(&self) -> CacheStats {
        CacheStats {
            computed: self.computed.load(Ordering::Relaxed),
            reused: self.reused.load(Ordering::Relaxed),
        }
    }
}

/// Identity of the source mask file: byte length and modification time.
pub(crate) fn stamp(path: &Path) -> Result<(u64, u64)> {
    let md = std::fs::metadata(path).map_err(|e| CaptureError::io(path, &e))?;
    let mtime = md
        .modified()
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos() as u64);
    Ok((md.len(), mtime))
}

/// The cache file of one view.
pub(crate) fn cache_path(cache: &Path, size: (u32, u32), camera: &str, frame: i64) -> PathBuf {
    cache
        .join("distance")
        .join(format!("{}x{}", size.0, size.1))
        .join(camera)
        .join(format!("f_{frame}.dt"))
}

/// `D_c` for `mask` (already at training resolution), from `file` when it holds a valid entry
/// for `source` (the mask's stamp), else computed with [`dt::contour_distance`] and written.
pub(crate) fn distance_image(
    mask: &Mask,
    file: &Path,
    source: (u64, u64),
    guard: &PathGuard,
    counters: &CacheCounters,
) -> Result<GrayImage> {
    let file = guard.check(file)?;
    if let Some(d) = read(&file, mask.width, mask.height, source) {
        counters.reused.fetch_add(1, Ordering::Relaxed);
        return Ok(d);
    }
    let d = dt::contour_distance(mask);
    write(&file, &d, source)?;
    counters.computed.fetch_add(1, Ordering::Relaxed);
    Ok(d)
}

/// The cached image, or `None` when missing, stale or malformed (then it is recomputed).
fn read(file: &Path, w: u32, h: u32, source: (u64, u64)) -> Option<GrayImage> {
    let bytes = std::fs::read(file).ok()?;
    let n = w as usize * h as usize;
    if bytes.len() != HEADER + 4 * n || &bytes[..8] != MAGIC {
        return None;
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap_or([0; 4]));
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]));
    if (u32_at(8), u32_at(12)) != (w, h) || (u64_at(16), u64_at(24)) != source {
        return None;
    }
    let data = bytes[HEADER..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Some(Image {
        width: w,
        height: h,
        data,
    })
}

fn write(file: &Path, d: &GrayImage, source: (u64, u64)) -> Result<()> {
    if let Some(dir) = file.parent() {
        std::fs::create_dir_all(dir).map_err(|e| CaptureError::io(dir, &e))?;
    }
    let mut bytes = Vec::with_capacity(HEADER + 4 * d.data.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&d.width.to_le_bytes());
    bytes.extend_from_slice(&d.height.to_le_bytes());
    bytes.extend_from_slice(&source.0.to_le_bytes());
    bytes.extend_from_slice(&source.1.to_le_bytes());
    for v in &d.data {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    // A cache entry can be computed again: no fsync (see ddc_core::atomic).
    ddc_core::atomic::write_atomic_bytes_unsynced(file, &bytes)?;
    Ok(())
}
