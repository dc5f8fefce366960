//! Procedural test content: spheres, cubes, checker textures and look-at cameras. Used by
//! the tests, the golden image and the benchmark; handy for synthetic scenes elsewhere.

use crate::image::RgbImage;
use ddc_core::{Camera, Mesh};
use glam::{Mat3, Mat4, Vec2, Vec3};

/// A pinhole camera at `eye` looking at `target` (OpenCV axes: x right, y down, z forward),
/// with world `up` (y up in ddc), square pixels, vertical field of view `fov_y` (radians)
/// and the principal point at the image centre. A degenerate `up` (parallel to the view
/// direction) falls back to another axis, so this never produces NaNs for finite inputs.
pub fn look_at(
    name: &str,
    width: u32,
    height: u32,
    fov_y: f32,
    eye: Vec3,
    target: Vec3,
    up: Vec3,
) -> Camera {
    let fwd = (target - eye).normalize_or(Vec3::Z);
    let mut right = fwd.cross(up);
    if right.length_squared() < 1e-12 {
        right = fwd.cross(Vec3::X);
        if right.length_squared() < 1e-12 {
            right = fwd.cross(Vec3::Z);
        }
    }
    let right = right.normalize();
    let down = fwd.cross(right);
    let r = Mat3::from_cols(right, down, fwd).transpose(); // rows: right, down, forward
    let t = -(r * eye);
    let mut extrinsic = Mat4::from_mat3(r);
    extrinsic.w_axis = t.extend(1.0);
    let f = 0.5 * height as f32 / (0.5 * fov_y).tan();
    let intrinsic = Mat3::from_cols(
        Vec3::new(f, 0.0, 0.0),
        Vec3::new(0.0, f, 0.0),
        Vec3::new(0.5 * width as f32, 0.5 * height as f32, 1.0),
    );
    Camera {
        name: name.to_string(),
        sensor: [36.0, 36.0 * height as f32 / width.max(1) as f32],
        width,
        height,
        intrinsic,
        extrinsic,
    }
}

/// `count` cameras on a horizontal circle of `radius` around `center` at height offset
/// `height_offset`, all looking at `center`.
pub fn orbit_cameras(
    count: usize,
    width: u32,
    height: u32,
    fov_y: f32,
    center: Vec3,
    radius: f32,
    height_offset: f32,
) -> Vec<Camera> {
    (0..count)
        .map(|i| {
            let a = i as f32 / count.max(1) as f32 * std::f32::consts::TAU;
            let eye = center + Vec3::new(radius * a.sin(), height_offset, radius * a.cos());
            look_at(
                &format!("cam{i:03}"),
                width,
                height,
                fov_y,
                eye,
                center,
                Vec3::Y,
            )
        })
        .collect()
}

/// A UV sphere of `radius` at the origin with `rings ≥ 2` latitude bands and `segments ≥ 3`
/// longitude slices: `2 + (rings−1)·segments` vertices, `2·segments·(rings−1)` triangles,
/// counter-clockwise from outside, with unit normals and per-corner uvs (u around the
/// equator from the seam, v = 1 at the north pole, so the seam has its own uv column).
pub fn uv_sphere(radius: f32, rings: u32, segments: u32) -> Mesh {
    let rings = rings.max(2);
    let segs = segments.max(3);
    let mut positions = vec![Vec3::new(0.0, radius, 0.0)];
    for r in 1..rings {
        let th = r as f32 / rings as f32 * std::f32::consts::PI;
        for s in 0..segs {
            let ph = s as f32 / segs as f32 * std::f32::consts::TAU;
            positions.push(radius * Vec3::new(th.sin() * ph.sin(), th.cos(), th.sin() * ph.cos()));
        }
    }
    positions.push(Vec3::new(0.0, -radius, 0.0));
    let south = positions.len() as u32 - 1;
    let vid = |r: u32, s: u32| 1 + (r - 1) * segs + (s % segs);
    // uv grid: (segs+1) columns × (rings+1) rows, row r at v = 1 − r/rings.
    let mut uvs = Vec::new();
    for r in 0..=rings {
        for s in 0..=segs {
            uvs.push(Vec2::new(
                s as f32 / segs as f32,
                1.0 - r as f32 / rings as f32,
            ));
        }
    }
    let uid = |r: u32, s: u32| r * (segs + 1) + s;
    let mut faces = Vec::new();
    let mut face_uvs = Vec::new();
    for s in 0..segs {
        // North cap: pole, ring 1 at s, ring 1 at s+1 (counter-clockwise from outside).
        faces.push([0, vid(1, s), vid(1, s + 1)]);
        face_uvs.push([uid(0, s), uid(1, s), uid(1, s + 1)]);
        for r in 1..rings - 1 {
            let (a, b, c, d) = (vid(r, s), vid(r + 1, s), vid(r + 1, s + 1), vid(r, s + 1));
            let (ua, ub, uc, ud) = (uid(r, s), uid(r + 1, s), uid(r + 1, s + 1), uid(r, s + 1));
            faces.push([a, b, c]);
            face_uvs.push([ua, ub, uc]);
            faces.push([a, c, d]);
            face_uvs.push([ua, uc, ud]);
        }
        faces.push([vid(rings - 1, s), south, vid(rings - 1, s + 1)]);
        face_uvs.push([uid(rings - 1, s), uid(rings, s), uid(rings - 1, s + 1)]);
    }
    let normals = positions.iter().map(|p| p.normalize_or_zero()).collect();
    Mesh {
        positions,
        faces,
        normals,
        colors: Vec::new(),
        uvs,
        face_uvs,
        texture_path: None,
    }
}

/// An axis-aligned cube centred at `center` with edge `size`: 8 vertices, 12 triangles,
/// counter-clockwise from outside, no uvs.
pub fn cube(center: Vec3, size: f32) -> Mesh {
    let h = 0.5 * size;
    let positions: Vec<Vec3> = (0..8)
        .map(|i| {
            let s = |b: u32| if i & b != 0 { h } else { -h };
            center + Vec3::new(s(1), s(2), s(4))
        })
        .collect();
    // Quads as (a, b, c, d) counter-clockwise seen from outside.
    let quads = [
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
    ];
    let faces = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh {
        positions,
        faces,
        ..Mesh::default()
    }
}

/// A `size × size` checker texture with `cells × cells` squares alternating `a` and `b`
/// (cell (0,0) at the top-left of the image is `a`).
pub fn checker_texture(size: u32, cells: u32, a: [f32; 3], b: [f32; 3]) -> RgbImage {
    let cells = cells.max(1);
    RgbImage::from_fn(size, size, |x, y| {
        let cx = x * cells / size.max(1);
        let cy = y * cells / size.max(1);
        if (cx + cy).is_multiple_of(2) {
            a
        } else {
            b
        }
    })
}
