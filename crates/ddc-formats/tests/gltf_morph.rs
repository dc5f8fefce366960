//! The morph-target export read back by ddc's own reader: every keyframe's positions and times,
//! and a typed error naming the field for a file whose keyframes do not fit its targets.

use ddc_core::glam::{Vec2, Vec3};
use ddc_core::{ErrorKind, Mesh};
use ddc_formats::gltf_morph::{corner_vertices, read_morph_glb, write_morph_glb};

fn quad() -> Mesh {
    Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)],
        faces: vec![[0, 1, 2], [2, 1, 3]],
        uvs: vec![Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE, Vec2::new(0.5, 0.5)],
        // Vertex 2 has two uvs: it becomes two glTF vertices.
        face_uvs: vec![[0, 1, 2], [4, 1, 3]],
        ..Mesh::default()
    }
}

#[test]
fn morph_glb_round_trips_every_keyframe() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.glb");
    let mesh = quad();
    let frames: Vec<Vec<Vec3>> = (0..5)
        .map(|k| {
            let k = k as f32;
            mesh.positions
                .iter()
                .map(|p| *p * (1.0 + 0.1 * k) + Vec3::new(0.0, 0.0, 0.01 * k * k))
                .collect()
        })
        .collect();
    write_morph_glb(&path, &mesh, None, &frames, 25.0).unwrap();
    let clip = read_morph_glb(&path).unwrap();
    let (corners, _) = corner_vertices(&mesh);
    assert_eq!(corners.len(), 5, "vertex 2 split by its two uvs");
    assert_eq!(clip.frames.len(), frames.len());
    for (k, (got, want)) in clip.frames.iter().zip(&frames).enumerate() {
        assert!(
            (clip.times[k] - k as f32 / 25.0).abs() < 1e-6,
            "time {k}: {}",
            clip.times[k]
        );
        for (i, (&(v, _), p)) in corners.iter().zip(got).enumerate() {
            let d = (want[v as usize] - *p).abs().max_element();
            assert!(d <= 1e-6, "frame {k} vertex {i}: |Δ| {d}");
        }
    }
}

#[test]
fn morph_glb_of_a_plain_gltf_is_a_typed_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("plain.glb");
    let src = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/rigged_figure/RiggedFigure.glb"
    );
    std::fs::copy(src, &path).unwrap();
    let e = read_morph_glb(&path).expect_err("no morph targets");
    assert_eq!(e.kind, ErrorKind::InvalidValue, "{e}");
    assert!(e.to_string().contains("plain.glb"), "{e}");
}
