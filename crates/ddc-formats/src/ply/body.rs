//! The PLY body, ASCII or binary little-endian, gathered into a [`Mesh`].

use super::header::{Element, Property, Scalar};
use crate::text::{parse_f64, Line};
use ddc_core::error::Result;
use ddc_core::glam::{Vec2, Vec3};
use ddc_core::{ErrorKind, InputError, Location, Mesh};
use std::path::Path;

/// Where the values of one element instance go.
pub(super) struct Sink<'a> {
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
    pub(super) fn new(path: &'a Path, elements: &[Element]) -> Result<Self> {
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
    pub(super) fn push(&mut self, e: &Element, values: &[Vec<f64>], at: &Location) -> Result<()> {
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

    pub(super) fn finish(mut self) -> Result<Mesh> {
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

/// Reads the binary little-endian body starting at byte `at` into `sink`.
pub(super) fn read_binary(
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

/// A list length read as `v`: a non-negative integer of at most `u32::MAX`.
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

/// Reads the ASCII body (whose first line is line `header_lines + 1`) into `sink`.
pub(super) fn read_ascii(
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
