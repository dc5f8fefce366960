//! PLY meshes, ASCII and binary little-endian, positions in metres.
//!
//! Read: a `vertex` element with `x y z` and optionally `nx ny nz`, `red green blue` (integer
//! types are divided by their maximum, float colours kept) and per-vertex uvs (`u v`, `s t`,
//! `texture_u texture_v`, `texture_s texture_t`); a `face` element with a list
//! `vertex_indices` (or `vertex_index`) and optionally a per-corner `texcoord` list (MeshLab's
//! wedge uvs). Any scalar type (`char uchar short ushort int uint float double` and their
//! `int8`… spellings) may be used for any property; polygons are triangulated as fans; other
//! elements and properties are skipped. Big-endian files give [`ErrorKind::Unsupported`].
//! Errors in the header and in ASCII bodies carry line numbers, binary bodies byte offsets.

mod body;
mod header;
mod write;

use ddc_core::error::Result;
use ddc_core::{ErrorKind, InputError, Mesh};
use std::path::Path;

pub use write::write_ply;

/// How [`write_ply`] encodes the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyEncoding {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    BinaryLittleEndian,
}

/// Reads a PLY mesh (ASCII or binary little-endian); positions are taken as metres.
///
/// Errors: [`ErrorKind::BadHeader`] (not `ply`, unknown format, no `end_header`, no `x y z`),
/// [`ErrorKind::Unsupported`] (big-endian), [`ErrorKind::Syntax`] (unknown property type, bad
/// number), [`ErrorKind::Truncated`] (body shorter than declared), [`ErrorKind::CountMismatch`]
/// (ASCII element line with extra tokens, face with fewer than three corners, texcoord list not
/// two per corner), [`ErrorKind::IndexOutOfRange`] (face index), [`ErrorKind::NonFinite`];
/// nothing is reserved from the header's element counts (a header declaring billions of
/// vertices ends in [`ErrorKind::Truncated`] where the body ends), and a device, FIFO or file
/// over [`ddc_core::input::MAX_BINARY_BYTES`] is refused unread.
pub fn read_ply(path: &Path) -> Result<Mesh> {
    let data = ddc_core::input::read_bounded(path, ddc_core::input::MAX_BINARY_BYTES)?;
    let (header_len, header) = header::split_header(path, &data)?;
    let text = std::str::from_utf8(header).map_err(|_| {
        InputError::at_line(ErrorKind::Syntax, path, 1, "header", "header is not ASCII")
    })?;
    let (binary, elements, header_lines) = header::parse_header(path, text)?;
    let mut sink = body::Sink::new(path, &elements)?;
    if binary {
        body::read_binary(path, &data, header_len, &elements, &mut sink)?;
    } else {
        let body = std::str::from_utf8(&data[header_len..]).map_err(|_| {
            InputError::at_line(
                ErrorKind::Syntax,
                path,
                header_lines + 1,
                "body",
                "ASCII body is not UTF-8",
            )
        })?;
        body::read_ascii(path, body, header_lines, &elements, &mut sink)?;
    }
    sink.finish()
}
