//! A tiny character built in code: a 66-vertex cylinder "torso" on a 9-joint skeleton whose
//! root chain is tx, ty, tz (prismatic), ry, rz, rx (revolute), with a spine and a leg, and a
//! short synthetic walk.
#![allow(dead_code)]

use ddc_character::{Character, CharacterParts, GraphParams};
use ddc_core::{Dof, Joint, JointKind, Mesh, Skeleton, Skin};
use glam::{Quat, Vec3};

/// Root DOFs of [`skeleton`]: tx, ty, tz, ry, rz, rx are DOFs 0–5.
pub const D: usize = 9;

fn joint(name: &str, kind: JointKind, parent: Option<usize>, offset: Vec3, axis: Vec3) -> Joint {
    Joint {
        name: name.into(),
        kind,
        parent,
        offset,
        axis,
        scale: 1.0,
    }
}

fn dof(name: &str, j: usize, w: f32) -> Dof {
    Dof {
        name: name.into(),
        limits: None,
        joints: vec![(j, w)],
    }
}

/// The skeleton; `ry_weight` is the joint×DOF weight of the heading DOF (Skeletool files use
/// e.g. 3), `rot_axes` the root rotation axes in chain order (outermost first).
pub fn skeleton_with(ry_weight: f32, rot_axes: [Vec3; 3]) -> Skeleton {
    use JointKind::{Prismatic as P, Revolute as R};
    let names = |a: Vec3| {
        if a == Vec3::X {
            "rx"
        } else if a == Vec3::Y {
            "ry"
        } else {
            "rz"
        }
    };
    let mut joints = vec![
        joint("root_tx", P, None, Vec3::new(0.0, 1.0, 0.0), Vec3::X),
        joint("root_ty", P, Some(0), Vec3::ZERO, Vec3::Y),
        joint("root_tz", P, Some(1), Vec3::ZERO, Vec3::Z),
    ];
    for (i, a) in rot_axes.iter().enumerate() {
        let n = format!("root_{}", names(*a));
        joints.push(joint(&n, R, Some(2 + i), Vec3::ZERO, *a));
    }
    joints.push(joint(
        "spine_rx",
        R,
        Some(5),
        Vec3::new(0.0, 0.3, 0.0),
        Vec3::X,
    ));
    joints.push(joint("spine_rz", R, Some(6), Vec3::ZERO, Vec3::Z));
    joints.push(joint(
        "leg_rx",
        R,
        Some(5),
        Vec3::new(0.1, -0.2, 0.0),
        Vec3::X,
    ));
    let mut dofs: Vec<Dof> = joints
        .iter()
        .enumerate()
        .map(|(j, jt)| dof(&jt.name, j, 1.0))
        .collect();
    // The DOF of the ±y root joint carries the weight.
    for d in dofs.iter_mut().take(6).skip(3) {
        if d.name == "root_ry" {
            d.joints[0].1 = ry_weight;
        }
    }
    Skeleton {
        joints,
        dofs,
        ..Default::default()
    }
}

/// The default skeleton: rotation order y, z, x, heading weight 1.
pub fn skeleton() -> Skeleton {
    skeleton_with(1.0, [Vec3::Y, Vec3::Z, Vec3::X])
}

/// A closed cylinder along +y from y = 0.6 to 1.6, radius 0.15: 8 × 8 ring vertices + 2 caps.
pub fn cylinder() -> Mesh {
    let (seg, rings, r) = (8usize, 8usize, 0.15f32);
    let mut positions = Vec::new();
    for k in 0..rings {
        let y = 0.6 + k as f32 / (rings - 1) as f32;
        for s in 0..seg {
            let a = std::f32::consts::TAU * s as f32 / seg as f32;
            positions.push(Vec3::new(r * a.cos(), y, r * a.sin()));
        }
    }
    let bottom = positions.len() as u32;
    positions.push(Vec3::new(0.0, 0.6, 0.0));
    let top = positions.len() as u32;
    positions.push(Vec3::new(0.0, 1.6, 0.0));
    let id = |k: usize, s: usize| (k * seg + s % seg) as u32;
    let mut faces = Vec::new();
    for k in 0..rings - 1 {
        for s in 0..seg {
            let (a, b, c, d) = (id(k, s), id(k, s + 1), id(k + 1, s + 1), id(k + 1, s));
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

fn smoothstep(x: f32) -> f32 {
    let t = x.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The character on `skeleton`: bones root (joint 5), spine (joint 7), leg (joint 8).
pub fn character_on(skeleton: Skeleton) -> Character {
    let mesh = cylinder();
    let influences = mesh
        .positions
        .iter()
        .map(|p| {
            let spine = smoothstep((p.y - 1.1) / 0.3);
            let leg = smoothstep((0.95 - p.y) / 0.3) * if p.x > 0.0 { 1.0 } else { 0.3 };
            vec![(0u16, 1.0), (1u16, 2.0 * spine), (2u16, leg)]
        })
        .collect();
    let skin = Skin {
        bones: vec!["root".into(), "spine".into(), "leg".into()],
        bone_joints: vec![5, 7, 8],
        influences,
        inverse_bind: vec![],
    };
    Character::new(CharacterParts {
        mesh,
        skeleton,
        skin,
        graph_params: GraphParams {
            target_nodes: 10,
            seed: 1,
        },
        ..Default::default()
    })
    .expect("test character")
}

/// The default character.
pub fn character() -> Character {
    character_on(skeleton())
}

/// A walk of `t` frames: the root moves and turns, spine and leg swing. `moving: false`
/// keeps the root translation fixed at a non-zero place (an in-place motion).
pub fn walk(frames: usize, moving: bool) -> Vec<Vec<f32>> {
    (0..frames)
        .map(|i| {
            let s = i as f32 * 0.4;
            let (tx, ty, tz) = if moving {
                (0.2 * s + 0.1, 0.03 * (3.0 * s).sin(), 0.5 * s.sin() - 0.2)
            } else {
                (0.3, 0.02, -0.4)
            };
            vec![
                tx,
                ty,
                tz,
                0.7 + 0.5 * s,
                0.1 * s.sin(),
                0.15 * (2.0 * s).cos(),
                0.3 * s.sin(),
                0.2 * s.cos(),
                0.6 * (1.5 * s).sin(),
            ]
        })
        .collect()
}

/// Every frame moved by `c` in world space (root translation DOFs tx, ty, tz at 0–2).
pub fn translated(frames: &[Vec<f32>], c: Vec3) -> Vec<Vec<f32>> {
    frames
        .iter()
        .map(|f| {
            let mut g = f.clone();
            g[0] += c.x;
            g[1] += c.y;
            g[2] += c.z;
            g
        })
        .collect()
}

/// Every frame rotated by `phi` about the world y axis (through the origin): the root
/// translation rotates and the heading DOF (index `ry`, weight `w`) grows by phi / w. Exact
/// because the root offset lies on the y axis and the y joint is outermost.
pub fn rotated_y(frames: &[Vec<f32>], phi: f32, ry: usize, w: f32) -> Vec<Vec<f32>> {
    let q = Quat::from_rotation_y(phi);
    frames
        .iter()
        .map(|f| {
            let mut g = f.clone();
            let z = q * Vec3::new(f[0], f[1], f[2]);
            g[0] = z.x;
            g[1] = z.y;
            g[2] = z.z;
            g[ry] += phi / w;
            g
        })
        .collect()
}
