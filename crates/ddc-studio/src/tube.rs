//! Mesh building blocks: rings, tubes swept along polylines from a boundary loop, pole caps.
//! Faces are emitted counter-clockwise seen from outside, each with per-corner tube
//! parameters `(u around, v along)` that later become texture coordinates.

use glam::{Vec2, Vec3};

/// The body part a face (and, by the first face that created it, a vertex) belongs to. The
/// part picks the texture-atlas cell and the skinning bones a vertex may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Part {
    /// Pelvis, torso, neck and head: one vertical tube.
    Trunk,
    /// Left arm and hand.
    ArmL,
    /// Right arm and hand.
    ArmR,
    /// Left leg and foot.
    LegL,
    /// Right leg and foot.
    LegR,
    /// The garment.
    Skirt,
}

/// One knot of a tube's path: ring centre and the two radii (along the transported frame's
/// first axis, which starts at the caller's hint, and along the second).
#[derive(Debug, Clone, Copy)]
pub struct Knot {
    /// Ring centre, metres.
    pub c: Vec3,
    /// Radius along the frame's first axis.
    pub ra: f32,
    /// Radius along the frame's second axis.
    pub rb: f32,
}

/// Mesh under construction.
#[derive(Debug, Default, Clone)]
pub struct Builder {
    /// Vertex positions `[N]`.
    pub pos: Vec<Vec3>,
    /// Home part of each vertex: `[N]`.
    pub vpart: Vec<Part>,
    /// Home tube parameter `(u, v)` of each vertex: `[N]`.
    pub vparam: Vec<Vec2>,
    /// Triangles `[F]`.
    pub faces: Vec<[u32; 3]>,
    /// Part of each face `[F]`.
    pub fpart: Vec<Part>,
    /// Per-corner `(u, v)` in [0, 1]² of the face's tube: `[F]`.
    pub fparam: Vec<[Vec2; 3]>,
}

impl Builder {
    /// Adds a vertex; returns its index.
    pub fn vertex(&mut self, p: Vec3, part: Part, param: Vec2) -> u32 {
        self.pos.push(p);
        self.vpart.push(part);
        self.vparam.push(param);
        (self.pos.len() - 1) as u32
    }

    /// Adds a face with per-corner tube parameters.
    pub fn face(&mut self, f: [u32; 3], part: Part, uv: [Vec2; 3]) {
        self.faces.push(f);
        self.fpart.push(part);
        self.fparam.push(uv);
    }

    /// Quads between two rings of equal length `n`, both counter-clockwise around the
    /// direction from `a` to `b`.
    pub fn bridge(&mut self, a: &[u32], b: &[u32], part: Part, va: f32, vb: f32) {
        let n = a.len().min(b.len());
        for i in 0..n {
            let k = (i + 1) % n;
            let (u0, u1) = (i as f32 / n as f32, (i + 1) as f32 / n as f32);
            let (pa0, pa1) = (Vec2::new(u0, va), Vec2::new(u1, va));
            let (pb0, pb1) = (Vec2::new(u0, vb), Vec2::new(u1, vb));
            self.face([a[i], a[k], b[k]], part, [pa0, pa1, pb1]);
            self.face([a[i], b[k], b[i]], part, [pa0, pb1, pb0]);
        }
    }

    /// Closes a ring (counter-clockwise around the outward direction) with a pole vertex.
    pub fn cap(&mut self, ring: &[u32], pole: Vec3, part: Part, v_ring: f32) -> u32 {
        let p = self.vertex(pole, part, Vec2::new(0.5, 1.0));
        let n = ring.len();
        for i in 0..n {
            let (u0, u1) = (i as f32 / n as f32, (i + 1) as f32 / n as f32);
            let up = Vec2::new((u0 + u1) * 0.5, 1.0);
            self.face(
                [ring[i], ring[(i + 1) % n], p],
                part,
                [Vec2::new(u0, v_ring), Vec2::new(u1, v_ring), up],
            );
        }
        p
    }

    /// Sweeps a tube from the boundary `loop_` along `path` (ring centres after the loop).
    /// The loop's angular layout blends into a uniform ellipse over `blend` rings (0 keeps the
    /// loop's angles all along, as the skirt does to keep its columns straight). `hint` picks
    /// the first frame axis. Returns every ring, the loop first (reordered counter-clockwise).
    pub fn sweep(
        &mut self,
        loop_: &[u32],
        path: &[Knot],
        hint: Vec3,
        blend: usize,
        part: Part,
    ) -> Vec<Vec<u32>> {
        let n = loop_.len();
        let Some(first) = path.first() else {
            return vec![loop_.to_vec()];
        };
        let c0 = loop_.iter().map(|&i| self.pos[i as usize]).sum::<Vec3>() / n as f32;
        let t0 = (first.c - c0).normalize_or(Vec3::Y);
        let mut ring0 = loop_.to_vec();
        // Newell normal: orient the loop counter-clockwise around the sweep direction.
        let mut nrm = Vec3::ZERO;
        for i in 0..n {
            let (p, q) = (
                self.pos[ring0[i] as usize] - c0,
                self.pos[ring0[(i + 1) % n] as usize] - c0,
            );
            nrm += p.cross(q);
        }
        if nrm.dot(t0) < 0.0 {
            ring0.reverse();
        }
        let mut e1 = (hint - hint.dot(t0) * t0).normalize_or(t0.any_orthonormal_vector());
        let mut e2 = t0.cross(e1);
        // Angles as ellipse parameters of the first knot's radii, unwrapped to increase.
        let mut phi: Vec<f32> = ring0
            .iter()
            .map(|&i| {
                let d = self.pos[i as usize] - c0;
                (d.dot(e2) / first.rb).atan2(d.dot(e1) / first.ra)
            })
            .collect();
        for i in 1..n {
            let d = (phi[i] - phi[i - 1]).rem_euclid(std::f32::consts::TAU);
            let d = if d > std::f32::consts::PI {
                d - std::f32::consts::TAU
            } else {
                d
            };
            phi[i] = phi[i - 1] + d;
        }
        let step = std::f32::consts::TAU / n as f32;
        let offset = phi
            .iter()
            .enumerate()
            .map(|(i, p)| p - i as f32 * step)
            .sum::<f32>()
            / n as f32;
        let mut rings = vec![ring0];
        let k_total = path.len();
        let mut prev_c = c0;
        for (k, knot) in path.iter().enumerate() {
            let next_c = path.get(k + 1).map_or(knot.c, |n| n.c);
            let t = if k + 1 < k_total {
                (next_c - prev_c).normalize_or(t0)
            } else {
                (knot.c - prev_c).normalize_or(t0)
            };
            // Parallel transport of the frame keeps the tube from twisting.
            e1 = (e1 - e1.dot(t) * t).normalize_or(e1);
            e2 = t.cross(e1);
            let s = if blend == 0 {
                0.0
            } else {
                let x = ((k + 1) as f32 / blend as f32).min(1.0);
                x * x * (3.0 - 2.0 * x)
            };
            let v = (k + 1) as f32 / k_total as f32;
            let ring: Vec<u32> = (0..n)
                .map(|i| {
                    let a = phi[i] * (1.0 - s) + (offset + i as f32 * step) * s;
                    let p = knot.c + knot.ra * a.cos() * e1 + knot.rb * a.sin() * e2;
                    self.vertex(p, part, Vec2::new(i as f32 / n as f32, v))
                })
                .collect();
            let va = k as f32 / k_total as f32;
            let last = rings.last().cloned().unwrap_or_default();
            self.bridge(&last, &ring, part, va, v);
            rings.push(ring);
            prev_c = knot.c;
        }
        rings
    }
}

/// Resamples the polyline `knots` at spacing ≈ `h` (at least `min_n` samples), excluding the
/// first knot and including the last, interpolating radii linearly.
pub fn resample(knots: &[Knot], h: f32, min_n: usize) -> Vec<Knot> {
    if knots.len() < 2 {
        return Vec::new();
    }
    let mut cum = vec![0.0f32];
    for w in knots.windows(2) {
        let l = cum.last().copied().unwrap_or(0.0) + w[0].c.distance(w[1].c);
        cum.push(l);
    }
    let total = cum.last().copied().unwrap_or(0.0);
    let n = ((total / h).round() as usize).max(min_n).max(1);
    (1..=n)
        .map(|k| {
            let s = total * k as f32 / n as f32;
            let seg = cum
                .windows(2)
                .position(|w| s <= w[1] + 1e-6)
                .unwrap_or(knots.len() - 2);
            let len = (cum[seg + 1] - cum[seg]).max(1e-9);
            let t = ((s - cum[seg]) / len).clamp(0.0, 1.0);
            let (a, b) = (knots[seg], knots[seg + 1]);
            Knot {
                c: a.c.lerp(b.c, t),
                ra: a.ra + (b.ra - a.ra) * t,
                rb: a.rb + (b.rb - a.rb) * t,
            }
        })
        .collect()
}
