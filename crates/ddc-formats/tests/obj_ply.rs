//! OBJ and PLY: round trips, corner forms, units, and PLY type variants.

use ddc_core::glam::{Vec2, Vec3};
use ddc_core::{ErrorKind, Mesh};
use ddc_formats::obj::{read_obj, read_obj_scaled, write_obj, write_obj_scaled};
use ddc_formats::ply::{read_ply, write_ply, PlyEncoding};
use ddc_testkit::{assert_slices_close, Tol};
use std::path::{Path, PathBuf};

fn put(dir: &Path, name: &str, data: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, data).unwrap();
    p
}

/// A closed octahedron with normals, colours and per-corner uvs (seams included).
fn octahedron() -> Mesh {
    let positions = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let faces = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    let colors = (0..6)
        .map(|i| Vec3::new(i as f32 / 5.0, 1.0 - i as f32 / 5.0, 0.2))
        .collect();
    let uvs = (0..24).map(|k| Vec2::new(k as f32 / 24.0, 0.5)).collect();
    let face_uvs = (0..8).map(|f| [3 * f, 3 * f + 1, 3 * f + 2]).collect();
    Mesh {
        normals: positions.clone(),
        positions,
        faces,
        colors,
        uvs,
        face_uvs,
        texture_path: None,
    }
}

fn corner_uvs(m: &Mesh) -> Vec<Vec2> {
    m.face_uvs
        .iter()
        .flatten()
        .map(|&t| m.uvs[t as usize])
        .collect()
}

#[test]
fn obj_round_trip_with_texture() {
    let dir = tempfile::tempdir().unwrap();
    let mut m = octahedron();
    m.texture_path = Some(dir.path().join("tex").join("skin.png"));
    let p = dir.path().join("o.obj");
    write_obj(&p, &m).unwrap();
    assert!(dir.path().join("o.obj.mtl").is_file());
    let back = read_obj(&p).unwrap();
    assert_eq!(back, m);
}

#[test]
fn obj_units_scale_both_ways() {
    let dir = tempfile::tempdir().unwrap();
    let m = octahedron();
    let p = dir.path().join("mm.obj");
    write_obj_scaled(&p, &m, 0.001).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("\nv 1000 0 0 "), "written in mm:\n{text}");
    let back = read_obj_scaled(&p, 0.001).unwrap();
    assert_eq!(back.positions, m.positions, "mm → m exact for round values");
    let raw = read_obj(&p).unwrap();
    assert_eq!(raw.positions[0], Vec3::new(1000.0, 0.0, 0.0));
    let e = read_obj_scaled(&p, 0.0).unwrap_err();
    assert_eq!(
        (e.kind, e.field.as_str()),
        (ErrorKind::InvalidValue, "unit_scale")
    );
}

#[test]
fn obj_corner_forms_negative_indices_and_polygons() {
    let dir = tempfile::tempdir().unwrap();
    let text = "# comment\r\no thing\r\nv 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0 # inline\r\nv 0 0 1\r\n\
                vt 0 0\r\nvt 1 0\r\nvt 1 1\r\nvt 0 1\r\nvn 0 0 2\r\nvn 0 0 -1\r\ng part\r\ns 1\r\nusemtl none\r\n\
                f 1/1/1 2/2/1 3/3/1 4/4/1\r\nf -5/-4/-1 -2/-1/-1 -1/-2/-1\r\nf 1//1 2//1 5//2\r\nf 2 3 5 4 1\r\nl 1 2\r\n";
    let m = read_obj(&put(dir.path(), "a.obj", text.as_bytes())).unwrap();
    // Quad → 2 fans, triangle, triangle, pentagon → 3 fans.
    assert_eq!(
        m.faces,
        vec![
            [0, 1, 2],
            [0, 2, 3],
            [0, 3, 4],
            [0, 1, 4],
            [1, 2, 4],
            [1, 4, 3],
            [1, 3, 0]
        ]
    );
    assert_eq!(
        m.face_uvs.len(),
        m.faces.len(),
        "faces without uvs get the dummy uv"
    );
    assert_eq!(m.face_uvs[0], [0, 1, 2]);
    assert_eq!(m.face_uvs[2], [0, 3, 2], "negative uv indices");
    assert_eq!(m.face_uvs[3], [4, 4, 4]);
    assert_eq!(m.uvs[4], Vec2::ZERO);
    // Vertex 0 sees +z twice and -z once: the average of unit normals points to +z.
    assert_slices_close(
        "normal 0",
        &m.normals[0].to_array(),
        &Vec3::Z.to_array(),
        Tol::abs(1e-6),
    );
    // Vertex 4 sees -z (from the second face) and -z: unit -z.
    assert_slices_close(
        "normal 4",
        &m.normals[4].to_array(),
        &(-Vec3::Z).to_array(),
        Tol::abs(1e-6),
    );
    assert_eq!(m.normals.len(), 5);
}

#[test]
fn obj_mtl_texture_resolved_relative_to_obj() {
    let dir = tempfile::tempdir().unwrap();
    put(
        dir.path(),
        "actor.obj.mtl",
        b"newmtl m\nKd 1 1 1\nmap_Kd -s 1 1 1 actor.png\n",
    );
    let text = "mtllib ./actor.obj.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n";
    let m = read_obj(&put(dir.path(), "actor.obj", text.as_bytes())).unwrap();
    assert_eq!(m.texture_path, Some(dir.path().join("./actor.png")));
}

#[test]
fn ply_round_trip_both_encodings() {
    let dir = tempfile::tempdir().unwrap();
    let m = octahedron();
    for enc in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian] {
        let p = dir.path().join(format!("{enc:?}.ply"));
        write_ply(&p, &m, enc).unwrap();
        let back = read_ply(&p).unwrap();
        assert_eq!(
            (&back.positions, &back.faces, &back.normals),
            (&m.positions, &m.faces, &m.normals),
            "{enc:?}"
        );
        for (i, (a, b)) in back.colors.iter().zip(&m.colors).enumerate() {
            assert_slices_close(
                &format!("{enc:?} colour {i}"),
                &a.to_array(),
                &b.to_array(),
                Tol::abs(0.5 / 255.0),
            );
        }
        assert_eq!(back.colors.len(), 6);
        assert_eq!(corner_uvs(&back), corner_uvs(&m), "{enc:?} uvs per corner");
    }
    // A bare mesh writes and reads without optional properties.
    let bare = Mesh {
        positions: m.positions.clone(),
        faces: m.faces.clone(),
        ..Mesh::default()
    };
    let p = dir.path().join("bare.ply");
    write_ply(&p, &bare, PlyEncoding::BinaryLittleEndian).unwrap();
    assert_eq!(read_ply(&p).unwrap(), bare);
}

#[test]
fn ply_binary_with_double_uint_and_extra_elements() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = b"ply\r\nformat binary_little_endian 1.0\r\ncomment test\r\nobj_info x\r\nelement vertex 4\r\n\
property double x\r\nproperty double y\r\nproperty double z\r\nproperty ushort red\r\nproperty ushort green\r\n\
property ushort blue\r\nproperty float quality\r\nproperty float s\r\nproperty float t\r\nelement face 1\r\n\
property int flags\r\nproperty list int uint vertex_index\r\nelement edge 1\r\nproperty list uchar short vertex\r\nend_header\r\n"
        .to_vec();
    let pts = [
        [0.0f64, 0.0, 0.0],
        [1.5, 0.0, 0.0],
        [1.5, 2.5, 0.0],
        [0.0, 2.5, -1.0],
    ];
    for (i, p) in pts.iter().enumerate() {
        p.iter().for_each(|v| b.extend_from_slice(&v.to_le_bytes()));
        [65535u16, 0, 32768]
            .iter()
            .for_each(|v| b.extend_from_slice(&v.to_le_bytes()));
        b.extend_from_slice(&7.0f32.to_le_bytes());
        b.extend_from_slice(&(i as f32 * 0.25).to_le_bytes());
        b.extend_from_slice(&0.5f32.to_le_bytes());
    }
    b.extend_from_slice(&9i32.to_le_bytes());
    b.extend_from_slice(&4i32.to_le_bytes());
    [0u32, 1, 2, 3]
        .iter()
        .for_each(|v| b.extend_from_slice(&v.to_le_bytes()));
    b.push(2);
    [0i16, 1]
        .iter()
        .for_each(|v| b.extend_from_slice(&v.to_le_bytes()));
    let m = read_ply(&put(dir.path(), "q.ply", &b)).unwrap();
    assert_eq!(m.positions[2], Vec3::new(1.5, 2.5, 0.0));
    assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3]]);
    assert_slices_close(
        "ushort colour",
        &m.colors[0].to_array(),
        &Vec3::new(1.0, 0.0, 32768.0 / 65535.0).to_array(),
        Tol::abs(1e-6),
    );
    assert_eq!(m.face_uvs, m.faces, "per-vertex uvs indexed like the faces");
    assert_eq!(m.uvs[3], Vec2::new(0.75, 0.5));
}

#[test]
fn ply_ascii_crlf_polygon_and_big_endian() {
    let dir = tempfile::tempdir().unwrap();
    let text = "ply\r\nformat ascii 1.0\r\nelement vertex 5\r\nproperty float x\r\nproperty float y\r\n\
                property float z\r\nproperty uchar red\r\nproperty uchar green\r\nproperty uchar blue\r\n\
                element face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n\
                0 0 0 255 0 0\r\n1 0 0 0 255 0\r\n1 1 0 0 0 255\r\n0 1 0 0 0 0\r\n\r\n0.5 1.5 0 255 255 255\r\n5 0 1 2 3 4\r\n";
    let m = read_ply(&put(dir.path(), "a.ply", text.as_bytes())).unwrap();
    assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    assert_eq!(m.colors[1], Vec3::Y);
    let be = text.replace("ascii", "binary_big_endian");
    let e = read_ply(&put(dir.path(), "b.ply", be.as_bytes())).unwrap_err();
    assert_eq!(
        (e.kind, e.location, e.field.as_str()),
        (
            ErrorKind::Unsupported,
            ddc_core::Location::Line(2),
            "format"
        )
    );
}

#[test]
fn obj_to_ply_to_obj_keeps_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let m = octahedron();
    let p = dir.path().join("x.ply");
    write_ply(&p, &m, PlyEncoding::BinaryLittleEndian).unwrap();
    let o = dir.path().join("x.obj");
    write_obj(&o, &read_ply(&p).unwrap()).unwrap();
    let back = read_obj(&o).unwrap();
    assert_eq!(
        (&back.positions, &back.faces, &back.normals),
        (&m.positions, &m.faces, &m.normals)
    );
    assert_eq!(corner_uvs(&read_obj(&o).unwrap()), corner_uvs(&m));
}
