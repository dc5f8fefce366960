//! Helpers shared by the tensor-character and stage tests: a deterministic generator and a
//! tiny rigged character built in code (a bending cylinder with an embedded graph).
#![allow(dead_code)]

use burn::tensor::{Device, Tensor, TensorData};
use ddc_character::{Character, CharacterParts, GraphParams};
use ddc_core::glam::{Vec2, Vec3};
use ddc_core::{Dof, Joint, JointKind, Mesh, Skeleton, Skin};

/// A tiny deterministic generator (64-bit LCG, high bits).
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }

    /// Uniform index below `n`.
    pub fn index(&mut self, n: usize) -> usize {
        ((self.next() * n as f32) as usize).min(n.saturating_sub(1))
    }

    /// `n` points with coordinates in [−s, s).
    pub fn points(&mut self, n: usize, s: f32) -> Vec<Vec3> {
        (0..n)
            .map(|_| Vec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s)))
            .collect()
    }
}

/// The autodiff flex device every test runs on.
pub fn device() -> Device {
    Device::flex().autodiff()
}

/// `[B, len, 3]` tensor of `B` point lists.
pub fn t_points(frames: &[Vec<Vec3>], device: &Device) -> Tensor<3> {
    let n = frames.first().map_or(0, Vec::len);
    let v: Vec<f32> = frames.iter().flatten().flat_map(|p| p.to_array()).collect();
    Tensor::from_data(TensorData::new(v, [frames.len(), n, 3]), device)
}

/// The tensor's values as f32.
pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32 tensor")
}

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

fn dof(name: &str, j: usize) -> Dof {
    Dof {
        name: name.into(),
        limits: None,
        joints: vec![(j, 1.0)],
    }
}

/// A closed cylinder along +y centred at the origin: radius `r`, height `h`, `seg` around,
/// `rings` rows, one centre vertex per cap; faces counter-clockwise seen from outside.
pub fn cylinder(r: f32, h: f32, seg: usize, rings: usize) -> Mesh {
    let mut positions = Vec::new();
    for k in 0..rings {
        let y = h * (k as f32 / (rings - 1) as f32 - 0.5);
        for s in 0..seg {
            let a = std::f32::consts::TAU * s as f32 / seg as f32;
            positions.push(Vec3::new(r * a.cos(), y, r * a.sin()));
        }
    }
    let bottom = positions.len() as u32;
    positions.push(Vec3::new(0.0, -h / 2.0, 0.0));
    let top = positions.len() as u32;
    positions.push(Vec3::new(0.0, h / 2.0, 0.0));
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

/// A bending cylinder (radius 0.25 m, height 1.2 m, `seg × rings` side vertices + 2 caps)
/// with DOFs: 0 root translation x (m), 1 root rotation about y, 2 bend about z at mid
/// height; a smooth skin ramp between the two rotating joints; an embedded graph of about
/// `nodes` nodes.
pub fn tiny_character(seg: usize, rings: usize, nodes: usize) -> Character {
    let h = 1.2;
    let mesh = cylinder(0.25, h, seg, rings);
    let skeleton = Skeleton {
        joints: vec![
            joint("root_tx", JointKind::Prismatic, None, Vec3::ZERO, Vec3::X),
            joint("root_ry", JointKind::Revolute, Some(0), Vec3::ZERO, Vec3::Y),
            joint("bend_rz", JointKind::Revolute, Some(1), Vec3::ZERO, Vec3::Z),
        ],
        dofs: vec![dof("tx", 0), dof("ry", 1), dof("bend", 2)],
        ..Default::default()
    };
    let influences = mesh
        .positions
        .iter()
        .map(|p| {
            let t = ((p.y / h + 0.25) / 0.5).clamp(0.0, 1.0);
            let w1 = t * t * (3.0 - 2.0 * t);
            let mut v = vec![(0u16, 1.0 - w1)];
            if w1 > 0.0 {
                v.push((1u16, w1));
            }
            v
        })
        .collect();
    let skin = Skin {
        bones: vec!["lower".into(), "upper".into()],
        bone_joints: vec![1, 2],
        influences,
        inverse_bind: vec![],
    };
    Character::new(CharacterParts {
        mesh,
        skeleton,
        skin,
        graph_params: GraphParams {
            target_nodes: nodes,
            seed: 3,
        },
        ..Default::default()
    })
    .expect("tiny character")
}

/// Cylindrical uvs (u around, v up), one per vertex, corners indexed like the faces.
pub fn with_uvs(mut mesh: Mesh) -> Mesh {
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    mesh.uvs = mesh
        .positions
        .iter()
        .map(|p| {
            let u = (p.z.atan2(p.x) / std::f32::consts::TAU).rem_euclid(1.0);
            Vec2::new(u, (p.y - lo) / (hi - lo))
        })
        .collect();
    mesh.face_uvs = mesh.faces.clone();
    mesh
}

pub fn texture(s: u32) -> image::RgbImage {
    image::RgbImage::from_fn(s, s, |x, y| {
        image::Rgb([
            (60 + 150 * x / s) as u8,
            (200 - 120 * y / s) as u8,
            (90 + ((x / 4 + y / 4) % 2) * 80) as u8,
        ])
    })
}

/// [`tiny_character`] with cylindrical uvs and a 32² static texture.
pub fn textured_character(seg: usize, rings: usize, nodes: usize) -> Character {
    let ch = tiny_character(seg, rings, nodes);
    let mesh = with_uvs(ch.mesh.clone());
    Character::new(CharacterParts {
        mesh,
        skeleton: ch.skeleton,
        skin: ch.skin,
        graph: Some(ch.graph),
        texture: Some(texture(32)),
        ..Default::default()
    })
    .expect("textured character")
}

/// An 8-bit texture as the renderer's float image.
pub fn float_texture(tex: &image::RgbImage) -> ddc_render::RgbImage {
    ddc_render::RgbImage {
        width: tex.width(),
        height: tex.height(),
        data: tex
            .pixels()
            .map(|p| p.0.map(|c| c as f32 / 255.0))
            .collect(),
    }
}
