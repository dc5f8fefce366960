//! A filmable character: template mesh with uvs and texture, skeleton, skin, segmentation,
//! collision capsules and pose-dependent correctives. [`procedural_character`] builds the
//! studio's own; [`Character::from_parts`] wraps any rigged character.

use crate::body::{build_template, labels};
use crate::cloth::{Capsule, Cloth, ClothParams, PosedCapsule};
use crate::preset::Preset;
use crate::rig::{build_rig, global_transforms, landmarks, skinning_transforms};
use crate::texture::{bake, template_uvs, Palette};
use crate::weights::skin_template;
use crate::{Result, StudioError};
use ddc_core::{Mesh, Skeleton, Skin};
use glam::{Mat4, Vec3};

/// A pose-space corrective: vertices near `center` (template pose) move along their template
/// normal by `gain · max(dof, 0) · exp(−d²/σ²)` before skinning (bulges at bent joints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corrective {
    /// The DOF whose (positive) value drives the corrective.
    pub dof: usize,
    /// Centre of the affected region, template pose, metres.
    pub center: Vec3,
    /// Falloff radius, metres.
    pub sigma: f32,
    /// Metres per radian.
    pub gain: f32,
}

/// Everything the studio needs to film a character.
#[derive(Debug, Clone)]
pub struct Character {
    /// Template mesh (positions, faces, normals, colours, per-corner uvs).
    pub mesh: Mesh,
    /// Skeleton in the 1-DOF-joint model (metres, radians).
    pub skeleton: Skeleton,
    /// Skin whose `bone_joints` name the joint each bone follows.
    pub skin: Skin,
    /// LIP label per vertex: `[N]` (see [`crate::body::labels`]).
    pub segmentation: Vec<u8>,
    /// Static albedo texture (8-bit, atlas of `mesh.uvs`).
    pub texture: image::RgbImage,
    /// Collision capsules of the cloth simulation.
    pub capsules: Vec<Capsule>,
    /// Pose-space correctives of the ground-truth body.
    pub correctives: Vec<Corrective>,
    /// Rest (template-pose) global joint transforms `[J]`: the bind transforms.
    pub rest: Vec<Mat4>,
    /// DOF values `[D]` of the template pose (a take starts from them).
    pub rest_dofs: Vec<f32>,
    /// Positions `[N]` the cloth's rest lengths come from (the garment's design shape, before
    /// it settled under gravity into the template).
    pub cloth_rest: Vec<Vec3>,
}

impl Character {
    /// Wraps a rigged character: checks the shapes, derives capsules from the skin (one per
    /// bone, radius from the vertices it dominates) and uses no correctives. Vertices whose
    /// label is a garment (12 skirt, 6 dress) are simulated as cloth by the studio; a
    /// segmentation of the wrong length counts as all background (0). `rest_pose: [D]` is the
    /// DOF vector the template is modelled in (zeros when `None`).
    pub fn from_parts(
        mesh: Mesh,
        skeleton: Skeleton,
        skin: Skin,
        segmentation: Vec<u8>,
        texture: image::RgbImage,
        rest_pose: Option<&[f32]>,
    ) -> Result<Character> {
        let n = mesh.positions.len();
        if n == 0 || mesh.faces.is_empty() {
            return Err(StudioError::Invalid("empty mesh".into()));
        }
        if mesh.faces.iter().flatten().any(|&i| i as usize >= n) {
            return Err(StudioError::Invalid("face index out of range".into()));
        }
        if skin.influences.len() != n {
            return Err(StudioError::Invalid(format!(
                "skin has {} vertices, mesh {n}",
                skin.influences.len()
            )));
        }
        if skin.bone_joints.len() != skin.bones.len()
            || skin.bone_joints.iter().any(|&j| j >= skeleton.joints.len())
        {
            return Err(StudioError::Invalid(
                "skin.bone_joints must name a joint per bone".into(),
            ));
        }
        if skin
            .influences
            .iter()
            .flatten()
            .any(|&(b, w)| b as usize >= skin.bones.len() || !w.is_finite())
        {
            return Err(StudioError::Invalid("skin influence out of range".into()));
        }
        if skeleton
            .joints
            .iter()
            .enumerate()
            .any(|(j, jt)| jt.parent.is_some_and(|p| p >= j))
        {
            return Err(StudioError::Invalid(
                "joints must be listed parents first".into(),
            ));
        }
        let segmentation = if segmentation.len() == n {
            segmentation
        } else {
            vec![0; n]
        };
        let zeros = vec![0.0; skeleton.dofs.len()];
        let rest_pose = rest_pose.unwrap_or(&zeros);
        if rest_pose.iter().any(|v| !v.is_finite()) {
            return Err(StudioError::Invalid("rest pose is not finite".into()));
        }
        let rest = global_transforms(&skeleton, rest_pose);
        let capsules = capsules_from_skin(&mesh.positions, &skin, &rest, &segmentation);
        Ok(Character {
            cloth_rest: mesh.positions.clone(),
            mesh,
            skeleton,
            skin,
            segmentation,
            texture,
            capsules,
            correctives: Vec::new(),
            rest,
            rest_dofs: rest_pose.to_vec(),
        })
    }

    /// Garment mask `[N]`.
    pub fn garment(&self) -> Vec<bool> {
        self.segmentation
            .iter()
            .map(|&l| labels::is_garment(l))
            .collect()
    }

    /// Skinning transforms `[B]` at DOF values `[D]`.
    pub fn bone_transforms(&self, dofs: &[f32]) -> Vec<Mat4> {
        skinning_transforms(&self.skeleton, &self.skin.bone_joints, &self.rest, dofs)
    }

    /// Capsules posed by bone transforms `[B]`.
    pub fn posed_capsules(&self, bones: &[Mat4]) -> Vec<PosedCapsule> {
        self.capsules.iter().map(|c| c.posed(bones)).collect()
    }
}

/// One capsule per bone along its joint-to-child segment, radius 0.8 × the 25th percentile
/// of the distances of the non-garment vertices it dominates (so it stays inside the body).
fn capsules_from_skin(pos: &[Vec3], skin: &Skin, rest: &[Mat4], seg: &[u8]) -> Vec<Capsule> {
    let origin = |j: usize| rest[j].w_axis.truncate();
    let mut caps = Vec::new();
    for (b, &j) in skin.bone_joints.iter().enumerate() {
        let a = origin(j);
        // The segment ends at the mean of the vertices the bone dominates, projected beyond.
        let mine: Vec<Vec3> = pos
            .iter()
            .zip(&skin.influences)
            .zip(seg)
            .filter(|((_, inf), &l)| {
                !labels::is_garment(l) && inf.first().is_some_and(|x| x.0 as usize == b)
            })
            .map(|((p, _), _)| *p)
            .collect();
        if mine.len() < 4 {
            continue;
        }
        let mean = mine.iter().sum::<Vec3>() / mine.len() as f32;
        let end = a + (mean - a) * 2.0;
        let cap = PosedCapsule { a, b: end, r: 0.0 };
        let mut d: Vec<f32> = mine.iter().map(|p| p.distance(cap.closest(*p))).collect();
        d.sort_by(f32::total_cmp);
        let r = 0.8 * d[d.len() / 4];
        if r > 0.005 {
            caps.push(Capsule {
                bone: b,
                a: a.to_array(),
                b: end.to_array(),
                r,
            });
        }
    }
    caps
}

/// The studio's own character for `preset` (colours seeded by `seed`). Its skirt is settled
/// under gravity in the template pose, so the template is the cloth's rest state.
pub fn procedural_character(preset: Preset, seed: u64) -> Character {
    let params = preset.params();
    let t = build_template(&params);
    let rig = build_rig();
    let skin = skin_template(&t, &rig);
    let (uvs, face_uvs) = template_uvs(&t);
    let pal = Palette::new(seed);
    let texture = bake(&t, &pal, params.texture);
    let mut mesh = Mesh {
        positions: t.positions.clone(),
        faces: t.faces.clone(),
        uvs,
        face_uvs,
        ..Mesh::default()
    };
    let bone = |n: &str| rig.bone(n).unwrap_or(0);
    let l = landmarks();
    let mut capsules = vec![
        Capsule {
            bone: bone("Root"),
            a: [-0.06, 0.93, 0.0],
            b: [0.06, 0.93, 0.0],
            r: 0.10,
        },
        Capsule {
            bone: bone("Spine1"),
            a: [0.0, 1.0, 0.0],
            b: [0.0, 1.12, 0.0],
            r: 0.095,
        },
    ];
    for (side, m) in [("Left", 1.0f32), ("Right", -1.0)] {
        let mx = |p: Vec3| [p.x * m, p.y, p.z];
        capsules.push(Capsule {
            bone: bone(&format!("{side}Hip")),
            a: mx(l.hip),
            b: mx(l.knee),
            r: 0.068,
        });
        capsules.push(Capsule {
            bone: bone(&format!("{side}Knee")),
            a: mx(l.knee),
            b: mx(l.ankle),
            r: 0.045,
        });
    }
    let dof = |n: &str| rig.skeleton.dof_index(n).unwrap_or(0);
    let mut correctives = Vec::new();
    for (side, m) in [("Left", 1.0f32), ("Right", -1.0)] {
        let mx = |p: Vec3| Vec3::new(p.x * m, p.y, p.z);
        correctives.push(Corrective {
            dof: dof(&format!("{side}Elbow_flex")),
            center: mx(l.elbow),
            sigma: 0.06,
            gain: 0.008,
        });
        correctives.push(Corrective {
            dof: dof(&format!("{side}Knee_flex")),
            center: mx(l.knee),
            sigma: 0.07,
            gain: 0.01,
        });
        correctives.push(Corrective {
            dof: dof(&format!("{side}Shoulder_abd")),
            center: mx(l.shoulder),
            sigma: 0.07,
            gain: 0.006,
        });
    }
    let rest_dofs = vec![0.0; rig.skeleton.dofs.len()];
    let rest = global_transforms(&rig.skeleton, &rest_dofs);
    let mut ch = Character {
        mesh: mesh.clone(),
        skeleton: rig.skeleton,
        skin,
        segmentation: t.labels,
        texture,
        capsules,
        correctives,
        rest,
        rest_dofs,
        cloth_rest: t.positions.clone(),
    };
    settle(
        &mut ch,
        &ClothParams {
            substeps: params.substeps,
            ..ClothParams::default()
        },
    );
    mesh.positions = ch.mesh.positions.clone();
    mesh.normals = mesh.vertex_normals(&mesh.positions);
    mesh.colors = vertex_colors(&ch);
    ch.mesh = mesh;
    ch
}

/// Lets the garment hang in the template pose for 3 s with strong drag and keeps the result
/// as the template; rest lengths stay those of the design.
fn settle(ch: &mut Character, p: &ClothParams) {
    let garment = ch.garment();
    let mut cloth = Cloth::new(&ch.cloth_rest, &ch.mesh.faces, &garment);
    let bones = ch.bone_transforms(&vec![0.0; ch.skeleton.dofs.len()]);
    let caps = ch.posed_capsules(&bones);
    let params = ClothParams { drag: 6.0, ..*p };
    let body = ch.mesh.positions.clone();
    for _ in 0..75 {
        cloth.step(&params, 1.0 / 25.0, (&body, &body), (&caps, &caps));
    }
    for (s, &i) in cloth.vertex.iter().enumerate() {
        if !cloth.pinned[s] {
            ch.mesh.positions[i as usize] = cloth.x[s];
        }
    }
}

/// Per-vertex colours: the texture sampled at each vertex's first corner uv.
fn vertex_colors(ch: &Character) -> Vec<Vec3> {
    let m = &ch.mesh;
    let mut col = vec![Vec3::splat(0.5); m.positions.len()];
    let (w, h) = ch.texture.dimensions();
    for (f, fu) in m.faces.iter().zip(&m.face_uvs).rev() {
        for k in 0..3 {
            if let Some(uv) = m.uvs.get(fu[k] as usize) {
                let x = ((uv.x * w as f32) as u32).min(w.saturating_sub(1));
                let y = (((1.0 - uv.y) * h as f32) as u32).min(h.saturating_sub(1));
                let p = ch.texture.get_pixel(x, y).0;
                col[f[k] as usize] = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / 255.0;
            }
        }
    }
    col
}
