//! The procedural template: one connected triangle mesh of a humanoid body (trunk tube with
//! arm holes and a crotch split, swept arms and legs with hands and feet) and a flared skirt
//! hanging from the waist ring, which the body and the skirt share.

use crate::preset::PresetParams;
use crate::rig::{landmarks, left_arm_dir};
use crate::tube::{resample, Builder, Knot, Part};
use glam::{Vec2, Vec3};

/// Height of the waist ring the skirt hangs from, metres.
pub const WAIST_Y: f32 = 1.02;
/// Height of the skirt's hem in the design pose, metres.
pub const HEM_Y: f32 = 0.50;
/// Bottom (crotch) ring and top of the head, metres.
const TRUNK_Y0: f32 = 0.86;
const TRUNK_TOP: f32 = 1.765;
const NECK_Y: f32 = 1.46;

/// Human-parsing (LIP) segmentation ids written to `segmentation.txt`, one per vertex.
pub mod labels {
    /// Hair.
    pub const HAIR: u8 = 2;
    /// Shirt (torso and sleeves).
    pub const UPPER_CLOTHES: u8 = 5;
    /// Trousers.
    pub const PANTS: u8 = 9;
    /// Skirt, the simulated garment.
    pub const SKIRT: u8 = 12;
    /// Face and neck skin.
    pub const FACE: u8 = 13;
    /// Left arm skin.
    pub const LEFT_ARM: u8 = 14;
    /// Right arm skin.
    pub const RIGHT_ARM: u8 = 15;
    /// Left leg skin.
    pub const LEFT_LEG: u8 = 16;
    /// Right leg skin.
    pub const RIGHT_LEG: u8 = 17;
    /// Left shoe.
    pub const LEFT_SHOE: u8 = 18;
    /// Right shoe.
    pub const RIGHT_SHOE: u8 = 19;
    /// Labels of loose garments the studio simulates as cloth (skirt, dress).
    pub fn is_garment(l: u8) -> bool {
        l == SKIRT || l == 6
    }
}

/// The template before texturing and skinning.
#[derive(Debug, Clone)]
pub struct Template {
    /// Positions `[N]`, metres.
    pub positions: Vec<Vec3>,
    /// Triangles `[F]`, counter-clockwise from outside.
    pub faces: Vec<[u32; 3]>,
    /// Per-face atlas part: `[F]`.
    pub face_part: Vec<Part>,
    /// Per-corner tube parameters `(u, v)` of each face in its part: `[F]`.
    pub face_param: Vec<[Vec2; 3]>,
    /// Home part of each vertex: `[N]`.
    pub vertex_part: Vec<Part>,
    /// LIP label per vertex: `[N]`.
    pub labels: Vec<u8>,
    /// Tube parameter `v` where shoes begin on the legs.
    pub shoe_v: f32,
    /// Tube parameter `v` where sleeves end on the arms.
    pub sleeve_v: f32,
}

/// `(rx, rz, z offset)` of the trunk at height `y` (piecewise linear).
pub fn trunk_profile(y: f32) -> (f32, f32, f32) {
    const K: [(f32, f32, f32, f32); 13] = [
        (0.86, 0.155, 0.105, 0.0),
        (0.95, 0.165, 0.115, 0.0),
        (1.05, 0.140, 0.100, 0.0),
        (1.15, 0.145, 0.105, 0.0),
        (1.28, 0.160, 0.110, 0.0),
        (1.38, 0.170, 0.105, 0.0),
        (1.46, 0.120, 0.085, 0.0),
        (1.50, 0.055, 0.055, 0.0),
        (1.56, 0.060, 0.065, 0.01),
        (1.62, 0.085, 0.095, 0.015),
        (1.69, 0.088, 0.100, 0.01),
        (1.74, 0.060, 0.070, 0.0),
        (1.765, 0.02, 0.02, 0.0),
    ];
    let i = K
        .iter()
        .position(|k| k.0 >= y)
        .unwrap_or(K.len() - 1)
        .max(1);
    let (a, b) = (K[i - 1], K[i]);
    let t = ((y - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
    (
        a.1 + (b.1 - a.1) * t,
        a.2 + (b.2 - a.2) * t,
        a.3 + (b.3 - a.3) * t,
    )
}

fn heights(a: f32, b: f32, h: f32, min_n: usize) -> Vec<f32> {
    let n = (((b - a) / h).round() as usize).max(min_n);
    (1..=n).map(|k| a + (b - a) * k as f32 / n as f32).collect()
}

/// Builds the template for a preset's ring size and spacing.
pub fn build_template(p: &PresetParams) -> Template {
    let m = (p.ring / 4).max(2) * 4;
    let h = p.spacing;
    let mut b = Builder::default();
    // Trunk rings: counter-clockwise around +y, φ = 0 at the front (+z), φ = π/2 at +x.
    let mut ys = vec![TRUNK_Y0];
    ys.extend(heights(TRUNK_Y0, WAIST_Y, h, 1));
    ys.extend(heights(WAIST_Y, NECK_Y, h, 4));
    ys.extend(heights(NECK_Y, 1.56, h, 1));
    ys.extend(heights(1.56, 1.745, h, 2));
    let waist_ring = ys
        .iter()
        .position(|&y| (y - WAIST_Y).abs() < 1e-5)
        .unwrap_or(1);
    let span = TRUNK_TOP - TRUNK_Y0;
    let rings: Vec<Vec<u32>> = ys
        .iter()
        .map(|&y| {
            let (rx, rz, dz) = trunk_profile(y);
            (0..m)
                .map(|j| {
                    let f = std::f32::consts::TAU * j as f32 / m as f32;
                    let pos = Vec3::new(rx * f.sin(), y, rz * f.cos() + dz);
                    let param = Vec2::new(j as f32 / m as f32, (y - TRUNK_Y0) / span);
                    b.vertex(pos, Part::Trunk, param)
                })
                .collect()
        })
        .collect();
    // Arm holes: the quads between the rings nearest 1.30 m and 1.44 m, around φ = ±90°.
    let nearest = |t: f32| {
        (0..ys.len())
            .min_by(|&i, &j| (ys[i] - t).abs().total_cmp(&(ys[j] - t).abs()))
            .unwrap_or(0)
    };
    let (r0, mut r1) = (nearest(1.30), nearest(1.44));
    if r1 <= r0 {
        r1 = r0 + 1;
    }
    let hb = (m / 16).max(1);
    let left_cols = (m / 4 - hb, m / 4 + hb);
    let right_cols = (3 * m / 4 - hb, 3 * m / 4 + hb);
    let in_hole = |r: usize, j: usize| {
        (r0..r1).contains(&r)
            && ((left_cols.0..left_cols.1).contains(&j)
                || (right_cols.0..right_cols.1).contains(&j))
    };
    for r in 0..ys.len() - 1 {
        let (va, vb) = ((ys[r] - TRUNK_Y0) / span, (ys[r + 1] - TRUNK_Y0) / span);
        for j in 0..m {
            if in_hole(r, j) {
                continue;
            }
            let k = (j + 1) % m;
            let (u0, u1) = (j as f32 / m as f32, (j + 1) as f32 / m as f32);
            let (a, c) = (
                [rings[r][j], rings[r][k]],
                [rings[r + 1][j], rings[r + 1][k]],
            );
            let uv = |u, v| Vec2::new(u, v);
            b.face(
                [a[0], a[1], c[1]],
                Part::Trunk,
                [uv(u0, va), uv(u1, va), uv(u1, vb)],
            );
            b.face(
                [a[0], c[1], c[0]],
                Part::Trunk,
                [uv(u0, va), uv(u1, vb), uv(u0, vb)],
            );
        }
    }
    let top = rings.last().cloned().unwrap_or_default();
    b.cap(
        &top,
        Vec3::new(0.0, TRUNK_TOP, 0.0),
        Part::Trunk,
        1.0 - 0.02 / span,
    );

    // Crotch: a bridge of c vertices from the front centre to the back centre splits the
    // bottom ring into two leg loops.
    let c = (m / 6).saturating_sub(1).max(1);
    let (_, rz0, _) = trunk_profile(TRUNK_Y0);
    let bridge: Vec<u32> = (1..=c)
        .map(|k| {
            let z = rz0 * (1.0 - 2.0 * k as f32 / (c + 1) as f32);
            b.vertex(
                Vec3::new(0.0, TRUNK_Y0 - 0.015, z),
                Part::Trunk,
                Vec2::new(0.0, 0.0),
            )
        })
        .collect();
    let bottom = &rings[0];
    let mut left_loop: Vec<u32> = bottom[..=m / 2].to_vec();
    left_loop.extend(bridge.iter().rev());
    let mut right_loop: Vec<u32> = bottom[m / 2..].to_vec();
    right_loop.push(bottom[0]);
    right_loop.extend(bridge.iter());

    let l = landmarks();
    let mut shoe_v = 1.0;
    for (side, lp) in [(1.0f32, left_loop), (-1.0, right_loop)] {
        let x = l.hip.x * side;
        let leg = [
            (0.82, 0.078),
            (0.65, 0.066),
            (0.50, 0.050),
            (0.40, 0.055),
            (0.25, 0.043),
            (0.13, 0.034),
        ];
        let mut knots = vec![Knot {
            c: Vec3::new(x * 0.8, TRUNK_Y0, 0.0),
            ra: 0.08,
            rb: 0.08,
        }];
        knots.extend(leg.iter().map(|&(y, r)| Knot {
            c: Vec3::new(x, y, 0.0),
            ra: r,
            rb: r,
        }));
        let mut path = resample(&knots, h, 5);
        let foot = [
            (Vec3::new(x, 0.07, 0.01), 0.045, 0.040),
            (Vec3::new(x, 0.040, 0.07), 0.038, 0.046),
            (Vec3::new(x, 0.034, 0.14), 0.033, 0.044),
            (Vec3::new(x, 0.030, 0.185), 0.024, 0.036),
        ];
        let mut fk = vec![*path.last().unwrap_or(&knots[0])];
        fk.extend(foot.iter().map(|&(c, ra, rb)| Knot { c, ra, rb }));
        let foot_path = resample(&fk, h, 2);
        shoe_v = path.len() as f32 / (path.len() + foot_path.len()) as f32;
        path.extend(foot_path);
        let part = if side > 0.0 { Part::LegL } else { Part::LegR };
        let rings = b.sweep(&lp, &path, Vec3::Z, 2, part);
        if let Some(last) = rings.last() {
            b.cap(last, Vec3::new(x, 0.028, 0.205), part, 1.0);
        }
    }

    // Arms: swept from the hole boundary along the arm direction.
    let hole_loop = |cols: (usize, usize)| {
        // Bottom edge, right edge, top edge (reversed), left edge (reversed).
        let mut lp: Vec<u32> = rings[r0][cols.0..cols.1].to_vec();
        lp.extend(rings[r0..r1].iter().map(|ring| ring[cols.1]));
        lp.extend(rings[r1][cols.0 + 1..=cols.1].iter().rev());
        lp.extend(rings[r0 + 1..=r1].iter().rev().map(|ring| ring[cols.0]));
        lp
    };
    let mut sleeve_v = 0.3;
    for (side, cols) in [(1.0f32, left_cols), (-1.0, right_cols)] {
        let mx = |v: Vec3| Vec3::new(v.x * side, v.y, v.z);
        let a = mx(left_arm_dir());
        let s = mx(l.shoulder);
        let arm = [
            (0.03, 0.052, 0.052),
            (0.15, 0.047, 0.047),
            (0.28, 0.038, 0.038),
            (0.40, 0.039, 0.036),
            (0.53, 0.030, 0.024),
            (0.60, 0.042, 0.016),
            (0.67, 0.036, 0.014),
        ];
        let lp = hole_loop(cols);
        let c0 = lp.iter().map(|&i| b.pos[i as usize]).sum::<Vec3>() / lp.len() as f32;
        let mut knots = vec![Knot {
            c: c0,
            ra: 0.05,
            rb: 0.05,
        }];
        knots.extend(arm.iter().map(|&(t, ra, rb)| Knot {
            c: s + a * t,
            ra,
            rb,
        }));
        let path = resample(&knots, h, 5);
        sleeve_v = path
            .iter()
            .position(|k| (k.c - s).dot(a) > 0.14)
            .map_or(0.3, |i| i as f32 / path.len() as f32);
        let part = if side > 0.0 { Part::ArmL } else { Part::ArmR };
        let rings = b.sweep(&lp, &path, Vec3::Z, 2, part);
        if let Some(last) = rings.last() {
            b.cap(last, s + a * 0.705, part, 1.0);
        }
    }

    // Skirt: flares from the waist ring to the hem; columns stay aligned with the waist.
    let (rxw, rzw, _) = trunk_profile(WAIST_Y);
    let rows = (((WAIST_Y - HEM_Y) / h).round() as usize).max(4);
    let path: Vec<Knot> = (1..=rows)
        .map(|k| {
            let s = k as f32 / rows as f32;
            let f = s.sqrt();
            Knot {
                c: Vec3::new(0.0, WAIST_Y - (WAIST_Y - HEM_Y) * s, 0.0),
                ra: rzw + (0.29 - rzw) * f,
                rb: rxw + (0.32 - rxw) * f,
            }
        })
        .collect();
    let skirt = b.sweep(&rings[waist_ring], &path, Vec3::Z, 0, Part::Skirt);
    // Godets: radial flutes growing towards the hem give the skirt spare fabric, so it can
    // fold while hanging and flare when the body turns.
    let pleats = (m / 4).max(3) as f32;
    for ring in skirt.iter().skip(1) {
        for &i in ring {
            let i = i as usize;
            let (p, s) = (b.pos[i], b.vparam[i].y);
            let phi = p.x.atan2(p.z);
            let k = 1.0 + 0.12 * s * (pleats * phi).cos();
            b.pos[i] = Vec3::new(p.x * k, p.y, p.z * k);
        }
    }

    compact(b, shoe_v, sleeve_v)
}

/// Drops vertices no face uses (the arm holes' interiors) and assigns labels.
fn compact(b: Builder, shoe_v: f32, sleeve_v: f32) -> Template {
    let mut used = vec![false; b.pos.len()];
    for f in &b.faces {
        for &i in f {
            used[i as usize] = true;
        }
    }
    let mut remap = vec![u32::MAX; b.pos.len()];
    let mut next = 0u32;
    for (i, &u) in used.iter().enumerate() {
        if u {
            remap[i] = next;
            next += 1;
        }
    }
    let keep = |i: usize| used[i];
    let positions: Vec<Vec3> = (0..b.pos.len())
        .filter(|&i| keep(i))
        .map(|i| b.pos[i])
        .collect();
    let vertex_part: Vec<Part> = (0..b.pos.len())
        .filter(|&i| keep(i))
        .map(|i| b.vpart[i])
        .collect();
    let vparam: Vec<Vec2> = (0..b.pos.len())
        .filter(|&i| keep(i))
        .map(|i| b.vparam[i])
        .collect();
    let faces = b
        .faces
        .iter()
        .map(|f| f.map(|i| remap[i as usize]))
        .collect();
    let labels = positions
        .iter()
        .zip(&vertex_part)
        .zip(&vparam)
        .map(|((p, part), q)| label_of(*part, *p, *q, shoe_v, sleeve_v))
        .collect();
    Template {
        positions,
        faces,
        face_part: b.fpart,
        face_param: b.fparam,
        vertex_part,
        labels,
        shoe_v,
        sleeve_v,
    }
}

/// The LIP label of a point of `part` at template position `p` with tube parameter `q`.
pub fn label_of(part: Part, p: Vec3, q: Vec2, shoe_v: f32, sleeve_v: f32) -> u8 {
    use labels::*;
    match part {
        Part::Trunk => {
            if p.y < WAIST_Y - 1e-4 {
                PANTS
            } else if p.y <= NECK_Y + 1e-4 {
                UPPER_CLOTHES
            } else if p.y > 1.67 || (p.y > 1.55 && p.z < -0.02) {
                HAIR
            } else {
                FACE
            }
        }
        Part::ArmL | Part::ArmR if q.y < sleeve_v => UPPER_CLOTHES,
        Part::ArmL => LEFT_ARM,
        Part::ArmR => RIGHT_ARM,
        Part::LegL if q.y >= shoe_v => LEFT_SHOE,
        Part::LegR if q.y >= shoe_v => RIGHT_SHOE,
        Part::LegL => LEFT_LEG,
        Part::LegR => RIGHT_LEG,
        Part::Skirt => SKIRT,
    }
}
