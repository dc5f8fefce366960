//! Dressing any humanoid rig in a loose garment (`ddc synth --character FILE --garment
//! skirt|dress`), so that the studio's cloth has something to simulate and the networks
//! something to learn: a flared tube hung from the rig's waist (skirt) or chest (dress),
//! fitted to the template's cross-section there, skinned to the pelvis at its top ring and
//! increasingly to the nearer leg below, labelled 12 (skirt) or 6 (dress) — the studio
//! simulates those labels as cloth — with its top ring labelled 9 (a tight waistband that
//! follows the skin and holds the garment up).
//!
//! Lengths come from the rig, so any unit and size works: the leg length L (hip joints to
//! the lowest template vertex) sets the default garment length (skirt 0.55 L, dress 0.8 L
//! below its top ring), the ring spacing (L / 24), the clearance (L / 60) and the flare. The
//! hips and legs are found through [`crate::segment`] (bone names, or the overrides given).
//!
//! The texture keeps every texel of the old one: it is widened by a quarter, the old uvs are
//! scaled into the old texels' share of the new width (`u' = u · W / W'`), and the garment's
//! uvs (a cylinder unwrap) fill the new strip, painted with stripes of the garment's colour. A
//! template without uvs stays without.

use crate::error::{CharacterError, Result};
use crate::kinematics::{global_transforms, joint_positions};
use crate::segment::{BodyPart, Segmentation};
use ddc_core::{Mesh, Skeleton, Skin};
use glam::{Vec2, Vec3};

/// Which garment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GarmentKind {
    /// From the waist, label 12.
    Skirt,
    /// From the chest, label 6.
    Dress,
}

impl GarmentKind {
    /// The garment's LIP label.
    pub fn label(self) -> u8 {
        match self {
            GarmentKind::Skirt => 12,
            GarmentKind::Dress => 6,
        }
    }
}

/// Label of the garment's top ring: pants (a tight garment that follows the skin).
pub const WAISTBAND_LABEL: u8 = 9;

/// Columns around the garment.
const COLUMNS: usize = 40;

/// What was fitted, in the rig's units.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    /// Leg length L.
    pub leg_length: f32,
    /// Height of the top ring.
    pub top: f32,
    /// Length from the top ring to the hem.
    pub length: f32,
    /// Half-widths (x, z) of the top ring.
    pub top_radius: Vec2,
    /// Half-widths of the hem.
    pub hem_radius: Vec2,
    /// Vertices added: `[rings · columns]`.
    pub vertices: usize,
}

/// Adds the garment to `mesh` (rest pose), `skin` and `labels` (the template's segmentation,
/// from [`crate::segment::segment_from_bones`] or the file; `seg` gives the bones' parts) and
/// `texture`; `rest: [D]` is the rest pose. `length` overrides the default length (rig units).
#[allow(clippy::too_many_arguments)]
pub fn dress(
    kind: GarmentKind,
    length: Option<f32>,
    mesh: &mut Mesh,
    skeleton: &Skeleton,
    skin: &mut Skin,
    labels: &mut Vec<u8>,
    seg: &Segmentation,
    texture: &mut image::RgbImage,
    rest: &[f32],
) -> Result<Fitted> {
    let n = mesh.vertex_count();
    crate::error::check_len("segmentation labels", n, labels.len())?;
    crate::error::check_len("skin vertices", n, skin.influences.len())?;
    let joints = joint_positions(&global_transforms(skeleton, rest)?);
    let joint_of = |b: usize| {
        skin.bone_joints
            .get(b)
            .and_then(|&j| joints.get(j))
            .copied()
    };
    let bones_of = |part: BodyPart| -> Vec<usize> {
        seg.bones
            .iter()
            .enumerate()
            .filter(|(_, s)| s.part == Some(part))
            .map(|(b, _)| b)
            .collect()
    };
    // The hip bone of a leg: its highest joint.
    let hip = |part: BodyPart| -> Result<(usize, Vec3)> {
        bones_of(part)
            .into_iter()
            .filter_map(|b| joint_of(b).map(|p| (b, p)))
            .max_by(|a, b| a.1.y.total_cmp(&b.1.y))
            .ok_or_else(|| CharacterError::Invalid {
                what: "rig",
                index: 0,
                message: format!(
                    "no bone of the {} (a garment hangs from the hips over the legs): name the legs' bones in [segmentation.bones]",
                    part.name().replace('_', " ")
                ),
            })
    };
    let (left, lp) = hip(BodyPart::LeftLeg)?;
    let (right, rp) = hip(BodyPart::RightLeg)?;
    let hips = 0.5 * (lp + rp);
    let floor = mesh
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f32::INFINITY, f32::min);
    let leg = hips.y - floor;
    if !(leg.is_finite() && leg > 0.0) {
        return Err(CharacterError::Invalid {
            what: "rig",
            index: 0,
            message: format!(
                "the hip joints (y {}) are not above the template's lowest vertex (y {floor})",
                hips.y
            ),
        });
    }
    // The pelvis: the torso bone whose joint is nearest the hips.
    let pelvis = bones_of(BodyPart::Torso)
        .into_iter()
        .filter_map(|b| joint_of(b).map(|p| (b, (p - hips).length())))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(left, |(b, _)| b);
    let shoulders = bones_of(BodyPart::LeftArm)
        .into_iter()
        .chain(bones_of(BodyPart::RightArm))
        .filter_map(joint_of)
        .map(|p| p.y)
        .fold(f32::NEG_INFINITY, f32::max);
    let top = match kind {
        GarmentKind::Skirt => hips.y + 0.12 * leg,
        GarmentKind::Dress if shoulders.is_finite() => hips.y + 0.55 * (shoulders - hips.y),
        GarmentKind::Dress => hips.y + 0.35 * leg,
    };
    let length = length.unwrap_or(match kind {
        GarmentKind::Skirt => 0.55 * leg,
        GarmentKind::Dress => 0.8 * leg,
    });
    if !(length.is_finite() && length > 0.0 && length < 4.0 * leg) {
        return Err(CharacterError::Invalid {
            what: "garment length",
            index: 0,
            message: format!("{length} (the leg is {leg} long)"),
        });
    }
    let clearance = leg / 60.0;
    // The body's half-widths about the hips' vertical axis, over the vertices in a band
    // around height y (arms excluded).
    let arms = [BodyPart::LeftArm.label(), BodyPart::RightArm.label()];
    let half_widths = |y: f32, band: f32| -> Vec2 {
        mesh.positions
            .iter()
            .zip(labels.iter())
            .filter(|(p, l)| (p.y - y).abs() <= band && !arms.contains(l))
            .fold(Vec2::ZERO, |m, (p, _)| {
                m.max(Vec2::new((p.x - hips.x).abs(), (p.z - hips.z).abs()))
            })
    };
    let top_radius = half_widths(top, leg / 8.0).max(Vec2::splat(leg / 10.0)) + clearance;
    let hem_y = top - length;
    let flare = length * 0.45;
    let hem_radius =
        (half_widths(hem_y.max(floor), leg / 8.0) + clearance).max(top_radius + Vec2::splat(flare));
    let rings = ((length / (leg / 24.0)).ceil() as usize).max(2) + 1;

    // Vertices, uvs, skin and labels.
    let first = n as u32;
    let old_uvs = mesh.uvs.len() as u32;
    let had_uvs = mesh.has_uvs() && mesh.face_uvs.len() == mesh.faces.len();
    let (old_w, new_w) = widened(texture.width());
    let keep = old_w as f32 / new_w as f32;
    for u in &mut mesh.uvs {
        u.x *= keep;
    }
    let mut uvs = Vec::with_capacity(rings * (COLUMNS + 1));
    for r in 0..rings {
        let t = r as f32 / (rings - 1) as f32;
        let y = top - t * length;
        let radius = top_radius.lerp(hem_radius, t);
        for c in 0..COLUMNS {
            let a = std::f32::consts::TAU * c as f32 / COLUMNS as f32;
            let (s, co) = a.sin_cos();
            mesh.positions
                .push(Vec3::new(hips.x + radius.x * s, y, hips.z + radius.y * co));
            // Left of the character is +x: columns with s > 0 lean on the left leg.
            let leg_bone = if s >= 0.0 { left } else { right };
            let w = if r == 0 { 0.0 } else { 0.6 * t * s.abs() };
            let mut inf = vec![(pelvis as u16, 1.0 - w)];
            if w > 0.0 {
                inf.push((leg_bone as u16, w));
            }
            skin.influences.push(inf);
            labels.push(if r == 0 {
                WAISTBAND_LABEL
            } else {
                kind.label()
            });
        }
        for c in 0..=COLUMNS {
            let margin = 0.5 / new_w as f32;
            let u = keep + margin + (1.0 - keep - 2.0 * margin) * c as f32 / COLUMNS as f32;
            uvs.push(Vec2::new(u, 0.99 - 0.98 * t));
        }
    }
    if !mesh.normals.is_empty() {
        mesh.normals = Vec::new();
    }
    if !mesh.colors.is_empty() {
        mesh.colors.resize(mesh.positions.len(), Vec3::splat(0.5));
    }
    if had_uvs {
        mesh.uvs.extend(uvs);
    }
    let vid = |r: usize, c: usize| first + (r * COLUMNS + c % COLUMNS) as u32;
    let uid = |r: usize, c: usize| old_uvs + (r * (COLUMNS + 1) + c) as u32;
    for r in 0..rings - 1 {
        for c in 0..COLUMNS {
            // Counter-clockwise seen from outside (the columns turn from +z towards +x).
            let (a, b, cc, d) = (vid(r, c), vid(r + 1, c), vid(r + 1, c + 1), vid(r, c + 1));
            let (ua, ub, uc, ud) = (uid(r, c), uid(r + 1, c), uid(r + 1, c + 1), uid(r, c + 1));
            mesh.faces.push([a, b, cc]);
            mesh.faces.push([a, cc, d]);
            if had_uvs {
                mesh.face_uvs.push([ua, ub, uc]);
                mesh.face_uvs.push([ua, uc, ud]);
            }
        }
    }
    widen_texture(texture, kind);
    Ok(Fitted {
        leg_length: leg,
        top,
        length,
        top_radius,
        hem_radius,
        vertices: rings * COLUMNS,
    })
}

/// Widens `texture` by a quarter (old texels kept at the left) and paints the new strip with
/// the garment: stripes of two shades, 8 across the strip.
/// `(width, widened width)`: a quarter more texels.
fn widened(w: u32) -> (u32, u32) {
    (w, w + w.div_ceil(4).max(1))
}

fn widen_texture(texture: &mut image::RgbImage, kind: GarmentKind) {
    let (w, h) = texture.dimensions();
    let nw = widened(w).1;
    let (a, b) = match kind {
        GarmentKind::Skirt => ([170u8, 40, 50], [120u8, 25, 40]),
        GarmentKind::Dress => ([40u8, 110, 150], [25u8, 70, 110]),
    };
    let mut out = image::RgbImage::from_pixel(nw, h, image::Rgb(a));
    for (x, y, p) in texture.enumerate_pixels() {
        out.put_pixel(x, y, *p);
    }
    let strip = nw - w;
    for y in 0..h {
        for x in w..nw {
            let stripe = ((x - w) * 16 / strip.max(1)) % 2 == 1;
            out.put_pixel(x, y, image::Rgb(if stripe { b } else { a }));
        }
    }
    *texture = out;
}
