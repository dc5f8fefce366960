//! Loading a glTF file's bytes, buffers and base-colour image with every length bounded
//! before it is allocated (the `gltf` crate's own `import` trusts the GLB header, reads any
//! path or `file:` URI a document names, and decodes every image).
//!
//! - The file itself is read through [`ddc_core::input::read_bounded`] (a regular file of at
//!   most [`MAX_BINARY_BYTES`]).
//! - A GLB's header and chunk lengths are checked against the file before the `gltf` crate
//!   sees it ([`check_glb`]): a length beyond the file is [`ErrorKind::Truncated`] at the
//!   [`Location::Byte`] of the length field.
//! - Buffers come from the BIN chunk, a `data:` URI (base64) or an external file; each must
//!   hold its declared `byteLength`, and all together at most [`MAX_BUFFER_BYTES`].
//! - External buffers and images resolve only to regular files inside the asset's folder
//!   ([`resolve_external`]): no URI scheme but `data:`, no absolute path, no `..`, no symlink
//!   leading out of the folder, no device.
//! - Only the base-colour image the importer uses is decoded, with the decoder's limits set
//!   to [`MAX_IMAGE_SIDE`] pixels per side and [`MAX_IMAGE_BYTES`] of decoded pixels.

use super::file_err;
use ddc_core::camera::MAX_IMAGE_SIDE;
use ddc_core::input::{read_bounded, MAX_BINARY_BYTES};
use ddc_core::{ErrorKind, InputError, Location};
use std::cell::Cell;
use std::io::Read;
use std::ops::Range;
use std::path::{Component, Path, PathBuf};

/// All buffers of one file together, bytes.
pub const MAX_BUFFER_BYTES: u64 = 1 << 30;

/// An encoded image file, bytes.
pub const MAX_IMAGE_FILE_BYTES: u64 = 256 << 20;

/// Decoded pixels of the base-colour image, bytes (RGBA8: 8192 × 8192).
pub const MAX_IMAGE_BYTES: u64 = 256 << 20;

/// The parsed document and its buffers (each padded to a multiple of four bytes).
pub(crate) struct Loaded {
    pub doc: gltf::Document,
    pub buffers: Vec<gltf::buffer::Data>,
    /// Accessor values decoded so far (see [`super::access::MAX_DECODED_VALUES`]).
    decoded: Cell<usize>,
}

impl Loaded {
    /// Counts `values` more decoded values; `Err(total)` past the limit.
    pub fn charge(&self, values: usize) -> Result<(), usize> {
        let total = self.decoded.get().saturating_add(values);
        self.decoded.set(total);
        if total > super::access::MAX_DECODED_VALUES {
            Err(total)
        } else {
            Ok(())
        }
    }
}

/// Reads `path` (`.gltf` or `.glb`), checks and parses it, and loads its buffers.
pub(crate) fn load(path: &Path) -> Result<Loaded, InputError> {
    let bytes = read_bounded(path, MAX_BINARY_BYTES)?;
    let (json, bin) = match bytes.get(..4) {
        Some(b"glTF") => {
            let (json, bin) = check_glb(path, &bytes)?;
            (&bytes[json], bin.map(|b| bytes[b].to_vec()))
        }
        _ => (&bytes[..], None),
    };
    let root: gltf::json::Root = gltf::json::deserialize::from_slice(json)
        .map_err(|e| file_err(ErrorKind::Syntax, path, "glTF JSON", e.to_string()))?;
    precheck(path, &root)?;
    let doc = gltf::Document::from_json(root).map_err(|e| super::map_gltf_error(path, e))?;
    let mut blob = bin;
    let mut total = 0u64;
    let mut buffers = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let field = format!("buffer {i}");
        let want = buffer.length();
        total = total.saturating_add(want as u64);
        if total > MAX_BUFFER_BYTES {
            let msg =
                format!("buffers of {total} bytes, more than the {MAX_BUFFER_BYTES} accepted");
            return Err(file_err(ErrorKind::TooLarge, path, &field, msg));
        }
        let mut data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                file_err(
                    ErrorKind::Truncated,
                    path,
                    &field,
                    "refers to the BIN chunk, which the file lacks (or another buffer took)",
                )
            })?,
            gltf::buffer::Source::Uri(uri) => match data_uri(path, uri, &field)? {
                Some(d) => d,
                None => read_prefix(&resolve_external(path, uri, &field)?, want as u64)?,
            },
        };
        if data.len() < want {
            let msg = format!("byteLength {want}, but its data has {} bytes", data.len());
            return Err(file_err(ErrorKind::Truncated, path, &field, msg));
        }
        while !data.len().is_multiple_of(4) {
            data.push(0);
        }
        buffers.push(gltf::buffer::Data(data));
    }
    Ok(Loaded {
        doc,
        buffers,
        decoded: Cell::new(0),
    })
}

/// Checks what the `gltf` crate's validation leaves out but its document API unwraps or
/// indexes (each a panic on a malformed file): the accessors a mesh primitive's attributes and
/// morph targets name (indexed by a validation hook before validation reports them), an
/// animation channel's target node and path, an image's `mimeType` beside its `bufferView`
/// and its `uri` without one.
fn precheck(path: &Path, root: &gltf::json::Root) -> Result<(), InputError> {
    use gltf::json::validation::Checked;
    let bad = |field: String, msg: String| file_err(ErrorKind::InvalidValue, path, &field, msg);
    let accessors = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let field = |what: &str| format!("meshes[{m}].primitives[{p}].{what}");
            let targets = prim
                .targets
                .iter()
                .flatten()
                .flat_map(|t| [t.positions, t.normals, t.tangents].into_iter().flatten());
            let indices = prim.attributes.values().copied().chain(targets);
            if let Some(a) = indices.map(|a| a.value()).find(|&a| a >= accessors) {
                let msg = format!("accessor {a}, the file has {accessors}");
                return Err(bad(field("attributes"), msg));
            }
        }
    }
    for (a, anim) in root.animations.iter().enumerate() {
        for (c, ch) in anim.channels.iter().enumerate() {
            let field = format!("animations[{a}].channels[{c}].target");
            if ch.target.node.value() >= root.nodes.len() {
                let msg = format!(
                    "node {}, the file has {}",
                    ch.target.node.value(),
                    root.nodes.len()
                );
                return Err(bad(field, msg));
            }
            if matches!(ch.target.path, Checked::Invalid) {
                return Err(bad(field, "unknown `path`".into()));
            }
        }
    }
    for (i, img) in root.images.iter().enumerate() {
        let ok = match img.buffer_view {
            Some(_) => img.mime_type.is_some(),
            None => img.uri.is_some(),
        };
        if !ok {
            let msg = "needs a `uri`, or a `bufferView` with a `mimeType`";
            return Err(bad(format!("images[{i}]"), msg.into()));
        }
    }
    Ok(())
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn byte_err(path: &Path, kind: ErrorKind, at: usize, field: &str, msg: String) -> InputError {
    InputError::new(kind, path, Location::Byte(at), field, msg)
}

/// Checks a GLB's 12-byte header and its chunk headers against the file's `bytes`; returns
/// the byte ranges of the JSON chunk's and (when there is one) the BIN chunk's data. Bytes
/// past the length the header states, and chunks after the BIN chunk, are ignored (as the
/// specification says of unknown chunks).
pub(crate) fn check_glb(
    path: &Path,
    bytes: &[u8],
) -> Result<(Range<usize>, Option<Range<usize>>), InputError> {
    let len = bytes.len();
    if len < 12 {
        let msg = format!("{len} bytes, shorter than the 12-byte GLB header");
        return Err(byte_err(path, ErrorKind::Truncated, 0, "GLB header", msg));
    }
    let version = u32_at(bytes, 4);
    if version != 2 {
        let msg = format!("GLB version {version}, only 2 is supported");
        return Err(byte_err(
            path,
            ErrorKind::Unsupported,
            4,
            "GLB version",
            msg,
        ));
    }
    let total = u32_at(bytes, 8) as usize;
    if total > len {
        let msg = format!("the header states {total} bytes, the file has {len}");
        return Err(byte_err(path, ErrorKind::Truncated, 8, "GLB length", msg));
    }
    if total < 20 {
        let msg = format!("the header states {total} bytes, too short for the JSON chunk");
        return Err(byte_err(path, ErrorKind::Truncated, 8, "GLB length", msg));
    }
    let mut at = 12;
    let mut chunk = 0;
    let mut ranges = Vec::with_capacity(2);
    while at < total {
        let field = if chunk == 0 {
            "JSON chunk"
        } else {
            "BIN chunk"
        };
        if total - at < 8 {
            let msg = format!("{} bytes left, a chunk header needs 8", total - at);
            return Err(byte_err(path, ErrorKind::Truncated, at, field, msg));
        }
        let length = u32_at(bytes, at) as usize;
        let ty = &bytes[at + 4..at + 8];
        let want: &[u8] = if chunk == 0 { b"JSON" } else { b"BIN\0" };
        if ty != want {
            let msg = format!(
                "chunk type {:?}, expected {:?}",
                String::from_utf8_lossy(ty),
                String::from_utf8_lossy(want)
            );
            return Err(byte_err(path, ErrorKind::BadHeader, at + 4, field, msg));
        }
        if length > total - at - 8 {
            let msg = format!(
                "chunk length {length} beyond the {} bytes the GLB has after it",
                total - at - 8
            );
            return Err(byte_err(path, ErrorKind::Truncated, at, field, msg));
        }
        ranges.push(at + 8..at + 8 + length);
        at += 8 + length;
        chunk += 1;
        if chunk == 2 {
            break;
        }
    }
    let mut ranges = ranges.into_iter();
    Ok((ranges.next().unwrap_or(20..20), ranges.next()))
}

/// The bytes of a `data:` URI (`data:[<media type>];base64,<data>`), `None` for any other URI.
fn data_uri(path: &Path, uri: &str, field: &str) -> Result<Option<Vec<u8>>, InputError> {
    let Some(rest) = uri.strip_prefix("data:") else {
        return Ok(None);
    };
    let Some((_, b64)) = rest.split_once(";base64,") else {
        let msg = "a data URI that is not base64";
        return Err(file_err(ErrorKind::Unsupported, path, field, msg));
    };
    base64_decode(b64).map(Some).map_err(|k| {
        let msg = format!("invalid base64 at character {k} of the data URI");
        file_err(ErrorKind::Syntax, path, field, msg)
    })
}

/// Standard base64 (RFC 4648, `+/`, padding optional); `Err(index)` of the first bad
/// character.
pub(crate) fn base64_decode(s: &str) -> Result<Vec<u8>, usize> {
    let s = s.as_bytes();
    let body = s.strip_suffix(b"==").or(s.strip_suffix(b"=")).unwrap_or(s);
    if body.len() % 4 == 1 {
        return Err(body.len() - 1);
    }
    let mut out = Vec::with_capacity(body.len() / 4 * 3 + 2);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, &c) in body.iter().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return Err(i),
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

/// `%XX` escapes of a relative URI decoded; `None` for a bad escape or non-UTF-8 result.
pub(crate) fn percent_decode(uri: &str) -> Option<String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The file an external URI of the asset `path` names: a relative path (percent-decoded)
/// inside the asset's folder that is a regular file. [`ErrorKind::Unsupported`] for a URI
/// scheme (`file:`, `http:`, …); [`ErrorKind::InvalidValue`] for an absolute path, a `..`
/// component, or a path (symlinks followed) leading out of the folder;
/// [`ErrorKind::MissingFile`] when it does not exist; [`ErrorKind::Io`] for a folder or device.
pub(crate) fn resolve_external(path: &Path, uri: &str, field: &str) -> Result<PathBuf, InputError> {
    let bad = |kind, msg: String| file_err(kind, path, field, format!("uri `{uri}`: {msg}"));
    if uri.contains(':') {
        let msg = "only data: URIs and relative paths inside the asset's folder are read";
        return Err(bad(ErrorKind::Unsupported, msg.into()));
    }
    let rel = percent_decode(uri)
        .ok_or_else(|| bad(ErrorKind::Syntax, "bad %-escape or not UTF-8".into()))?;
    let rel = rel.replace('\\', "/");
    let rel_path = Path::new(&rel);
    let escapes = rel.is_empty()
        || rel.contains('\0')
        || rel_path
            .components()
            .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir));
    if escapes {
        let msg = "an absolute path or `..` would leave the asset's folder";
        return Err(bad(ErrorKind::InvalidValue, msg.into()));
    }
    let dir = path.parent().unwrap_or(Path::new(""));
    let full = dir.join(rel_path);
    // Errors name the glTF file (whose field is wrong) and, in the message, the path tried.
    let os = |e: std::io::Error| {
        let kind = InputError::io(&full, &e).kind;
        bad(kind, format!("{}: {e}", full.display()))
    };
    let meta = std::fs::metadata(&full).map_err(os)?;
    if !meta.is_file() {
        let what = ddc_core::input::not_regular(&full, &meta).message;
        return Err(bad(ErrorKind::Io, format!("{}: {what}", full.display())));
    }
    // A symlink inside the folder may still point out of it.
    let base = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    match (std::fs::canonicalize(base), std::fs::canonicalize(&full)) {
        (Ok(b), Ok(f)) if f.starts_with(&b) => Ok(full),
        (Ok(_), Ok(f)) => Err(bad(
            ErrorKind::InvalidValue,
            format!("resolves to {}, outside the asset's folder", f.display()),
        )),
        (Err(e), _) | (_, Err(e)) => Err(os(e)),
    }
}

/// The first `want` bytes of the regular file `file` (its whole content when shorter: the
/// caller reports the shortfall); never more than [`MAX_BUFFER_BYTES`].
fn read_prefix(file: &Path, want: u64) -> Result<Vec<u8>, InputError> {
    let want = want.min(MAX_BUFFER_BYTES);
    let f = std::fs::File::open(file).map_err(|e| InputError::io(file, &e))?;
    let len = f.metadata().map(|m| m.len()).unwrap_or(0);
    let mut data = Vec::with_capacity(len.min(want) as usize);
    f.take(want)
        .read_to_end(&mut data)
        .map_err(|e| InputError::io(file, &e))?;
    Ok(data)
}

/// The decoded base-colour image `index` of the document as RGBA8 (16-bit channels keep
/// their high byte, floats are clamped), and the file it came from when it is external.
pub(crate) fn texture(
    path: &Path,
    loaded: &Loaded,
    index: usize,
) -> Result<(image::RgbaImage, Option<PathBuf>), InputError> {
    let field = format!("image {index}");
    let err = |kind, msg: String| file_err(kind, path, &field, msg);
    let Some(img) = loaded.doc.images().nth(index) else {
        return Err(err(ErrorKind::IndexOutOfRange, "no such image".into()));
    };
    let (encoded, mime, file): (Vec<u8>, Option<&str>, Option<PathBuf>) = match img.source() {
        gltf::image::Source::View { view, mime_type } => {
            let buf = &loaded.buffers[view.buffer().index()].0;
            let (start, len) = (view.offset(), view.length());
            let Some(bytes) = start.checked_add(len).and_then(|end| buf.get(start..end)) else {
                let msg = format!(
                    "bufferView {} ({len} bytes at {start}) beyond its {}-byte buffer",
                    view.index(),
                    buf.len()
                );
                return Err(err(ErrorKind::Truncated, msg));
            };
            (bytes.to_vec(), Some(mime_type), None)
        }
        gltf::image::Source::Uri { uri, mime_type } => match data_uri(path, uri, &field)? {
            Some(d) => (d, mime_type, None),
            None => {
                let f = resolve_external(path, uri, &field)?;
                (read_bounded(&f, MAX_IMAGE_FILE_BYTES)?, mime_type, Some(f))
            }
        },
    };
    let by_name = file
        .as_ref()
        .and_then(|f| f.extension())
        .and_then(image::ImageFormat::from_extension);
    let format = match mime {
        Some("image/png") => Some(image::ImageFormat::Png),
        Some("image/jpeg") => Some(image::ImageFormat::Jpeg),
        _ => by_name.or_else(|| image::guess_format(&encoded).ok()),
    };
    let format = match format {
        Some(f @ (image::ImageFormat::Png | image::ImageFormat::Jpeg)) => f,
        _ => {
            return Err(err(
                ErrorKind::Unsupported,
                "not a PNG or JPEG image".into(),
            ))
        }
    };
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(&encoded), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(MAX_IMAGE_BYTES);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| {
        let kind = match e {
            image::ImageError::Limits(_) => ErrorKind::TooLarge,
            image::ImageError::Unsupported(_) => ErrorKind::Unsupported,
            _ => ErrorKind::Syntax,
        };
        err(kind, format!("{format:?}: {e}"))
    })?;
    let pixels = u64::from(decoded.width()) * u64::from(decoded.height());
    if pixels * 4 > MAX_IMAGE_BYTES {
        let msg = format!(
            "{}×{} pixels, more than {MAX_IMAGE_BYTES} bytes as RGBA",
            decoded.width(),
            decoded.height()
        );
        return Err(err(ErrorKind::TooLarge, msg));
    }
    let rgba = to_rgba(decoded)
        .ok_or_else(|| err(ErrorKind::Unsupported, "unsupported pixel format".into()))?;
    Ok((rgba, file))
}

/// RGBA8 of a decoded image: 16-bit channels keep their high byte, float channels are
/// clamped to [0, 1] and rounded (what the `gltf` crate's pixel data gave before).
fn to_rgba(img: image::DynamicImage) -> Option<image::RgbaImage> {
    use image::DynamicImage as D;
    let (w, h) = (img.width(), img.height());
    let hi = |v: u16| (v >> 8) as u8;
    let fl = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    let px: Vec<u8> = match img {
        D::ImageLuma8(i) => i.pixels().flat_map(|p| [p[0], p[0], p[0], 255]).collect(),
        D::ImageLumaA8(i) => i.pixels().flat_map(|p| [p[0], p[0], p[0], p[1]]).collect(),
        D::ImageRgb8(i) => i.pixels().flat_map(|p| [p[0], p[1], p[2], 255]).collect(),
        D::ImageRgba8(i) => return Some(i),
        D::ImageLuma16(i) => i
            .pixels()
            .flat_map(|p| [hi(p[0]), hi(p[0]), hi(p[0]), 255])
            .collect(),
        D::ImageLumaA16(i) => i
            .pixels()
            .flat_map(|p| [hi(p[0]), hi(p[0]), hi(p[0]), hi(p[1])])
            .collect(),
        D::ImageRgb16(i) => i
            .pixels()
            .flat_map(|p| [hi(p[0]), hi(p[1]), hi(p[2]), 255])
            .collect(),
        D::ImageRgba16(i) => i.pixels().flat_map(|p| p.0.map(hi)).collect(),
        D::ImageRgb32F(i) => i
            .pixels()
            .flat_map(|p| [fl(p[0]), fl(p[1]), fl(p[2]), 255])
            .collect(),
        D::ImageRgba32F(i) => i.pixels().flat_map(|p| p.0.map(fl)).collect(),
        _ => return None,
    };
    image::RgbaImage::from_raw(w, h, px)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_with_and_without_padding() {
        assert_eq!(base64_decode("TWFu").unwrap(), b"Man");
        assert_eq!(base64_decode("TWE=").unwrap(), b"Ma");
        assert_eq!(base64_decode("TWE").unwrap(), b"Ma");
        assert_eq!(base64_decode("TQ==").unwrap(), b"M");
        assert_eq!(base64_decode("").unwrap(), b"");
        assert_eq!(base64_decode("TW!u"), Err(2));
        assert_eq!(base64_decode("TWFuT"), Err(4));
    }

    #[test]
    fn percent_escapes_decode_and_bad_ones_are_refused() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("a%2"), None);
        assert_eq!(percent_decode("%zz"), None);
        assert_eq!(percent_decode("%ff"), None);
    }
}
