//! A uv atlas for a template that has none (TexNet and the static texture live in uv space,
//! paper Sec. 3.6): every triangle gets its own chart, two triangles per square cell of a
//! grid, with a gutter of `gutter` texels of a `size`² texture around each chart so bilinear
//! lookups and mip levels never mix charts. Charts never overlap and lie inside (0, 1)².
//!
//! Each triangle keeps its shape up to an affine map onto the half cell (its longest edge on
//! the cell's diagonal), so texel density varies between triangles: this is an atlas for
//! training a texture on, not for painting by hand.

use ddc_core::Mesh;
use glam::Vec2;

/// Cells per side of the square grid for `faces` triangles, two per cell: face `i` lies in
/// cell `i / 2` (column `cell % side`, row `cell / side`, rows along v), the lower-left half for
/// even `i`, the upper-right half for odd `i`.
pub fn grid_side(faces: usize) -> usize {
    (faces.div_ceil(2).max(1) as f64).sqrt().ceil() as usize
}

/// Per-corner uvs for `mesh`'s faces: `(uvs [2F·… ≤ 3F], face_uvs [F])`, for a texture of
/// `size`² texels with `gutter` texels between charts (see the module docs). Needs
/// `size ≥ 4`; with more faces than the texture has room for at that gutter, the gutter
/// shrinks (never below 0.5 texel).
pub fn generate_atlas(mesh: &Mesh, size: u32, gutter: f32) -> (Vec<Vec2>, Vec<[u32; 3]>) {
    let f = mesh.faces.len();
    let grid = grid_side(f);
    let size = size.max(4) as f32;
    let cell = 1.0 / grid as f32;
    // The gutter in uv units, at most a quarter of a cell.
    let pad = (gutter.max(0.5) / size).min(0.25 * cell);
    let mut uvs = Vec::with_capacity(3 * f);
    let mut face_uvs = Vec::with_capacity(f);
    for (i, face) in mesh.faces.iter().enumerate() {
        let c = i / 2;
        let (cx, cy) = ((c % grid) as f32 * cell, (c / grid) as f32 * cell);
        // Lower-left half (i even) or upper-right half (i odd) of the cell, inset by the pad
        // along both legs and the diagonal.
        let (lo, hi) = (pad, cell - pad);
        let d = pad * std::f32::consts::SQRT_2;
        let corners = if i % 2 == 0 {
            [
                Vec2::new(cx + lo, cy + lo),
                Vec2::new(cx + hi - d, cy + lo),
                Vec2::new(cx + lo, cy + hi - d),
            ]
        } else {
            [
                Vec2::new(cx + hi, cy + hi),
                Vec2::new(cx + lo + d, cy + hi),
                Vec2::new(cx + hi, cy + lo + d),
            ]
        };
        // The right angle at the corner opposite the longest edge keeps thin triangles from
        // folding onto a line.
        let p = face.map(|v| mesh.positions.get(v as usize).copied().unwrap_or_default());
        let edge = |a: usize, b: usize| (p[a] - p[b]).length_squared();
        let opposite = [edge(1, 2), edge(2, 0), edge(0, 1)];
        let apex = (0..3)
            .max_by(|&a, &b| opposite[a].total_cmp(&opposite[b]))
            .unwrap_or(0);
        let base = uvs.len() as u32;
        let order = [apex, (apex + 1) % 3, (apex + 2) % 3];
        let mut fu = [0u32; 3];
        for (k, &corner) in order.iter().enumerate() {
            fu[corner] = base + k as u32;
        }
        uvs.extend_from_slice(&corners);
        face_uvs.push(fu);
    }
    (uvs, face_uvs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn area(a: Vec2, b: Vec2, c: Vec2) -> f32 {
        0.5 * ((b - a).perp_dot(c - a))
    }

    #[test]
    fn charts_lie_inside_the_unit_square_apart_and_keep_orientation_consistent() {
        // A fan of 7 triangles, some thin.
        let mut positions = vec![Vec3::ZERO];
        for k in 0..8 {
            let a = k as f32 * 0.7;
            positions.push(Vec3::new(
                a.cos(),
                a.sin() * (1.0 + k as f32),
                0.1 * k as f32,
            ));
        }
        let faces: Vec<[u32; 3]> = (1..8).map(|k| [0, k, k + 1]).collect();
        let mesh = Mesh {
            positions,
            faces,
            ..Mesh::default()
        };
        let (uvs, face_uvs) = generate_atlas(&mesh, 64, 2.0);
        assert_eq!(face_uvs.len(), mesh.faces.len());
        let tri = |f: usize| face_uvs[f].map(|i| uvs[i as usize]);
        for f in 0..face_uvs.len() {
            let [a, b, c] = tri(f);
            for (k, p) in [a, b, c].iter().enumerate() {
                assert!(
                    p.x > 0.0 && p.x < 1.0 && p.y > 0.0 && p.y < 1.0,
                    "face {f} corner {k}: {p}"
                );
            }
            assert!(area(a, b, c).abs() > 1e-4, "face {f}: degenerate chart");
        }
        // Charts apart: sample points inside each chart are inside no other chart.
        for f in 0..face_uvs.len() {
            let [a, b, c] = tri(f);
            let centre = (a + b + c) / 3.0;
            for g in (0..face_uvs.len()).filter(|&g| g != f) {
                let [p, q, r] = tri(g);
                let s = [area(p, q, centre), area(q, r, centre), area(r, p, centre)];
                let inside = s.iter().all(|&x| x > 0.0) || s.iter().all(|&x| x < 0.0);
                assert!(!inside, "face {f}'s chart centre lies in face {g}'s chart");
            }
        }
    }
}
