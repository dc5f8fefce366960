//! Boundary vertices of a view (the set `B_c` of the silhouette loss, Eq. 8,
//! `eq:lossSil`).
//!
//! A vertex is a boundary vertex of a view when
//! 1. it projects inside the image, in front of the near plane, to pixel
//!    `(⌊u⌋, ⌊v⌋)`;
//! 2. it is visible: that pixel is background in the raster, or the vertex's camera depth
//!    is at most the raster depth there plus [`BoundaryOptions::depth_eps`] (a vertex on a
//!    grazing silhouette lies slightly behind the surface sampled at the pixel centre);
//! 3. the 3×3 pixel window around that pixel (clipped to the image; pixels outside the image
//!    do not count, so the frame is not a silhouette) holds at least one uncovered pixel;
//! 4. with [`boundary_vertices_on_rim`], it is also a rim vertex ([`RimFinder`]): on the
//!    occluding contour of the mesh seen from the camera.
//!
//! Rule 3 alone is what the paper describes at its 1K renders. At the 64–128² silhouettes of
//! a CPU run a limb is 3–6 pixels wide, so the 3×3 window also holds the vertices facing the
//! camera in the middle of the limb; the silhouette loss then drags them sideways onto the
//! image contour, which flattens the limb and lowers the IoU even as the loss falls. Rule 4
//! keeps only the vertices where the surface turns away from the camera.

use crate::raster::{Raster, BACKGROUND};
use ddc_core::Camera;
use glam::Vec3;

/// Options of [`boundary_vertices`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryOptions {
    /// Depth tolerance of the visibility test in metres. Default 0.1. Near a silhouette the
    /// surface is grazing, so the depth sampled at the pixel centre can be centimetres in
    /// front of a vertex that is on the rim (with 0.03, a 28-segment sphere at 512² lost a
    /// fifth of its rim vertices); the 3×3 background window is what selects the rim, and
    /// the depth test only has to reject vertices hidden behind another body part, which
    /// lie well over 10 cm behind their occluder.
    pub depth_eps: f32,
    /// Vertices nearer than this camera depth (metres) are never boundary vertices.
    pub near: f32,
}

impl Default for BoundaryOptions {
    fn default() -> Self {
        BoundaryOptions {
            depth_eps: 0.1,
            near: 1e-3,
        }
    }
}

/// Indices of the boundary vertices of `positions: [N]` in the view `raster` rendered from
/// `camera` (sorted ascending). A raster whose size differs from the camera's yields none.
pub fn boundary_vertices(
    camera: &Camera,
    positions: &[Vec3],
    raster: &Raster,
    opts: &BoundaryOptions,
) -> Vec<u32> {
    boundary_vertices_where(camera, positions, raster, opts, |_| true)
}

/// [`boundary_vertices`] restricted to the rim vertices `rim: [N]` ([`RimFinder::rim`]).
/// A `rim` of the wrong length yields none.
pub fn boundary_vertices_on_rim(
    camera: &Camera,
    positions: &[Vec3],
    raster: &Raster,
    rim: &[bool],
    opts: &BoundaryOptions,
) -> Vec<u32> {
    if rim.len() != positions.len() {
        return Vec::new();
    }
    boundary_vertices_where(camera, positions, raster, opts, |i| rim[i])
}

/// Rim vertices of a mesh seen from a camera: vertices whose incident faces include one
/// turned towards the camera and one turned away (the 1-ring straddles the occluding
/// contour), and vertices on an open border of the mesh (a garment's hem is a silhouette
/// whatever its faces do). Built once per topology; [`RimFinder::rim`] is `O(F)` per view.
#[derive(Debug, Clone)]
pub struct RimFinder {
    faces: Vec<[u32; 3]>,
    border: Vec<bool>,
}

impl RimFinder {
    /// For the triangles `faces` over `n` vertices (indices ≥ `n` are ignored).
    pub fn new(faces: &[[u32; 3]], n: usize) -> RimFinder {
        let mut edges: Vec<(u32, u32)> = faces
            .iter()
            .filter(|f| f.iter().all(|&i| (i as usize) < n))
            .flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])])
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        edges.sort_unstable();
        let mut border = vec![false; n];
        let mut i = 0;
        while i < edges.len() {
            let mut j = i + 1;
            while j < edges.len() && edges[j] == edges[i] {
                j += 1;
            }
            if j - i == 1 {
                border[edges[i].0 as usize] = true;
                border[edges[i].1 as usize] = true;
            }
            i = j;
        }
        RimFinder {
            faces: faces
                .iter()
                .filter(|f| f.iter().all(|&i| (i as usize) < n))
                .copied()
                .collect(),
            border,
        }
    }

    /// `[N]`: which vertices of `positions` are rim vertices seen from `camera`'s centre.
    pub fn rim(&self, camera: &Camera, positions: &[Vec3]) -> Vec<bool> {
        let n = self.border.len();
        if positions.len() != n {
            return vec![false; positions.len()];
        }
        let eye = camera.center();
        // Bit 0: some incident face is front-facing, bit 1: some is back-facing.
        let mut facing = vec![0u8; n];
        for f in &self.faces {
            let [a, b, c] = f.map(|i| positions[i as usize]);
            let side = (b - a).cross(c - a).dot(eye - a);
            let bit = if side > 0.0 { 1 } else { 2 };
            for &i in f {
                facing[i as usize] |= bit;
            }
        }
        facing
            .iter()
            .zip(&self.border)
            .map(|(&f, &b)| f == 3 || b)
            .collect()
    }
}

fn boundary_vertices_where(
    camera: &Camera,
    positions: &[Vec3],
    raster: &Raster,
    opts: &BoundaryOptions,
    keep: impl Fn(usize) -> bool,
) -> Vec<u32> {
    if raster.width != camera.width || raster.height != camera.height || !raster.is_consistent() {
        return Vec::new();
    }
    let (w, h) = (raster.width as i64, raster.height as i64);
    let covered = |x: i64, y: i64| raster.tri_id[(y * w + x) as usize] != BACKGROUND;
    let mut out = Vec::new();
    for (i, &p) in positions.iter().enumerate() {
        if !keep(i) {
            continue;
        }
        let q = camera.project(p);
        if !q.is_finite() || q.z <= opts.near {
            continue;
        }
        let (x, y) = (q.x.floor() as i64, q.y.floor() as i64);
        if x < 0 || y < 0 || x >= w || y >= h {
            continue;
        }
        let d = raster.depth[(y * w + x) as usize];
        if d.is_finite() && q.z > d + opts.depth_eps {
            continue; // occluded
        }
        let mut open = false;
        for yy in (y - 1).max(0)..=(y + 1).min(h - 1) {
            for xx in (x - 1).max(0)..=(x + 1).min(w - 1) {
                open |= !covered(xx, yy);
            }
        }
        if open {
            out.push(i as u32);
        }
    }
    out
}
