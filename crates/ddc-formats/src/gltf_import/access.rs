//! Accessor decoding with bounds, type and finiteness checks.
//!
//! The `gltf` crate's readers trust the file (wrong component types are reinterpreted, some
//! combinations hit `unreachable!`), so accessors are decoded here instead: every failure is an
//! [`InputError`] at [`Location::Accessor`].

use super::load::Loaded;
use ddc_core::{ErrorKind, InputError, Location};
use gltf::accessor::{DataType, Dimensions};
use gltf::Accessor;
use std::path::Path;

/// Most accessor values decoded from one file, over all accessors and every time one is
/// read (2²⁴ values, 128 MiB as `f64`; a 100k-vertex skinned mesh is about 2 M, a 65-node
/// clip of 10k keys about 8 M): a document may name one accessor from thousands of
/// primitives or channels, and each is decoded anew.
pub const MAX_DECODED_VALUES: usize = 1 << 24;

/// Decoded accessor: `count × comps` values, normalised integers mapped to [0,1] / [-1,1].
pub(crate) struct Decoded {
    pub comps: usize,
    pub values: Vec<f64>,
}

impl Decoded {
    pub fn count(&self) -> usize {
        self.values.len() / self.comps.max(1)
    }

    pub fn get(&self, i: usize) -> &[f64] {
        &self.values[i * self.comps..(i + 1) * self.comps]
    }
}

pub(crate) fn acc_err(
    kind: ErrorKind,
    file: &Path,
    acc: usize,
    field: &str,
    msg: impl Into<String>,
) -> InputError {
    InputError::new(kind, file, Location::Accessor(acc), field, msg)
}

fn comps_of(d: Dimensions) -> usize {
    match d {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 | Dimensions::Mat2 => 4,
        Dimensions::Mat3 => 9,
        Dimensions::Mat4 => 16,
    }
}

fn size_of(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

/// Decodes `acc` after checking that its component type is one of `types` and its element type
/// is `dims`. `field` names the attribute in errors.
pub(crate) fn decode(
    file: &Path,
    buffers: &Loaded,
    acc: &Accessor,
    types: &[DataType],
    dims: Dimensions,
    field: &str,
) -> Result<Decoded, InputError> {
    let ai = acc.index();
    let err = |kind, msg: String| acc_err(kind, file, ai, field, msg);
    if !types.contains(&acc.data_type()) || acc.dimensions() != dims {
        return Err(err(
            ErrorKind::InvalidValue,
            format!(
                "{:?} {:?}, expected {dims:?} of {types:?}",
                acc.dimensions(),
                acc.data_type()
            ),
        ));
    }
    if acc.sparse().is_some() {
        return Err(err(ErrorKind::Unsupported, "sparse accessor".into()));
    }
    let Some(view) = acc.view() else {
        return Err(err(
            ErrorKind::Unsupported,
            "accessor without bufferView".into(),
        ));
    };
    let buf = buffers
        .buffers
        .get(view.buffer().index())
        .map(|d| &d.0[..])
        .ok_or_else(|| err(ErrorKind::Truncated, "buffer not loaded".into()))?;
    let (comps, csize) = (comps_of(dims), size_of(acc.data_type()));
    let elem = comps * csize;
    let stride = view.stride().unwrap_or(elem);
    if stride < elem {
        return Err(err(
            ErrorKind::InvalidValue,
            format!("byteStride {stride} < element size {elem}"),
        ));
    }
    let count = acc.count();
    let view_end = view.offset().checked_add(view.length());
    let needed = count
        .checked_sub(1)
        .and_then(|c| c.checked_mul(stride))
        .and_then(|b| b.checked_add(elem))
        .and_then(|b| b.checked_add(acc.offset()))
        .unwrap_or(0);
    match view_end {
        Some(end) if end <= buf.len() && needed <= view.length() => {}
        _ => {
            return Err(err(
                ErrorKind::Truncated,
                format!(
                    "{count} elements need {needed} bytes of a {}-byte view (buffer {} bytes)",
                    view.length(),
                    buf.len()
                ),
            ))
        }
    }
    buffers.charge(count * comps).map_err(|total| {
        err(
            ErrorKind::TooLarge,
            format!(
                "{count} elements bring the values decoded from this file to {total}, more than \
                 the {MAX_DECODED_VALUES} accepted"
            ),
        )
    })?;
    let data = &buf[view.offset()..view.offset() + view.length()];
    let norm = acc.normalized();
    let mut values = Vec::with_capacity(count * comps);
    for i in 0..count {
        let base = acc.offset() + i * stride;
        for c in 0..comps {
            let b = &data[base + c * csize..base + (c + 1) * csize];
            let v = match acc.data_type() {
                DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                DataType::U16 => {
                    let x = u16::from_le_bytes([b[0], b[1]]) as f64;
                    if norm {
                        x / 65535.0
                    } else {
                        x
                    }
                }
                DataType::I16 => {
                    let x = i16::from_le_bytes([b[0], b[1]]) as f64;
                    if norm {
                        (x / 32767.0).max(-1.0)
                    } else {
                        x
                    }
                }
                DataType::U8 => {
                    let x = b[0] as f64;
                    if norm {
                        x / 255.0
                    } else {
                        x
                    }
                }
                DataType::I8 => {
                    let x = b[0] as i8 as f64;
                    if norm {
                        (x / 127.0).max(-1.0)
                    } else {
                        x
                    }
                }
            };
            if !v.is_finite() {
                return Err(err(
                    ErrorKind::NonFinite,
                    format!("element {i} component {c} is {v}"),
                ));
            }
            values.push(v);
        }
    }
    Ok(Decoded { comps, values })
}

/// Float or normalised-integer types allowed for colour-like attributes (uvs, weights).
pub(crate) const FLOAT_OR_NORM: &[DataType] = &[DataType::F32, DataType::U8, DataType::U16];
/// Types allowed for rotation outputs.
pub(crate) const ROTATION_TYPES: &[DataType] = &[
    DataType::F32,
    DataType::I8,
    DataType::U8,
    DataType::I16,
    DataType::U16,
];
