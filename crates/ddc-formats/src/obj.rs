//! Wavefront OBJ meshes (with `mtllib` / `map_Kd` textures).
//!
//! Read: `v x y z [w]` or `v x y z r g b`, `vt u v [w]`, `vn x y z`, `f` with corners `v`,
//! `v/t`, `v//n` or `v/t/n`, positive or negative (relative) indices; polygons are
//! triangulated as fans. Normals are per corner in OBJ and per vertex in [`Mesh`]: the unit
//! normals referenced at a vertex are averaged (a vertex no face gives a normal gets the
//! area-weighted geometric one). Other statements (`o`, `g`, `s`, `usemtl`, `l`, …) are
//! ignored. Positions are in the file's units: pass `unit_scale` in metres per file unit —
//! Skeletool template and graph OBJs are millimetres ([`SKELETOOL_OBJ_SCALE`]).

use crate::text::{parse_i64, read_text, Line, LineReader};
use ddc_core::error::Result;
use ddc_core::glam::{Vec2, Vec3};
use ddc_core::{ErrorKind, InputError, Location, Mesh};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Metres per unit of Skeletool OBJ files (millimetres).
pub const SKELETOOL_OBJ_SCALE: f32 = 0.001;

/// Reads an OBJ whose positions are in metres.
pub fn read_obj(path: &Path) -> Result<Mesh> {
    read_obj_scaled(path, 1.0)
}

/// Reads an OBJ whose positions are in units of `unit_scale` metres.
///
/// Errors: [`ErrorKind::IndexOutOfRange`] for a face index that is 0 or refers past the
/// elements defined so far; [`ErrorKind::CountMismatch`] for a statement with the wrong number
/// of values, a face with fewer than three corners, or colours on only some vertices;
/// [`ErrorKind::MissingFile`] at the `mtllib` line when the material file is missing;
/// [`ErrorKind::Syntax`] / [`ErrorKind::NonFinite`] for bad numbers;
/// [`ErrorKind::InvalidValue`] when `unit_scale` is not positive and finite.
/// The texture is the first `map_Kd` of the material file, resolved relative to the material
/// file's folder (the OBJ's folder in the usual `mtllib ./x.obj.mtl` layout); it need not exist.
pub fn read_obj_scaled(path: &Path, unit_scale: f32) -> Result<Mesh> {
    check_scale(path, unit_scale)?;
    let text = read_text(path)?;
    let mut r = LineReader::new(path, &text);
    let mut mesh = Mesh::default();
    let mut normals: Vec<Vec3> = Vec::new();
    // Per vertex: sum of referenced unit normals, and whether any face referenced one.
    let mut normal_sum: Vec<Vec3> = Vec::new();
    let mut any_normal = false;
    let mut has_color: Option<bool> = None;
    let mut face_uvs: Vec<Option<[u32; 3]>> = Vec::new();
    let scale = decimal(unit_scale);
    while let Some(full) = r.next_line() {
        // Inline comments: everything after `#`.
        let text = full.text.split('#').next().unwrap_or("");
        let l = Line::new(path, full.number, text);
        let Some(&kw) = l.tokens.first() else {
            continue;
        };
        match kw {
            "v" => {
                l.expect_len_in(&[4, 5, 7], "v")?;
                let p = |k| -> Result<f32> { finite(&l, (l.f64(k, "v")? * scale) as f32, "v") };
                mesh.positions.push(Vec3::new(p(1)?, p(2)?, p(3)?));
                let colored = l.len() == 7;
                if *has_color.get_or_insert(colored) != colored {
                    return Err(l.error(
                        ErrorKind::CountMismatch,
                        "v",
                        "vertex colours on some vertices only",
                    ));
                }
                if colored {
                    mesh.colors
                        .push(Vec3::new(l.f32(4, "v")?, l.f32(5, "v")?, l.f32(6, "v")?));
                }
            }
            "vt" => {
                l.expect_len_in(&[3, 4], "vt")?;
                mesh.uvs.push(Vec2::new(l.f32(1, "vt")?, l.f32(2, "vt")?));
            }
            "vn" => {
                l.expect_len(4, "vn")?;
                let n = Vec3::new(l.f32(1, "vn")?, l.f32(2, "vn")?, l.f32(3, "vn")?);
                normals.push(n.normalize_or_zero());
            }
            "f" => {
                if l.len() < 4 {
                    return Err(l.error(
                        ErrorKind::CountMismatch,
                        "f",
                        "a face needs at least three corners",
                    ));
                }
                let counts = [mesh.positions.len(), mesh.uvs.len(), normals.len()];
                let corners = l.tokens[1..]
                    .iter()
                    .map(|c| corner(&l, c, counts))
                    .collect::<Result<Vec<_>>>()?;
                let with_uv = corners[0].1.is_some();
                if corners.iter().any(|c| c.1.is_some() != with_uv) {
                    return Err(l.error(ErrorKind::Syntax, "f", "corners mix v and v/t forms"));
                }
                normal_sum.resize(mesh.positions.len(), Vec3::ZERO);
                for &(v, _, n) in &corners {
                    if let Some(n) = n {
                        normal_sum[v as usize] += normals[n as usize];
                        any_normal = true;
                    }
                }
                for k in 1..corners.len() - 1 {
                    let [a, b, c] = [corners[0], corners[k], corners[k + 1]];
                    mesh.faces.push([a.0, b.0, c.0]);
                    face_uvs.push(with_uv.then(|| [a.1, b.1, c.1].map(|t| t.unwrap_or(0))));
                }
            }
            "mtllib" => {
                let name = l.text.trim_start()["mtllib".len()..].trim();
                let mtl = path.parent().unwrap_or(Path::new("")).join(name);
                match std::fs::metadata(&mtl) {
                    Ok(m) if m.is_file() => {}
                    Ok(_) => {
                        let msg = format!("material file {} is not a regular file", mtl.display());
                        return Err(l.error(ErrorKind::Io, "mtllib", msg));
                    }
                    Err(_) => {
                        let msg = format!("material file {} does not exist", mtl.display());
                        return Err(l.error(ErrorKind::MissingFile, "mtllib", msg));
                    }
                }
                if mesh.texture_path.is_none() {
                    mesh.texture_path = read_mtl_texture(&mtl)?;
                }
            }
            _ => {}
        }
    }
    if face_uvs.iter().any(Option::is_some) {
        // Faces without uvs share one extra (0, 0) uv, keeping `face_uvs` one per face.
        let dummy = mesh.uvs.len() as u32;
        if face_uvs.iter().any(Option::is_none) {
            mesh.uvs.push(Vec2::ZERO);
        }
        mesh.face_uvs = face_uvs.iter().map(|f| f.unwrap_or([dummy; 3])).collect();
    }
    if any_normal {
        normal_sum.resize(mesh.positions.len(), Vec3::ZERO);
        let geometric = mesh.vertex_normals(&mesh.positions);
        mesh.normals = normal_sum
            .iter()
            .zip(geometric)
            .map(|(n, g)| n.try_normalize().unwrap_or(g))
            .collect();
    }
    Ok(mesh)
}

fn finite(l: &Line, v: f32, field: &str) -> Result<f32> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(l.error(
            ErrorKind::NonFinite,
            field,
            "value overflows f32 after scaling",
        ))
    }
}

/// `v` as the f64 of its shortest decimal form: 0.001f32 → 0.001, not 0.0010000000474…, so
/// that millimetre values survive the round trip exactly.
fn decimal(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(f64::from(v))
}

fn check_scale(path: &Path, unit_scale: f32) -> Result<()> {
    if unit_scale > 0.0 && unit_scale.is_finite() {
        return Ok(());
    }
    let msg = format!("unit scale {unit_scale} must be positive and finite");
    Err(InputError::new(
        ErrorKind::InvalidValue,
        path,
        Location::File,
        "unit_scale",
        msg,
    ))
}

/// One face corner `v[/t][/n]` → 0-based `(v, t, n)`, checked against `counts` = defined
/// (positions, uvs, normals) so far.
fn corner(l: &Line, tok: &str, counts: [usize; 3]) -> Result<(u32, Option<u32>, Option<u32>)> {
    let mut parts = tok.split('/');
    let mut idx = |k: usize, required: bool| -> Result<Option<u32>> {
        match parts.next() {
            Some("") | None if !required => Ok(None),
            Some(s) => resolve(l, s, counts[k]).map(Some),
            None => Err(l.error(
                ErrorKind::Syntax,
                "f",
                format!("corner `{tok}` has no vertex index"),
            )),
        }
    };
    let v = idx(0, true)?.unwrap_or(0);
    let t = idx(1, false)?;
    let n = idx(2, false)?;
    if parts.next().is_some() {
        return Err(l.error(
            ErrorKind::Syntax,
            "f",
            format!("corner `{tok}` has more than three parts"),
        ));
    }
    Ok((v, t, n))
}

/// 1-based or negative (relative) OBJ index → 0-based index below `count`.
fn resolve(l: &Line, s: &str, count: usize) -> Result<u32> {
    let i =
        parse_i64(Path::new(""), l.number, "f", s).map_err(|e| l.error(e.kind, "f", e.message))?;
    let abs = if i < 0 { count as i64 + i } else { i - 1 };
    if i == 0 || abs < 0 || abs >= count as i64 || abs > i64::from(u32::MAX) {
        let msg = format!("index {i} with {count} elements defined");
        return Err(l.error(ErrorKind::IndexOutOfRange, "f", msg));
    }
    Ok(abs as u32)
}

/// The first `map_Kd` of a material file, resolved relative to its folder.
fn read_mtl_texture(mtl: &Path) -> Result<Option<PathBuf>> {
    let text = read_text(mtl)?;
    let mut r = LineReader::new(mtl, &text);
    while let Some(l) = r.next_line() {
        if l.tokens[0] == "map_Kd" {
            // Options (`-s 1 1 1`, …) may precede the file name, which is the last token.
            let name = l.token(1, "map_Kd")?;
            let name = if name.starts_with('-') {
                l.tokens[l.len() - 1]
            } else {
                l.text.trim()["map_Kd".len()..].trim()
            };
            return Ok(Some(mtl.parent().unwrap_or(Path::new("")).join(name)));
        }
    }
    Ok(None)
}

/// Writes `mesh` as an OBJ in metres.
pub fn write_obj(path: &Path, mesh: &Mesh) -> Result<()> {
    write_obj_scaled(path, mesh, 1.0)
}

/// Writes `mesh` with positions in units of `unit_scale` metres (0.001 for Skeletool). Colours
/// and normals are written when there is one per vertex, uvs when every face has them; a
/// texture adds `<file name>.mtl` (e.g. `actor.obj.mtl`) whose `map_Kd` is relative when the
/// image lies in the OBJ's folder tree. [`ErrorKind::InvalidValue`] for an index out of range.
pub fn write_obj_scaled(path: &Path, mesh: &Mesh, unit_scale: f32) -> Result<()> {
    check_scale(path, unit_scale)?;
    let bad = |m: String| InputError::new(ErrorKind::InvalidValue, path, Location::File, "mesh", m);
    check_indices(mesh).map_err(bad)?;
    let n = mesh.positions.len();
    let colors = mesh.colors.len() == n && n > 0;
    let normals = mesh.normals.len() == n && n > 0;
    let uvs = mesh.has_uvs() && mesh.face_uvs.len() == mesh.faces.len();
    let mut s = String::from("# ddc\n");
    if let Some(tex) = &mesh.texture_path {
        let file_name = path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mtl_name = format!("{file_name}.mtl");
        let dir = path.parent().unwrap_or(Path::new(""));
        let rel = tex
            .strip_prefix(dir)
            .map(Path::to_path_buf)
            .unwrap_or_else(|_| std::path::absolute(tex).unwrap_or(tex.clone()));
        let mtl = format!(
            "newmtl material0\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nmap_Kd {}\n",
            rel.display()
        );
        ddc_core::atomic::write_atomic(&dir.join(&mtl_name), |w| w.write_all(mtl.as_bytes()))?;
        let _ = writeln!(s, "mtllib ./{mtl_name}");
    }
    let scale = decimal(unit_scale);
    let unscale = |v: f32| ((f64::from(v) / scale) as f32).to_string();
    for (i, p) in mesh.positions.iter().enumerate() {
        let _ = write!(s, "v {} {} {}", unscale(p.x), unscale(p.y), unscale(p.z));
        if colors {
            let c = mesh.colors[i];
            let _ = write!(s, " {} {} {}", c.x, c.y, c.z);
        }
        s.push('\n');
    }
    if uvs {
        for t in &mesh.uvs {
            let _ = writeln!(s, "vt {} {}", t.x, t.y);
        }
    }
    if normals {
        for v in &mesh.normals {
            let _ = writeln!(s, "vn {} {} {}", v.x, v.y, v.z);
        }
    }
    if mesh.texture_path.is_some() {
        s.push_str("usemtl material0\n");
    }
    for (f, face) in mesh.faces.iter().enumerate() {
        s.push('f');
        for (c, &v) in face.iter().enumerate() {
            let v = v + 1;
            let _ = match (uvs, normals) {
                (true, true) => write!(s, " {v}/{}/{v}", mesh.face_uvs[f][c] + 1),
                (true, false) => write!(s, " {v}/{}", mesh.face_uvs[f][c] + 1),
                (false, true) => write!(s, " {v}//{v}"),
                (false, false) => write!(s, " {v}"),
            };
        }
        s.push('\n');
    }
    ddc_core::atomic::write_atomic(path, |w| w.write_all(s.as_bytes()))
}

/// Checks that faces index `positions` and face uvs index `uvs`.
pub(crate) fn check_indices(mesh: &Mesh) -> std::result::Result<(), String> {
    let n = mesh.positions.len();
    if let Some((f, face)) = mesh
        .faces
        .iter()
        .enumerate()
        .find(|(_, f)| f.iter().any(|&i| i as usize >= n))
    {
        return Err(format!("face {f} {face:?} indexes past {n} vertices"));
    }
    if !mesh.face_uvs.is_empty() {
        if mesh.face_uvs.len() != mesh.faces.len() {
            return Err(format!(
                "{} face uv triples for {} faces",
                mesh.face_uvs.len(),
                mesh.faces.len()
            ));
        }
        let u = mesh.uvs.len();
        if let Some((f, t)) = mesh
            .face_uvs
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= u))
        {
            return Err(format!("face {f} uv indices {t:?} past {u} uvs"));
        }
    }
    Ok(())
}
