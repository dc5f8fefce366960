//! The PLY writer.

use super::PlyEncoding;
use ddc_core::error::Result;
use ddc_core::{ErrorKind, InputError, Location, Mesh};
use std::path::Path;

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
    ddc_core::atomic::write_atomic(path, |w| {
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
