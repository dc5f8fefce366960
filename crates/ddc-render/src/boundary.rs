//! Boundary vertices of a view (the set `B_c` of the silhouette loss, Eq. 7).
//!
//! A vertex is a boundary vertex of a view when
//! 1. it projects inside the image, in front of the near plane, to pixel
//!    `(⌊u⌋, ⌊v⌋)`;
//! 2. it is visible: that pixel is background in the raster, or the vertex's camera depth
//!    is at most the raster depth there plus [`BoundaryOptions::depth_eps`] (a vertex on a
//!    grazing silhouette lies slightly behind the surface sampled at the pixel centre);
//! 3. the 3×3 pixel window around that pixel (clipped to the image; pixels outside the image
//!    do not count, so the frame is not a silhouette) holds at least one uncovered pixel.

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
    if raster.width != camera.width || raster.height != camera.height || !raster.is_consistent() {
        return Vec::new();
    }
    let (w, h) = (raster.width as i64, raster.height as i64);
    let covered = |x: i64, y: i64| raster.tri_id[(y * w + x) as usize] != BACKGROUND;
    let mut out = Vec::new();
    for (i, &p) in positions.iter().enumerate() {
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
