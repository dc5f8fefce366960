//! PNG input and atomic PNG output, with file errors as [`ddc_core::InputError`].
//!
//! Reading accepts whatever the `image` crate decodes (PNG, JPEG), 8 or 16 bits, grey or
//! colour; alpha is ignored. Writing is 8-bit PNG to a temporary file beside the target,
//! renamed over it only when complete, so a crash never leaves a half-written image.

use crate::image::{GrayImage, Image, Mask, RgbImage};
use ddc_core::{ErrorKind, InputError, Location};
use std::path::Path;

fn decode(path: &Path) -> Result<image::DynamicImage, InputError> {
    let reader = image::ImageReader::open(path).map_err(|e| InputError::io(path, &e))?;
    let reader = reader
        .with_guessed_format()
        .map_err(|e| InputError::io(path, &e))?;
    let img = reader.decode().map_err(|e| image_error(path, e))?;
    if img.width() == 0 || img.height() == 0 {
        return Err(InputError::new(
            ErrorKind::InvalidValue,
            path,
            Location::File,
            "size",
            "image has no pixels",
        ));
    }
    Ok(img)
}

fn image_error(path: &Path, e: image::ImageError) -> InputError {
    use image::ImageError as E;
    let kind = match &e {
        E::IoError(io) => return InputError::io(path, io),
        E::Unsupported(_) => ErrorKind::Unsupported,
        E::Decoding(_) => ErrorKind::BadHeader,
        E::Limits(_) | E::Parameter(_) => ErrorKind::InvalidValue,
        E::Encoding(_) => ErrorKind::Io,
    };
    InputError::new(kind, path, Location::File, "image", e.to_string())
}

/// Reads an image as linear RGB in `[0, 1]` (8-bit values / 255, 16-bit / 65535; grey is
/// replicated to three channels). No colour-space conversion is applied.
pub fn read_rgb(path: &Path) -> Result<RgbImage, InputError> {
    let img = decode(path)?.to_rgb32f();
    let (w, h) = img.dimensions();
    let data = img
        .into_raw()
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok(Image {
        width: w,
        height: h,
        data,
    })
}

/// Reads a mask: a pixel is foreground when its brightest colour channel is at least half
/// the range (≥ 128 of 255), so both 0/255 and 0/1-scaled-to-255 masks read as expected
/// and anti-aliased edges threshold at 50 %.
pub fn read_mask(path: &Path) -> Result<Mask, InputError> {
    let img = read_rgb(path)?;
    Ok(img.map(|p| p[0].max(p[1]).max(p[2]) >= 0.5 - 0.5 / 255.0))
}

/// Writes linear RGB in `[0, 1]` as an 8-bit PNG (`round(clamp(v, 0, 1) · 255)`; NaN
/// writes 0), atomically.
pub fn write_rgb_png(path: &Path, img: &RgbImage) -> Result<(), InputError> {
    check_len(path, img.data.len(), img.pixel_count())?;
    let bytes = img.to_rgb8();
    write_png(
        path,
        &bytes,
        img.width,
        img.height,
        image::ExtendedColorType::Rgb8,
    )
}

/// Writes a mask as an 8-bit grey PNG (255 foreground, 0 background), atomically.
pub fn write_mask_png(path: &Path, mask: &Mask) -> Result<(), InputError> {
    check_len(path, mask.data.len(), mask.pixel_count())?;
    let bytes: Vec<u8> = mask.data.iter().map(|&m| if m { 255 } else { 0 }).collect();
    write_png(
        path,
        &bytes,
        mask.width,
        mask.height,
        image::ExtendedColorType::L8,
    )
}

/// Writes a float image as an 8-bit grey PNG mapping `[0, max]` to `[0, 255]` (infinite
/// values write 255), atomically; for looking at depths and distance transforms.
pub fn write_gray_png(path: &Path, img: &GrayImage, max: f32) -> Result<(), InputError> {
    check_len(path, img.data.len(), img.pixel_count())?;
    let scale = if max > 0.0 && max.is_finite() {
        1.0 / max
    } else {
        1.0
    };
    let bytes: Vec<u8> = img.data.iter().map(|&v| to_u8(v * scale)).collect();
    write_png(
        path,
        &bytes,
        img.width,
        img.height,
        image::ExtendedColorType::L8,
    )
}

fn to_u8(v: f32) -> u8 {
    if v.is_nan() {
        0
    } else {
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    }
}

fn check_len(path: &Path, got: usize, want: usize) -> Result<(), InputError> {
    if got != want || want == 0 {
        return Err(InputError::new(
            ErrorKind::CountMismatch,
            path,
            Location::File,
            "pixels",
            format!("image buffer has {got} pixels, its size needs {want} (and at least 1)"),
        ));
    }
    Ok(())
}

fn write_png(
    path: &Path,
    bytes: &[u8],
    w: u32,
    h: u32,
    color: image::ExtendedColorType,
) -> Result<(), InputError> {
    use image::ImageEncoder;
    let mut encoded = Vec::new();
    image::codecs::png::PngEncoder::new(&mut encoded)
        .write_image(bytes, w, h, color)
        .map_err(|e| image_error(path, e))?;
    ddc_core::atomic::write_atomic_bytes(path, &encoded)
}
