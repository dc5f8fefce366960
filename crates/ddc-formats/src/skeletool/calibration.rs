//! `.calibration` files (Skeletool Camera Calibration File V1.0).
//!
//! Per camera: `name`, `sensor w h` (mm), `size w h` (pixels), `animated 0`, `intrinsic` and
//! `extrinsic` as 16 floats of a row-major 4×4 (K in the intrinsic's upper-left 3×3; the
//! extrinsic maps world → camera with its translation in millimetres), `radial k`.

use super::{fmt_f32, write_lines};
use crate::text::{m_to_mm, Line, LineReader};
use ddc_core::camera::MAX_IMAGE_SIDE;
use ddc_core::error::Result;
use ddc_core::glam::{Mat3, Mat4, Vec3};
use ddc_core::{Camera, ErrorKind, InputError};
use std::fmt::Write as _;
use std::path::Path;

const HEADER: &str = "Skeletool Camera Calibration File V1.0";

/// Reads every camera of a `.calibration` file; extrinsic translations become metres.
///
/// Keywords inside a camera block may come in any order; `intrinsic`, `extrinsic` and `size`
/// are required. Errors: [`ErrorKind::BadHeader`] (header, or a keyword before the first
/// `name`), [`ErrorKind::CountMismatch`] (a matrix without 16 values, `size`/`sensor` without
/// two), [`ErrorKind::Truncated`] (a camera missing a required line; reported at its `name`
/// line), [`ErrorKind::InvalidValue`] (an image side outside 1–[`MAX_IMAGE_SIDE`] pixels, a
/// focal length that is not positive, an extrinsic whose last row is not `0 0 0 1` or whose
/// rotation is not orthonormal), [`ErrorKind::Unsupported`] (animated or
/// fisheye cameras), [`ErrorKind::Syntax`] / [`ErrorKind::NonFinite`].
pub fn read_calibration(path: &Path) -> Result<Vec<Camera>> {
    let text = crate::text::read_text(path)?;
    let mut r = LineReader::new(path, &text);
    r.expect_header(HEADER)?;
    let mut cams = Vec::new();
    let mut cur: Option<Partial> = None;
    while let Some(l) = r.next_line() {
        if l.tokens[0] == "name" {
            if let Some(p) = cur.take() {
                cams.push(p.finish(path)?);
            }
            cur = Some(Partial::new(&l));
            continue;
        }
        let Some(p) = cur.as_mut() else {
            return Err(l.error(
                ErrorKind::BadHeader,
                "name",
                format!("`{}` before the first `name`", l.tokens[0]),
            ));
        };
        match l.tokens[0] {
            "sensor" => {
                l.expect_len(3, "sensor")?;
                p.cam.sensor = [l.f32(1, "sensor")?, l.f32(2, "sensor")?];
            }
            "size" => {
                l.expect_len(3, "size")?;
                let (w, h) = (l.usize(1, "size")?, l.usize(2, "size")?);
                let side = 1..=MAX_IMAGE_SIDE as usize;
                if !(side.contains(&w) && side.contains(&h)) {
                    return Err(l.error(
                        ErrorKind::InvalidValue,
                        "size",
                        format!("image size {w}×{h}: each side must be 1–{MAX_IMAGE_SIDE} pixels"),
                    ));
                }
                (p.cam.width, p.cam.height) = (w as u32, h as u32);
                p.has_size = true;
            }
            "animated" => {
                l.expect_len(2, "animated")?;
                if l.i64(1, "animated")? != 0 {
                    return Err(l.error(
                        ErrorKind::Unsupported,
                        "animated",
                        "animated cameras are not supported",
                    ));
                }
            }
            "intrinsic" => {
                let m = matrix(&l, "intrinsic")?;
                if !(m[0] > 0.0 && m[5] > 0.0) {
                    return Err(l.error(
                        ErrorKind::InvalidValue,
                        "intrinsic",
                        format!(
                            "focal lengths fx = {}, fy = {} must be positive",
                            m[0], m[5]
                        ),
                    ));
                }
                // Row-major: row r is m[4r..4r+4]; glam takes columns.
                p.cam.intrinsic = Mat3::from_cols(
                    Vec3::new(m[0], m[4], m[8]),
                    Vec3::new(m[1], m[5], m[9]),
                    Vec3::new(m[2], m[6], m[10]),
                );
                p.has_k = true;
            }
            "extrinsic" => {
                p.cam.extrinsic = extrinsic(&l)?;
                p.has_e = true;
            }
            "radial" => {
                l.expect_len(2, "radial")?;
                l.f32(1, "radial")?;
            }
            k if k.starts_with("polynomial") || k == "imageCircleRadius" => {
                return Err(l.error(
                    ErrorKind::Unsupported,
                    k,
                    "fisheye cameras are not supported",
                ));
            }
            // Other keywords of newer Skeletool versions carry nothing this model uses.
            _ => {}
        }
    }
    if let Some(p) = cur {
        cams.push(p.finish(path)?);
    }
    Ok(cams)
}

/// A camera block being read.
struct Partial {
    cam: Camera,
    /// The `name` line, blamed for missing lines.
    line: usize,
    has_k: bool,
    has_e: bool,
    has_size: bool,
}

impl Partial {
    fn new(l: &Line) -> Self {
        let cam = Camera {
            name: l.tokens[1..].join(" "),
            sensor: [0.0; 2],
            width: 0,
            height: 0,
            intrinsic: Mat3::IDENTITY,
            extrinsic: Mat4::IDENTITY,
        };
        Partial {
            cam,
            line: l.number,
            has_k: false,
            has_e: false,
            has_size: false,
        }
    }

    fn finish(self, file: &Path) -> Result<Camera> {
        for (ok, field) in [
            (self.has_size, "size"),
            (self.has_k, "intrinsic"),
            (self.has_e, "extrinsic"),
        ] {
            if !ok {
                let msg = format!("camera `{}` has no `{field}` line", self.cam.name);
                return Err(InputError::at_line(
                    ErrorKind::Truncated,
                    file,
                    self.line,
                    field,
                    msg,
                ));
            }
        }
        Ok(self.cam)
    }
}

fn matrix(l: &Line, field: &str) -> Result<[f32; 16]> {
    l.expect_len(17, field)?;
    let mut m = [0.0; 16];
    for (k, v) in m.iter_mut().enumerate() {
        *v = l.f32(k + 1, field)?;
    }
    Ok(m)
}

fn extrinsic(l: &Line) -> Result<Mat4> {
    let mut m = matrix(l, "extrinsic")?;
    if m[12..] != [0.0, 0.0, 0.0, 1.0] {
        return Err(l.error(
            ErrorKind::InvalidValue,
            "extrinsic",
            "last row must be 0 0 0 1",
        ));
    }
    for r in 0..3 {
        m[4 * r + 3] = (f64::from(m[4 * r + 3]) * 0.001) as f32;
    }
    let e = Mat4::from_cols_array(&m).transpose();
    let rot = Mat3::from_mat4(e);
    let err = (rot * rot.transpose() - Mat3::IDENTITY)
        .to_cols_array()
        .iter()
        .fold(0.0f32, |a, v| a.max(v.abs()));
    if err > 1e-2 {
        return Err(l.error(
            ErrorKind::InvalidValue,
            "extrinsic",
            format!("rotation not orthonormal (|R Rᵀ - I| = {err})"),
        ));
    }
    Ok(e)
}

/// Writes cameras as a `.calibration` file (translations back to millimetres).
pub fn write_calibration(path: &Path, cameras: &[Camera]) -> Result<()> {
    let mut s = format!("{HEADER}\n");
    for c in cameras {
        let k = c.intrinsic.transpose().to_cols_array(); // rows of K
        let intr = [
            k[0], k[1], k[2], 0.0, k[3], k[4], k[5], 0.0, k[6], k[7], k[8], 0.0, 0.0, 0.0, 0.0, 1.0,
        ];
        let mut ext = c.extrinsic.transpose().to_cols_array(); // row-major
        for r in 0..3 {
            ext[4 * r + 3] = m_to_mm(ext[4 * r + 3]);
        }
        let join = |m: &[f32]| m.iter().map(|v| fmt_f32(*v)).collect::<Vec<_>>().join(" ");
        let _ = writeln!(s, "name {}", c.name);
        let _ = writeln!(
            s,
            "  sensor {} {}",
            fmt_f32(c.sensor[0]),
            fmt_f32(c.sensor[1])
        );
        let _ = writeln!(s, "  size {} {}", c.width, c.height);
        let _ = writeln!(s, "  animated 0");
        let _ = writeln!(s, "  intrinsic {}", join(&intr));
        let _ = writeln!(s, "  extrinsic {}", join(&ext));
        let _ = writeln!(s, "  radial 0");
    }
    write_lines(path, &s)
}
