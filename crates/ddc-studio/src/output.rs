//! File output of a capture: preparing the folder, deterministic PNG writers. Every file is
//! written atomically through [`ddc_core::atomic`].

use crate::{Result, StudioError};
use ddc_formats::capture::{GROUND_TRUTH_DIR, IMAGES_DIR, MANIFEST_FILE, MASKS_DIR};
use std::path::Path;

/// Files and folders a capture consists of (removed first when overwriting).
pub(crate) const OUTPUTS: [&str; 7] = [
    "character",
    "cameras.calibration",
    "motions",
    IMAGES_DIR,
    MASKS_DIR,
    GROUND_TRUTH_DIR,
    MANIFEST_FILE,
];

/// Creates `out_dir`; a non-empty one is refused unless `overwrite`, which removes only the
/// entries a capture consists of ([`OUTPUTS`]) and leaves anything else in place.
pub(crate) fn prepare(out_dir: &Path, overwrite: bool) -> Result<()> {
    if out_dir.exists() {
        let mut entries = std::fs::read_dir(out_dir).map_err(|e| StudioError::io(out_dir, e))?;
        if entries.next().is_some() {
            if !overwrite {
                return Err(StudioError::NotEmpty(out_dir.to_path_buf()));
            }
            for name in OUTPUTS {
                let p = out_dir.join(name);
                let r = if p.is_dir() {
                    std::fs::remove_dir_all(&p)
                } else if p.exists() {
                    std::fs::remove_file(&p)
                } else {
                    Ok(())
                };
                r.map_err(|e| StudioError::io(&p, e))?;
            }
        }
    }
    std::fs::create_dir_all(out_dir).map_err(|e| StudioError::io(out_dir, e))
}

/// `create_dir_all` with a typed error.
pub(crate) fn mkdir(p: &Path) -> Result<()> {
    std::fs::create_dir_all(p).map_err(|e| StudioError::io(p, e))
}

/// Writes `bytes` to `path` atomically (temporary file, rename; no `fsync`: a capture can be
/// synthesised again, see [`ddc_core::atomic::write_atomic_bytes_unsynced`]).
pub(crate) fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(ddc_core::atomic::write_atomic_bytes_unsynced(path, bytes)?)
}

/// Encodes 8-bit pixels `raw` (`w × h`, `color` layout) as PNG; the encoder is deterministic.
pub(crate) fn write_png(
    path: &Path,
    raw: &[u8],
    w: u32,
    h: u32,
    color: image::ExtendedColorType,
) -> Result<()> {
    let mut bytes = Vec::new();
    // Fast deflate: captures hold tens of thousands of small images; the encoder stays
    // deterministic at every setting.
    let enc = image::codecs::png::PngEncoder::new_with_quality(
        &mut bytes,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Adaptive,
    );
    image::ImageEncoder::write_image(enc, raw, w, h, color).map_err(|e| StudioError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_bytes(path, &bytes)
}

pub(crate) fn write_rgb(path: &Path, img: &image::RgbImage) -> Result<()> {
    write_png(
        path,
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::Rgb8,
    )
}

pub(crate) fn write_gray(path: &Path, img: &image::GrayImage) -> Result<()> {
    write_png(
        path,
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::L8,
    )
}
