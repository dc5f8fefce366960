//! Tiny test data built in code: chains, cylinders, grids.
#![allow(dead_code)]

use ddc_core::{Dof, Joint, JointKind, Mesh, Skeleton, Skin};
use glam::Vec3;

pub fn joint(
    name: &str,
    kind: JointKind,
    parent: Option<usize>,
    offset: Vec3,
    axis: Vec3,
) -> Joint {
    Joint {
        name: name.into(),
        kind,
        parent,
        offset,
        axis,
        scale: 1.0,
    }
}

pub fn dof(name: &str, joints: &[(usize, f32)]) -> Dof {
    Dof {
        name: name.into(),
        limits: None,
        joints: joints.to_vec(),
    }
}
/// A closed cylinder along +y: radius `r`, from y=0 to y=`h`, `seg` around, `rings` rows,
/// capped with one centre vertex per end; faces counter-clockwise seen from outside.
pub fn cylinder(r: f32, h: f32, seg: usize, rings: usize) -> Mesh {
    let mut positions = Vec::new();
    for k in 0..rings {
        let y = h * k as f32 / (rings - 1) as f32;
        for s in 0..seg {
            let a = std::f32::consts::TAU * s as f32 / seg as f32;
            positions.push(Vec3::new(r * a.cos(), y, r * a.sin()));
        }
    }
    let bottom = positions.len() as u32;
    positions.push(Vec3::ZERO);
    let top = positions.len() as u32;
    positions.push(Vec3::new(0.0, h, 0.0));
    let id = |k: usize, s: usize| (k * seg + s % seg) as u32;
    let mut faces = Vec::new();
    for k in 0..rings - 1 {
        for s in 0..seg {
            let (a, b, c, d) = (id(k, s), id(k, s + 1), id(k + 1, s + 1), id(k + 1, s));
            // Angle grows from +x towards +z; outward normals need (a, d, b) order.
            faces.push([a, d, b]);
            faces.push([b, d, c]);
        }
    }
    for s in 0..seg {
        faces.push([bottom, id(0, s), id(0, s + 1)]);
        faces.push([top, id(rings - 1, s + 1), id(rings - 1, s)]);
    }
    Mesh {
        positions,
        faces,
        ..Default::default()
    }
}

/// Signed volume of a closed mesh (positive for outward-facing triangles).
pub fn signed_volume(faces: &[[u32; 3]], p: &[Vec3]) -> f32 {
    faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| p[i as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// A two-joint skeleton for the cylinder: root at the origin (DOF 0 rotates it about y) and a
/// twist joint at (0, h/2, 0) about y (DOF 1), plus a skin with a smooth ramp between them.
pub fn twist_rig(mesh: &Mesh, h: f32) -> (Skeleton, Skin) {
    let skeleton = Skeleton {
        joints: vec![
            joint("root_ry", JointKind::Revolute, None, Vec3::ZERO, Vec3::Y),
            joint(
                "upper_ry",
                JointKind::Revolute,
                Some(0),
                Vec3::new(0.0, h / 2.0, 0.0),
                Vec3::Y,
            ),
        ],
        dofs: vec![dof("root_ry", &[(0, 1.0)]), dof("twist", &[(1, 1.0)])],
        ..Default::default()
    };
    let influences = mesh
        .positions
        .iter()
        .map(|p| {
            let t = ((p.y / h - 0.25) / 0.5).clamp(0.0, 1.0);
            let w1 = t * t * (3.0 - 2.0 * t);
            vec![(0u16, 1.0 - w1), (1u16, w1)]
        })
        .collect();
    let skin = Skin {
        bones: vec!["root".into(), "upper".into()],
        bone_joints: vec![],
        influences,
        inverse_bind: vec![],
    };
    (skeleton, skin)
}

/// A flat `nx × ny` grid in the xz plane with spacing `h`, two triangles per cell.
pub fn grid(nx: usize, ny: usize, h: f32) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            positions.push(Vec3::new(i as f32 * h, 0.0, j as f32 * h));
        }
    }
    let id = |i: usize, j: usize| (j * nx + i) as u32;
    let mut faces = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            faces.push([id(i, j), id(i, j + 1), id(i + 1, j)]);
            faces.push([id(i + 1, j), id(i, j + 1), id(i + 1, j + 1)]);
        }
    }
    Mesh {
        positions,
        faces,
        ..Default::default()
    }
}

/// Two disjoint meshes as one.
pub fn union(a: &Mesh, b: &Mesh) -> Mesh {
    let off = a.positions.len() as u32;
    let mut m = a.clone();
    m.positions.extend_from_slice(&b.positions);
    m.faces.extend(b.faces.iter().map(|f| f.map(|i| i + off)));
    m
}
