//! The PLY header: format line, elements and their typed properties.

use crate::text::LineReader;
use ddc_core::error::Result;
use ddc_core::{ErrorKind, InputError};
use std::path::Path;

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    pub(super) fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    pub(super) fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// Divisor mapping an integer colour to [0, 1].
    pub(super) fn color_max(self) -> f64 {
        match self {
            Scalar::U8 | Scalar::I8 => 255.0,
            Scalar::U16 | Scalar::I16 => 65535.0,
            Scalar::U32 | Scalar::I32 => 4294967295.0,
            Scalar::F32 | Scalar::F64 => 1.0,
        }
    }

    /// Little-endian value from `b` (`b.len()` is [`Scalar::size`]; shorter reads as zeros).
    pub(super) fn decode(self, b: &[u8]) -> f64 {
        let mut x = [0u8; 8];
        let k = b.len().min(8);
        x[..k].copy_from_slice(&b[..k]);
        let [b0, b1, b2, b3, ..] = x;
        match self {
            Scalar::I8 => f64::from(b0 as i8),
            Scalar::U8 => f64::from(b0),
            Scalar::I16 => f64::from(i16::from_le_bytes([b0, b1])),
            Scalar::U16 => f64::from(u16::from_le_bytes([b0, b1])),
            Scalar::I32 => f64::from(i32::from_le_bytes([b0, b1, b2, b3])),
            Scalar::U32 => f64::from(u32::from_le_bytes([b0, b1, b2, b3])),
            Scalar::F32 => f64::from(f32::from_le_bytes([b0, b1, b2, b3])),
            Scalar::F64 => f64::from_le_bytes(x),
        }
    }
}

/// One `property` line of the header.
#[derive(Debug)]
pub(super) struct Property {
    /// Property name, e.g. `x` or `vertex_indices`.
    pub(super) name: String,
    /// `Some(count type)` for a list property.
    pub(super) list: Option<Scalar>,
    /// Value type (of each list entry for a list).
    pub(super) ty: Scalar,
}

/// One `element` line of the header with its properties.
#[derive(Debug)]
pub(super) struct Element {
    /// Element name, e.g. `vertex` or `face`.
    pub(super) name: String,
    /// Number of instances in the body.
    pub(super) count: usize,
    /// Properties in body order.
    pub(super) props: Vec<Property>,
}

/// Finds `end_header` and returns (body offset, header bytes).
pub(super) fn split_header<'a>(path: &Path, data: &'a [u8]) -> Result<(usize, &'a [u8])> {
    if !data.starts_with(b"ply") {
        return Err(InputError::at_line(
            ErrorKind::BadHeader,
            path,
            1,
            "header",
            "file does not start with `ply`",
        ));
    }
    let mut start = 0;
    for (i, &b) in data.iter().enumerate() {
        if b == b'\n' {
            let line = &data[start..i];
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            if line.trim_ascii() == b"end_header" {
                return Ok((i + 1, &data[..i + 1]));
            }
            start = i + 1;
        }
    }
    let lines = 1 + data.iter().filter(|&&b| b == b'\n').count();
    Err(InputError::at_line(
        ErrorKind::Truncated,
        path,
        lines,
        "header",
        "no `end_header` line",
    ))
}

/// Returns (is binary, elements, number of header lines).
pub(super) fn parse_header(path: &Path, text: &str) -> Result<(bool, Vec<Element>, usize)> {
    let mut r = LineReader::new(path, text);
    r.expect_header("ply")?;
    let f = r.expect_line("format")?;
    f.expect_keyword(0, "format", "format")?;
    f.expect_len(3, "format")?;
    let binary = match f.tokens[1] {
        "ascii" => false,
        "binary_little_endian" => true,
        "binary_big_endian" => {
            return Err(f.error(
                ErrorKind::Unsupported,
                "format",
                "big-endian PLY is not supported",
            ))
        }
        t => {
            return Err(f.error(
                ErrorKind::BadHeader,
                "format",
                format!("unknown format `{t}`"),
            ))
        }
    };
    let mut elements: Vec<Element> = Vec::new();
    while let Some(l) = r.next_line() {
        match l.tokens[0] {
            "comment" | "obj_info" => {}
            "element" => {
                l.expect_len(3, "element")?;
                elements.push(Element {
                    name: l.tokens[1].to_string(),
                    count: l.usize(2, "element")?,
                    props: Vec::new(),
                });
            }
            "property" => {
                let Some(e) = elements.last_mut() else {
                    return Err(l.error(
                        ErrorKind::BadHeader,
                        "property",
                        "property before any element",
                    ));
                };
                let ty = |k: usize| {
                    Scalar::parse(l.tokens[k]).ok_or_else(|| {
                        l.error(
                            ErrorKind::Syntax,
                            "property",
                            format!("unknown type `{}`", l.tokens[k]),
                        )
                    })
                };
                let p = if l.tokens.get(1) == Some(&"list") {
                    l.expect_len(5, "property")?;
                    Property {
                        name: l.tokens[4].to_string(),
                        list: Some(ty(2)?),
                        ty: ty(3)?,
                    }
                } else {
                    l.expect_len(3, "property")?;
                    Property {
                        name: l.tokens[2].to_string(),
                        list: None,
                        ty: ty(1)?,
                    }
                };
                e.props.push(p);
            }
            "end_header" => return Ok((binary, elements, l.number)),
            t => {
                return Err(l.error(
                    ErrorKind::BadHeader,
                    "header",
                    format!("unknown header keyword `{t}`"),
                ))
            }
        }
    }
    Err(r.eof_error("end_header", "no `end_header` line"))
}
