//! The texture atlas and the procedural static texture.
//!
//! Each part owns one rectangle of the atlas; inside it `u` runs around the tube and `v`
//! along it. Colours depend on the region (shirt stripes, plaid skirt, skin, hair, shoes) so
//! that chroma carries information for the pipeline's chroma loss. Values are stored as is
//! (no gamma): images are albedo × shading in the same encoding.

use crate::body::{label_of, labels, Template};
use crate::tube::Part;
use ddc_core::rng::SplitMix64;
use glam::{Vec2, Vec3};

/// Atlas rectangle `(u0, v0, u1, v1)` of a part (uv origin bottom-left).
pub fn cell(part: Part) -> [f32; 4] {
    match part {
        Part::Trunk => [0.01, 0.01, 0.39, 0.99],
        Part::ArmL => [0.41, 0.01, 0.54, 0.49],
        Part::ArmR => [0.56, 0.01, 0.69, 0.49],
        Part::Skirt => [0.41, 0.51, 0.69, 0.99],
        Part::LegL => [0.71, 0.01, 0.84, 0.99],
        Part::LegR => [0.86, 0.01, 0.99, 0.99],
    }
}

const PARTS: [Part; 6] = [
    Part::Trunk,
    Part::ArmL,
    Part::ArmR,
    Part::Skirt,
    Part::LegL,
    Part::LegR,
];

/// Atlas uv of tube parameter `q` on `part`.
pub fn atlas_uv(part: Part, q: Vec2) -> Vec2 {
    let c = cell(part);
    Vec2::new(c[0] + (c[2] - c[0]) * q.x, c[1] + (c[3] - c[1]) * q.y)
}

/// Per-corner uvs of the template: `(uvs [U], face_uvs [F])`, shared corners deduplicated
/// in face order (deterministic).
pub fn template_uvs(t: &Template) -> (Vec<Vec2>, Vec<[u32; 3]>) {
    let mut uvs = Vec::new();
    let mut index = std::collections::HashMap::new();
    let face_uvs = t
        .face_param
        .iter()
        .zip(&t.face_part)
        .map(|(qs, &part)| {
            qs.map(|q| {
                let uv = atlas_uv(part, q);
                *index
                    .entry((uv.x.to_bits(), uv.y.to_bits()))
                    .or_insert_with(|| {
                        uvs.push(uv);
                        (uvs.len() - 1) as u32
                    })
            })
        })
        .collect();
    (uvs, face_uvs)
}

/// Seeded colour palette of the outfit.
#[derive(Debug, Clone, Copy)]
pub struct Palette {
    /// Skin.
    pub skin: Vec3,
    /// Hair.
    pub hair: Vec3,
    /// First colour of the shirt's stripes.
    pub shirt_a: Vec3,
    /// Second colour of the shirt's stripes.
    pub shirt_b: Vec3,
    /// First colour of the skirt's plaid.
    pub skirt_a: Vec3,
    /// Second colour of the skirt's plaid, and the shirt's chest band.
    pub skirt_b: Vec3,
    /// Thin lines of the skirt's plaid.
    pub skirt_line: Vec3,
    /// Trousers.
    pub pants: Vec3,
    /// Shoes.
    pub shoe: Vec3,
}

impl Palette {
    /// Palette jittered by `seed`.
    pub fn new(seed: u64) -> Palette {
        let mut r = SplitMix64::for_stream(seed, 11);
        let mut j = |c: [f32; 3], s: f32| {
            Vec3::new(
                (c[0] + r.range_f32(-s, s)).clamp(0.02, 0.98),
                (c[1] + r.range_f32(-s, s)).clamp(0.02, 0.98),
                (c[2] + r.range_f32(-s, s)).clamp(0.02, 0.98),
            )
        };
        Palette {
            skin: j([0.80, 0.60, 0.48], 0.05),
            hair: j([0.22, 0.13, 0.07], 0.04),
            shirt_a: j([0.15, 0.35, 0.75], 0.08),
            shirt_b: j([0.92, 0.92, 0.88], 0.04),
            skirt_a: j([0.78, 0.15, 0.15], 0.08),
            skirt_b: j([0.95, 0.78, 0.20], 0.08),
            skirt_line: j([0.10, 0.45, 0.20], 0.06),
            pants: j([0.20, 0.20, 0.24], 0.03),
            shoe: j([0.08, 0.08, 0.09], 0.02),
        }
    }
}

/// Albedo at tube parameter `q` of `part`.
pub fn albedo(t: &Template, pal: &Palette, part: Part, q: Vec2) -> Vec3 {
    use std::f32::consts::TAU;
    let (u, v) = (q.x, q.y);
    // The trunk parameter maps back to a 3D point for the label rules.
    let p = match part {
        Part::Trunk => {
            let y = 0.86 + v * (1.765 - 0.86);
            Vec3::new((u * TAU).sin() * 0.1, y, (u * TAU).cos() * 0.1)
        }
        _ => Vec3::ZERO,
    };
    let label = label_of(part, p, q, t.shoe_v, t.sleeve_v);
    let stripe = |x: f32| (x.rem_euclid(1.0) < 0.5) as u8 as f32;
    match label {
        labels::UPPER_CLOTHES => {
            // Horizontal stripes, with a wide band across the chest for a distinct feature.
            let s = stripe(v * if part == Part::Trunk { 14.0 } else { 5.0 });
            let band = part == Part::Trunk && (0.42..0.47).contains(&v);
            if band {
                pal.skirt_b
            } else {
                pal.shirt_a.lerp(pal.shirt_b, s)
            }
        }
        labels::SKIRT => {
            // Plaid: two crossing stripe sets and thin lines.
            let a = stripe(u * 8.0);
            let b = stripe(v * 5.0);
            let line = ((u * 16.0).rem_euclid(1.0) < 0.12) || ((v * 10.0).rem_euclid(1.0) < 0.12);
            let base = pal.skirt_a.lerp(pal.skirt_b, 0.5 * (a + b) * 0.8);
            if line {
                pal.skirt_line
            } else {
                base
            }
        }
        labels::PANTS => pal.pants,
        labels::HAIR => pal.hair,
        labels::LEFT_SHOE | labels::RIGHT_SHOE => {
            if (u * 4.0).rem_euclid(1.0) < 0.1 {
                Vec3::splat(0.85)
            } else {
                pal.shoe
            }
        }
        labels::FACE => {
            // Eyes and mouth on the front (u near 0 or 1 is the front of the trunk).
            let du = (u + 0.5).rem_euclid(1.0) - 0.5;
            let eye = (1.635..1.655).contains(&p.y) && (0.03..0.07).contains(&du.abs());
            let mouth = (1.585..1.597).contains(&p.y) && du.abs() < 0.05;
            if eye {
                Vec3::new(0.1, 0.1, 0.15)
            } else if mouth {
                Vec3::new(0.6, 0.2, 0.25)
            } else {
                pal.skin
            }
        }
        _ => pal.skin * (0.95 + 0.05 * stripe(v * 3.0)),
    }
}

/// Bakes the atlas texture `[size × size]`, row 0 at the top (v = 1). Texels outside every
/// cell take the nearest cell's colour, so bilinear lookups near seams do not bleed.
pub fn bake(t: &Template, pal: &Palette, size: u32) -> image::RgbImage {
    let size = size.max(1);
    image::RgbImage::from_fn(size, size, |x, y| {
        let uv = Vec2::new(
            (x as f32 + 0.5) / size as f32,
            1.0 - (y as f32 + 0.5) / size as f32,
        );
        let (part, q) = nearest_cell(uv);
        let c = albedo(t, pal, part, q);
        image::Rgb([to8(c.x), to8(c.y), to8(c.z)])
    })
}

fn to8(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// The part whose cell is nearest to `uv`, and the clamped tube parameter there.
fn nearest_cell(uv: Vec2) -> (Part, Vec2) {
    let mut best = (Part::Trunk, Vec2::ZERO, f32::INFINITY);
    for part in PARTS {
        let c = cell(part);
        let q = Vec2::new(
            ((uv.x - c[0]) / (c[2] - c[0])).clamp(0.0, 1.0),
            ((uv.y - c[1]) / (c[3] - c[1])).clamp(0.0, 1.0),
        );
        let d = atlas_uv(part, q).distance_squared(uv);
        if d < best.2 {
            best = (part, q, d);
        }
    }
    (best.0, best.1)
}
