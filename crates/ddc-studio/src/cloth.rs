//! XPBD cloth (Macklin et al. 2016, small-steps variant): distance constraints on every garment
//! edge (stretch), between the far corners of every pair of adjacent garment triangles
//! (bending), gravity, linear drag, collision against capsules attached to bones, and pinned
//! vertices that follow the skinned body. Sequential and single-threaded, so the result is
//! bit-for-bit deterministic.

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

/// Cloth simulation parameters (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClothParams {
    /// Gravity along −y, m/s².
    pub gravity: f32,
    /// Linear drag rate, 1/s: velocities decay as exp(−drag·t).
    pub drag: f32,
    /// XPBD compliance of stretch constraints, m/N (0 = inextensible).
    pub stretch_compliance: f32,
    /// XPBD compliance of bending constraints, m/N.
    pub bend_compliance: f32,
    /// Substeps per 25 fps frame.
    pub substeps: usize,
    /// Constraint sweeps per substep.
    pub iterations: usize,
    /// Extra clearance kept from every capsule, metres.
    pub collision_margin: f32,
    /// Fraction of tangential motion removed at contact (0 frictionless … 1 sticking).
    pub friction: f32,
}

impl Default for ClothParams {
    fn default() -> Self {
        ClothParams {
            gravity: 9.81,
            drag: 0.6,
            stretch_compliance: 1e-8,
            bend_compliance: 2e-5,
            substeps: 10,
            iterations: 4,
            collision_margin: 0.01,
            friction: 0.05,
        }
    }
}

/// A collision capsule attached to a skinning bone: segment `a`–`b` (template pose, metres)
/// and radius `r`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Capsule {
    /// Skin bone the capsule follows.
    pub bone: usize,
    /// Segment start, template pose, metres.
    pub a: [f32; 3],
    /// Segment end, template pose, metres.
    pub b: [f32; 3],
    /// Radius, metres.
    pub r: f32,
}

/// A capsule placed by a bone transform.
#[derive(Debug, Clone, Copy)]
pub struct PosedCapsule {
    /// Segment start, metres.
    pub a: Vec3,
    /// Segment end, metres.
    pub b: Vec3,
    /// Radius, metres.
    pub r: f32,
}

impl Capsule {
    /// The capsule under the skinning transforms `bones: [B]`.
    pub fn posed(&self, bones: &[Mat4]) -> PosedCapsule {
        let m = bones.get(self.bone).copied().unwrap_or(Mat4::IDENTITY);
        PosedCapsule {
            a: m.transform_point3(Vec3::from(self.a)),
            b: m.transform_point3(Vec3::from(self.b)),
            r: self.r,
        }
    }
}

impl PosedCapsule {
    /// Closest point of the segment to `p`.
    pub fn closest(&self, p: Vec3) -> Vec3 {
        let ab = self.b - self.a;
        let t = ((p - self.a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
        self.a + ab * t
    }

    /// How deep `p` is inside the capsule, metres (≤ 0 outside).
    pub fn penetration(&self, p: Vec3) -> f32 {
        self.r - p.distance(self.closest(p))
    }

    fn lerp(&self, o: &PosedCapsule, s: f32) -> PosedCapsule {
        PosedCapsule {
            a: self.a.lerp(o.a, s),
            b: self.b.lerp(o.b, s),
            r: self.r,
        }
    }
}

/// A distance constraint between particle slots `i`, `j` with rest length `rest`.
#[derive(Debug, Clone, Copy)]
pub struct Link {
    /// First particle slot.
    pub i: u32,
    /// Second particle slot.
    pub j: u32,
    /// Rest length, metres.
    pub rest: f32,
}

/// The simulated garment: particles are template vertices (`vertex[slot]`), pinned ones with
/// zero inverse mass.
#[derive(Debug, Clone)]
pub struct Cloth {
    /// Template vertex of each particle slot: `[P]`.
    pub vertex: Vec<u32>,
    /// Whether the slot follows the body: `[P]`.
    pub pinned: Vec<bool>,
    /// Positions `[P]`, metres.
    pub x: Vec<Vec3>,
    /// Velocities `[P]`, m/s.
    pub v: Vec<Vec3>,
    /// Stretch constraints (one per garment edge).
    pub stretch: Vec<Link>,
    /// Bending constraints (far corners of adjacent garment triangles).
    pub bend: Vec<Link>,
}

impl Cloth {
    /// Builds the cloth of the `garment` vertices of a mesh (`positions: [N]`, `faces: [F]`):
    /// every face touching a garment vertex is cloth; its non-garment corners are pinned.
    /// Rest lengths come from `positions`.
    pub fn new(positions: &[Vec3], faces: &[[u32; 3]], garment: &[bool]) -> Cloth {
        let is_g = |i: u32| garment.get(i as usize).copied().unwrap_or(false);
        let cloth_faces: Vec<[u32; 3]> = faces
            .iter()
            .filter(|f| {
                f.iter().any(|&i| is_g(i)) && f.iter().all(|&i| (i as usize) < positions.len())
            })
            .copied()
            .collect();
        let mut slot = vec![u32::MAX; positions.len()];
        let mut vertex = Vec::new();
        for f in &cloth_faces {
            for &i in f {
                if slot[i as usize] == u32::MAX {
                    slot[i as usize] = vertex.len() as u32;
                    vertex.push(i);
                }
            }
        }
        let pinned: Vec<bool> = vertex.iter().map(|&i| !is_g(i)).collect();
        let x: Vec<Vec3> = vertex.iter().map(|&i| positions[i as usize]).collect();
        let link = |a: u32, b: u32| Link {
            i: a,
            j: b,
            rest: x[a as usize].distance(x[b as usize]),
        };
        // Edges with their opposite corners, sorted so the constraint order is fixed.
        let mut edges: Vec<((u32, u32), u32)> = Vec::new();
        for f in &cloth_faces {
            let s = f.map(|i| slot[i as usize]);
            for k in 0..3 {
                let (a, b, o) = (s[k], s[(k + 1) % 3], s[(k + 2) % 3]);
                edges.push(((a.min(b), a.max(b)), o));
            }
        }
        edges.sort_unstable();
        let mut stretch = Vec::new();
        let mut bend = Vec::new();
        let mut k = 0;
        while k < edges.len() {
            let mut e = k + 1;
            while e < edges.len() && edges[e].0 == edges[k].0 {
                e += 1;
            }
            let (a, b) = edges[k].0;
            if !(pinned[a as usize] && pinned[b as usize]) {
                stretch.push(link(a, b));
            }
            if e - k == 2 {
                let (o1, o2) = (edges[k].1, edges[k + 1].1);
                if !(pinned[o1 as usize] && pinned[o2 as usize]) {
                    bend.push(link(o1, o2));
                }
            }
            k = e;
        }
        let n = x.len();
        Cloth {
            vertex,
            pinned,
            x,
            v: vec![Vec3::ZERO; n],
            stretch,
            bend,
        }
    }

    /// Places every particle at `positions[vertex]` with zero velocity.
    pub fn reset(&mut self, positions: &[Vec3]) {
        for (s, &i) in self.vertex.iter().enumerate() {
            self.x[s] = positions.get(i as usize).copied().unwrap_or(self.x[s]);
            self.v[s] = Vec3::ZERO;
        }
    }

    // Particles index several parallel arrays (x, v, prev, pinned, vertex): index loops are
    // the clearest form here.
    #[allow(clippy::needless_range_loop)]
    /// Advances one frame of `dt` seconds: pinned particles move linearly from `body0` to
    /// `body1` (template-indexed body positions), capsules from `caps0` to `caps1`.
    pub fn step(
        &mut self,
        p: &ClothParams,
        dt: f32,
        body: (&[Vec3], &[Vec3]),
        caps: (&[PosedCapsule], &[PosedCapsule]),
    ) {
        let n = p.substeps.max(1);
        let h = dt / n as f32;
        let decay = (-p.drag * h).exp();
        let g = Vec3::new(0.0, -p.gravity, 0.0);
        let mut prev = self.x.clone();
        let mut posed = Vec::with_capacity(caps.0.len());
        for s in 1..=n {
            let a = s as f32 / n as f32;
            posed.clear();
            posed.extend(caps.0.iter().zip(caps.1).map(|(c0, c1)| c0.lerp(c1, a)));
            for k in 0..self.x.len() {
                prev[k] = self.x[k];
                if self.pinned[k] {
                    let i = self.vertex[k] as usize;
                    if let (Some(b0), Some(b1)) = (body.0.get(i), body.1.get(i)) {
                        self.x[k] = b0.lerp(*b1, a);
                    }
                } else {
                    self.v[k] = (self.v[k] + g * h) * decay;
                    self.x[k] += self.v[k] * h;
                }
            }
            for _ in 0..p.iterations.max(1) {
                solve(
                    &mut self.x,
                    &self.pinned,
                    &self.stretch,
                    p.stretch_compliance / (h * h),
                );
                solve(
                    &mut self.x,
                    &self.pinned,
                    &self.bend,
                    p.bend_compliance / (h * h),
                );
            }
            self.collide(&posed, &prev, p);
            self.collide_edges(&posed, p);
            for k in 0..self.x.len() {
                if !self.pinned[k] {
                    self.v[k] = (self.x[k] - prev[k]) / h;
                }
            }
        }
    }

    #[allow(clippy::needless_range_loop)]
    fn collide(&mut self, caps: &[PosedCapsule], prev: &[Vec3], p: &ClothParams) {
        for k in 0..self.x.len() {
            if self.pinned[k] {
                continue;
            }
            for c in caps {
                let q = c.closest(self.x[k]);
                let d = self.x[k] - q;
                let len = d.length();
                let r = c.r + p.collision_margin;
                if len < r {
                    let nrm = if len > 1e-9 { d / len } else { Vec3::Y };
                    let target = q + nrm * r;
                    // Friction: drop part of this substep's tangential displacement.
                    let mv = target - prev[k];
                    let tangential = mv - nrm * mv.dot(nrm);
                    self.x[k] = target - tangential * p.friction;
                }
            }
            if self.x[k].y < 0.005 {
                self.x[k].y = 0.005;
            }
        }
    }

    /// Pushes garment edges out of the capsules: particle tests alone let a limb sweeping
    /// into taut cloth slip between two particles and cut the edge joining them. Each
    /// endpoint moves at most the penetration depth, which keeps the push stable when the
    /// closest point lies next to a pinned endpoint.
    fn collide_edges(&mut self, caps: &[PosedCapsule], p: &ClothParams) {
        for l in &self.stretch {
            let (i, j) = (l.i as usize, l.j as usize);
            let wi = if self.pinned[i] { 0.0 } else { 1.0 };
            let wj = if self.pinned[j] { 0.0 } else { 1.0 };
            for c in caps {
                let (s, t) = segment_closest(self.x[i], self.x[j], c.a, c.b);
                let d = self.x[i].lerp(self.x[j], s) - c.a.lerp(c.b, t);
                let len = d.length();
                let depth = c.r + p.collision_margin - len;
                if depth <= 0.0 || len < 1e-9 {
                    continue;
                }
                let (bi, bj) = ((1.0 - s) * wi, s * wj);
                let denom = (1.0 - s) * bi + s * bj;
                if denom < 1e-6 {
                    continue;
                }
                let n = d / len;
                self.x[i] += n * (depth * bi / denom).min(depth);
                self.x[j] += n * (depth * bj / denom).min(depth);
            }
        }
    }

    /// Relative stretch residuals `|C| / rest` of every stretch constraint: `(mean, max)`.
    pub fn stretch_residual(&self) -> (f32, f32) {
        residual(&self.x, &self.stretch)
    }

    /// Relative residuals of the bending constraints: `(mean, max)`.
    pub fn bend_residual(&self) -> (f32, f32) {
        residual(&self.x, &self.bend)
    }
}

/// Parameters `(s, t)` of the closest points of segments `p0–p1` and `q0–q1` (Ericson,
/// Real-Time Collision Detection, 5.1.9).
fn segment_closest(p0: Vec3, p1: Vec3, q0: Vec3, q1: Vec3) -> (f32, f32) {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    if a <= 1e-12 || e <= 1e-12 {
        return (0.0, 0.0);
    }
    let (b, c) = (d1.dot(d2), d1.dot(r));
    let den = a * e - b * b;
    let mut s = if den > 1e-12 {
        ((b * f - c * e) / den).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

fn residual(x: &[Vec3], links: &[Link]) -> (f32, f32) {
    let mut sum = 0.0f64;
    let mut max = 0.0f32;
    for l in links {
        let c = (x[l.i as usize].distance(x[l.j as usize]) - l.rest).abs() / l.rest.max(1e-9);
        sum += c as f64;
        max = max.max(c);
    }
    ((sum / links.len().max(1) as f64) as f32, max)
}

/// One Gauss–Seidel sweep of XPBD distance constraints (λ starts at zero each substep).
fn solve(x: &mut [Vec3], pinned: &[bool], links: &[Link], alpha: f32) {
    for l in links {
        let (i, j) = (l.i as usize, l.j as usize);
        let wi = if pinned[i] { 0.0 } else { 1.0 };
        let wj = if pinned[j] { 0.0 } else { 1.0 };
        let d = x[i] - x[j];
        let len = d.length();
        if len < 1e-9 || wi + wj == 0.0 {
            continue;
        }
        let c = len - l.rest;
        let dl = -c / (wi + wj + alpha);
        let n = d / len;
        x[i] += n * (dl * wi);
        x[j] -= n * (dl * wj);
    }
}
