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

use crate::text::{parse_f64, Line, LineReader};
use ddc_core::error::Result;
use ddc_core::glam::{Vec2, Vec3};
use ddc_core::{ErrorKind, InputError, Location, Mesh};
use std::path::Path;

/// How [`write_ply`] encodes the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyEncoding {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    BinaryLittleEndian,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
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
    fn parse(s: &str) -> Option<Scalar> {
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

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// Divisor mapping an integer colour to [0, 1].
    fn color_max(self) -> f64 {
        match self {
            Scalar::U8 | Scalar::I8 => 255.0,
            Scalar::U16 | Scalar::I16 => 65535.0,
            Scalar::U32 | Scalar::I32 => 4294967295.0,
            Scalar::F32 | Scalar::F64 => 1.0,
        }
    }

    /// Little-endian value from `b` (`b.len()` is [`Scalar::size`]; shorter reads as zeros).
    fn decode(self, b: &[u8]) -> f64 {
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

#[derive(Debug)]
struct Property {
    name: String,
    /// `Some(count type)` for a list property.
    list: Option<Scalar>,
    ty: Scalar,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

/// Reads a PLY mesh (ASCII or binary little-endian); positions are taken as metres.
///
/// Errors: [`ErrorKind::BadHeader`] (not `ply`, unknown format, no `end_header`, no `x y z`),
/// [`ErrorKind::Unsupported`] (big-endian), [`ErrorKind::Syntax`] (unknown property type, bad
/// number), [`ErrorKind::Truncated`] (body shorter than declared), [`ErrorKind::CountMismatch`]
/// (ASCII element line with extra tokens, face with fewer than three corners, texcoord list not
/// two per corner), [`ErrorKind::IndexOutOfRange`] (face index), [`ErrorKind::NonFinite`].
pub fn read_ply(path: &Path) -> Result<Mesh> {
    let data = std::fs::read(path).map_err(|e| InputError::io(path, &e))?;
    let (header_len, header) = split_header(path, &data)?;
    let text = std::str::from_utf8(header).map_err(|_| {
        InputError::at_line(ErrorKind::Syntax, path, 1, "header", "header is not ASCII")
    })?;
    let (binary, elements, header_lines) = parse_header(path, text)?;
    let mut sink = Sink::new(path, &elements)?;
    if binary {
        read_binary(path, &data, header_len, &elements, &mut sink)?;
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
        read_ascii(path, body, header_lines, &elements, &mut sink)?;
    }
    sink.finish()
}

/// Finds `end_header` and returns (body offset, header bytes).
fn split_header<'a>(path: &Path, data: &'a [u8]) -> Result<(usize, &'a [u8])> {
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
fn parse_header(path: &Path, text: &str) -> Result<(bool, Vec<Element>, usize)> {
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

/// Where the values of one element instance go.
struct Sink<'a> {
    path: &'a Path,
    mesh: Mesh,
    /// Per-vertex uvs, when the vertex element has them.
    vertex_uvs: Vec<Vec2>,
    /// Per face corner uvs (`texcoord` lists), fan-triangulated like the faces.
    corner_uvs: Vec<[Vec2; 3]>,
    vertex_count: usize,
}

/// Role of a vertex property.
fn vertex_slot(name: &str) -> Option<usize> {
    Some(match name {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        "nx" => 3,
        "ny" => 4,
        "nz" => 5,
        "red" | "r" | "diffuse_red" => 6,
        "green" | "g" | "diffuse_green" => 7,
        "blue" | "b" | "diffuse_blue" => 8,
        "u" | "s" | "texture_u" | "texture_s" => 9,
        "v" | "t" | "texture_v" | "texture_t" => 10,
        _ => return None,
    })
}

impl<'a> Sink<'a> {
    fn new(path: &'a Path, elements: &[Element]) -> Result<Self> {
        let vertex_count = elements
            .iter()
            .find(|e| e.name == "vertex")
            .map_or(0, |e| e.count);
        if let Some(v) = elements.iter().find(|e| e.name == "vertex") {
            for axis in ["x", "y", "z"] {
                if !v.props.iter().any(|p| p.name == axis && p.list.is_none()) {
                    let msg = format!("vertex element has no scalar `{axis}` property");
                    return Err(InputError::new(
                        ErrorKind::BadHeader,
                        path,
                        Location::File,
                        "vertex",
                        msg,
                    ));
                }
            }
        }
        Ok(Sink {
            path,
            mesh: Mesh::default(),
            vertex_uvs: Vec::new(),
            corner_uvs: Vec::new(),
            vertex_count,
        })
    }

    /// Takes one element instance: `values[p]` are the values of property `p`.
    fn push(&mut self, e: &Element, values: &[Vec<f64>], at: &Location) -> Result<()> {
        let err = |kind, field: &str, msg: String| {
            InputError::new(kind, self.path, at.clone(), field, msg)
        };
        match e.name.as_str() {
            "vertex" => {
                let mut s = [f64::NAN; 11];
                let mut color_max = [1.0; 3];
                for (p, v) in e.props.iter().zip(values) {
                    if let (None, Some(k)) = (p.list, vertex_slot(&p.name)) {
                        s[k] = v[0];
                        if (6..9).contains(&k) {
                            color_max[k - 6] = p.ty.color_max();
                        }
                    }
                }
                let f = |k: usize| s[k] as f32;
                let pos = Vec3::new(f(0), f(1), f(2));
                if !pos.is_finite() {
                    return Err(err(
                        ErrorKind::NonFinite,
                        "vertex.xyz",
                        format!("position {pos}"),
                    ));
                }
                self.mesh.positions.push(pos);
                if !s[3].is_nan() {
                    self.mesh.normals.push(Vec3::new(f(3), f(4), f(5)));
                }
                if !s[6].is_nan() {
                    let c = |k: usize| (s[6 + k] / color_max[k]) as f32;
                    self.mesh.colors.push(Vec3::new(c(0), c(1), c(2)));
                }
                if !s[9].is_nan() {
                    self.vertex_uvs.push(Vec2::new(f(9), f(10)));
                }
            }
            "face" => {
                let mut idx: Option<&[f64]> = None;
                let mut tex: Option<&[f64]> = None;
                for (p, v) in e.props.iter().zip(values) {
                    match (p.list.is_some(), p.name.as_str()) {
                        (true, "vertex_indices" | "vertex_index") => idx = Some(v),
                        (true, "texcoord") => tex = Some(v),
                        _ => {}
                    }
                }
                let Some(idx) = idx else { return Ok(()) };
                if idx.len() < 3 {
                    return Err(err(
                        ErrorKind::CountMismatch,
                        "face.vertex_indices",
                        format!("face with {} corners", idx.len()),
                    ));
                }
                let n = self.vertex_count;
                let ids = idx
                    .iter()
                    .map(|&i| {
                        if i.fract() == 0.0 && i >= 0.0 && (i as usize) < n {
                            Ok(i as u32)
                        } else {
                            Err(err(
                                ErrorKind::IndexOutOfRange,
                                "face.vertex_indices",
                                format!("index {i} with {n} vertices"),
                            ))
                        }
                    })
                    .collect::<Result<Vec<_>>>()?;
                if let Some(t) = tex {
                    if t.len() != 2 * idx.len() {
                        let msg = format!("{} texcoord values for {} corners", t.len(), idx.len());
                        return Err(err(ErrorKind::CountMismatch, "face.texcoord", msg));
                    }
                }
                for k in 1..ids.len() - 1 {
                    self.mesh.faces.push([ids[0], ids[k], ids[k + 1]]);
                    if let Some(t) = tex {
                        let uv = |c: usize| Vec2::new(t[2 * c] as f32, t[2 * c + 1] as f32);
                        self.corner_uvs.push([uv(0), uv(k), uv(k + 1)]);
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn finish(mut self) -> Result<Mesh> {
        let m = &mut self.mesh;
        // A property present on only some vertices (NaN values) is dropped as a whole.
        if m.normals.len() != m.positions.len() {
            m.normals.clear();
        }
        if m.colors.len() != m.positions.len() {
            m.colors.clear();
        }
        if self.corner_uvs.len() == m.faces.len() && !m.faces.is_empty() {
            m.uvs = self.corner_uvs.iter().flatten().copied().collect();
            m.face_uvs = (0..m.faces.len() as u32)
                .map(|f| [3 * f, 3 * f + 1, 3 * f + 2])
                .collect();
        } else if self.vertex_uvs.len() == m.positions.len() && !m.faces.is_empty() {
            m.uvs = self.vertex_uvs;
            m.face_uvs = m.faces.clone();
        }
        Ok(self.mesh)
    }
}

fn read_binary(
    path: &Path,
    data: &[u8],
    mut at: usize,
    elements: &[Element],
    sink: &mut Sink,
) -> Result<()> {
    let mut values: Vec<Vec<f64>> = Vec::new();
    for e in elements.iter().filter(|e| !e.props.is_empty()) {
        for _ in 0..e.count {
            let start = at;
            values.resize(e.props.len(), Vec::new());
            for (p, out) in e.props.iter().zip(values.iter_mut()) {
                out.clear();
                let field = || format!("{}.{}", e.name, p.name);
                let n = match p.list {
                    Some(ct) => {
                        let pos = at;
                        let v = take(path, data, &mut at, ct, field)?;
                        list_len(path, &Location::Byte(pos), e, p, v)?
                    }
                    None => 1,
                };
                for _ in 0..n {
                    out.push(take(path, data, &mut at, p.ty, field)?);
                }
            }
            sink.push(e, &values, &Location::Byte(start))?;
        }
    }
    Ok(())
}

/// The value of type `ty` at `*at`, advancing `*at`.
fn take(
    path: &Path,
    data: &[u8],
    at: &mut usize,
    ty: Scalar,
    field: impl Fn() -> String,
) -> Result<f64> {
    let b = data.get(*at..*at + ty.size()).ok_or_else(|| {
        InputError::new(
            ErrorKind::Truncated,
            path,
            Location::Byte(*at),
            field(),
            "file ends inside an element",
        )
    })?;
    *at += ty.size();
    Ok(ty.decode(b))
}

fn list_len(path: &Path, at: &Location, e: &Element, p: &Property, v: f64) -> Result<usize> {
    // A corrupt count could be huge; the reads that follow stop at the end of the data.
    if v >= 0.0 && v.fract() == 0.0 && v <= u32::MAX as f64 {
        Ok(v as usize)
    } else {
        let field = format!("{}.{}", e.name, p.name);
        Err(InputError::new(
            ErrorKind::Syntax,
            path,
            at.clone(),
            field,
            format!("list length {v}"),
        ))
    }
}

fn read_ascii(
    path: &Path,
    body: &str,
    header_lines: usize,
    elements: &[Element],
    sink: &mut Sink,
) -> Result<()> {
    let mut lines = body
        .split('\n')
        .enumerate()
        .map(|(i, t)| (header_lines + 1 + i, t.strip_suffix('\r').unwrap_or(t)));
    let mut values: Vec<Vec<f64>> = Vec::new();
    let mut last = header_lines;
    for e in elements.iter().filter(|e| !e.props.is_empty()) {
        for _ in 0..e.count {
            let l = loop {
                let Some((n, t)) = lines.next() else {
                    let msg = format!("file ends before all `{}` elements", e.name);
                    return Err(InputError::at_line(
                        ErrorKind::Truncated,
                        path,
                        last + 1,
                        e.name.as_str(),
                        msg,
                    ));
                };
                let l = Line::new(path, n, t);
                if !l.is_empty() {
                    last = n;
                    break l;
                }
            };
            let mut k = 0;
            values.resize(e.props.len(), Vec::new());
            for (p, out) in e.props.iter().zip(values.iter_mut()) {
                out.clear();
                let field = format!("{}.{}", e.name, p.name);
                let mut take = || -> Result<f64> {
                    let tok = l.tokens.get(k).ok_or_else(|| {
                        l.error(ErrorKind::CountMismatch, &field, "line ends early")
                    })?;
                    k += 1;
                    parse_f64(path, l.number, &field, tok)
                };
                let n = match p.list {
                    Some(_) => list_len(path, &Location::Line(l.number), e, p, take()?)?,
                    None => 1,
                };
                for _ in 0..n {
                    out.push(take()?);
                }
            }
            if k != l.len() {
                return Err(l.error(
                    ErrorKind::CountMismatch,
                    &e.name,
                    format!("{} tokens, the header describes {k}", l.len()),
                ));
            }
            sink.push(e, &values, &Location::Line(l.number))?;
        }
    }
    Ok(())
}

/// Writes `mesh` as PLY: float positions, float normals and uchar colours when there is one
/// per vertex, `list uchar int vertex_indices`, and per-corner uvs as `list uchar float
/// texcoord` when the mesh has uvs. [`ErrorKind::InvalidValue`] for an index out of range.
pub fn write_ply(path: &Path, mesh: &Mesh, encoding: PlyEncoding) -> Result<()> {
    crate::obj::check_indices(mesh)
        .map_err(|m| InputError::new(ErrorKind::InvalidValue, path, Location::File, "mesh", m))?;
    let n = mesh.positions.len();
    let normals = n > 0 && mesh.normals.len() == n;
    let colors = n > 0 && mesh.colors.len() == n;
    let uvs = mesh.has_uvs();
    let format = match encoding {
        PlyEncoding::Ascii => "ascii",
        PlyEncoding::BinaryLittleEndian => "binary_little_endian",
    };
    let mut h = format!("ply\nformat {format} 1.0\ncomment ddc, metres\nelement vertex {n}\n");
    h.push_str("property float x\nproperty float y\nproperty float z\n");
    if normals {
        h.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    if colors {
        h.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    h.push_str(&format!(
        "element face {}\nproperty list uchar int vertex_indices\n",
        mesh.faces.len()
    ));
    if uvs {
        h.push_str("property list uchar float texcoord\n");
    }
    h.push_str("end_header\n");
    let to_u8 = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
    let corner_uv = |f: usize, c: usize| mesh.uvs[mesh.face_uvs[f][c] as usize];
    crate::atomic::write_atomic(path, |w| {
        w.write_all(h.as_bytes())?;
        match encoding {
            PlyEncoding::Ascii => {
                for i in 0..n {
                    let p = mesh.positions[i];
                    write!(w, "{} {} {}", p.x, p.y, p.z)?;
                    if normals {
                        let v = mesh.normals[i];
                        write!(w, " {} {} {}", v.x, v.y, v.z)?;
                    }
                    if colors {
                        let c = mesh.colors[i];
                        write!(w, " {} {} {}", to_u8(c.x), to_u8(c.y), to_u8(c.z))?;
                    }
                    writeln!(w)?;
                }
                for (fi, f) in mesh.faces.iter().enumerate() {
                    write!(w, "3 {} {} {}", f[0], f[1], f[2])?;
                    if uvs {
                        write!(w, " 6")?;
                        for c in 0..3 {
                            let t = corner_uv(fi, c);
                            write!(w, " {} {}", t.x, t.y)?;
                        }
                    }
                    writeln!(w)?;
                }
            }
            PlyEncoding::BinaryLittleEndian => {
                let mut b = Vec::with_capacity(n * 27 + mesh.faces.len() * 38);
                let f32s = |b: &mut Vec<u8>, v: &[f32]| {
                    v.iter().for_each(|x| b.extend_from_slice(&x.to_le_bytes()))
                };
                for i in 0..n {
                    f32s(&mut b, &mesh.positions[i].to_array());
                    if normals {
                        f32s(&mut b, &mesh.normals[i].to_array());
                    }
                    if colors {
                        b.extend(mesh.colors[i].to_array().map(to_u8));
                    }
                }
                for (fi, f) in mesh.faces.iter().enumerate() {
                    b.push(3);
                    f.iter()
                        .for_each(|&i| b.extend_from_slice(&(i as i32).to_le_bytes()));
                    if uvs {
                        b.push(6);
                        for c in 0..3 {
                            f32s(&mut b, &corner_uv(fi, c).to_array());
                        }
                    }
                }
                w.write_all(&b)?;
            }
        }
        Ok(())
    })
}
