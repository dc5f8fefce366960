//! Nearest-surface queries on a triangle mesh: the closest point on a triangle and a
//! bounding-volume hierarchy over a mesh's triangles ([`TriangleBvh`]), for the
//! point-to-surface distance of [`crate::p2s`].

use ddc_core::glam::Vec3;

/// The point of triangle `(a, b, c)` closest to `p` (Ericson, *Real-Time Collision
/// Detection*, 5.1.5: Voronoi regions of the vertices, then the edges, then the face).
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    if ab.cross(ac).length_squared() == 0.0 {
        // Zero area (collinear or coincident corners): the edge formulas below would divide
        // 0 by 0.
        return closest_point_on_degenerate(p, a, b, c);
    }
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    if !denom.is_finite() {
        return closest_point_on_degenerate(p, a, b, c);
    }
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// The point of a zero-area triangle closest to `p`: the nearest of its edges' points.
fn closest_point_on_degenerate(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    [(a, b), (b, c), (c, a)]
        .into_iter()
        .map(|(s, e)| closest_point_on_segment(p, s, e))
        .min_by(|x, y| x.distance_squared(p).total_cmp(&y.distance_squared(p)))
        .unwrap_or(a)
}

fn closest_point_on_segment(p: Vec3, s: Vec3, e: Vec3) -> Vec3 {
    let d = e - s;
    let len2 = d.length_squared();
    if len2 <= 0.0 {
        return s;
    }
    s + d * ((p - s).dot(d) / len2).clamp(0.0, 1.0)
}

#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3,
    max: Vec3,
    /// Leaf: first triangle in `order`; inner: index of the left child (right = left + 1).
    start: u32,
    /// Triangles of a leaf; 0 for an inner node.
    count: u32,
}

/// Triangles per leaf of a [`TriangleBvh`].
const LEAF: usize = 4;

/// A bounding-volume hierarchy over the triangles of one mesh, for nearest-surface queries.
pub struct TriangleBvh {
    nodes: Vec<Node>,
    /// Triangle corners, in leaf order.
    tris: Vec<[Vec3; 3]>,
}

impl TriangleBvh {
    /// Builds the hierarchy of `faces: [F][3]` over `verts: [N]` (median splits along the
    /// longest axis of the centroids, so its depth is about log2(F / 4)). Faces with an
    /// index out of range are skipped.
    pub fn new(verts: &[Vec3], faces: &[[u32; 3]]) -> Self {
        let mut tris: Vec<[Vec3; 3]> = faces
            .iter()
            .filter(|f| f.iter().all(|&i| (i as usize) < verts.len()))
            .map(|f| f.map(|i| verts[i as usize]))
            .collect();
        let mut nodes = Vec::with_capacity(2 * tris.len() / LEAF + 1);
        if !tris.is_empty() {
            nodes.push(Node {
                min: Vec3::ZERO,
                max: Vec3::ZERO,
                start: 0,
                count: 0,
            });
            let n = tris.len();
            build(&mut nodes, &mut tris, 0, 0, n);
        }
        Self { nodes, tris }
    }

    /// Distance from `p` to the nearest point of the surface (`f32::INFINITY` without
    /// triangles).
    pub fn distance(&self, p: Vec3) -> f32 {
        self.distance_within(p, f32::INFINITY)
    }

    /// The smaller of `bound` and the distance from `p` to the nearest point of the surface:
    /// with `bound` the distance to some point known to lie on the surface, the exact
    /// distance, found faster (subtrees farther than `bound` are never visited).
    pub fn distance_within(&self, p: Vec3, bound: f32) -> f32 {
        if self.nodes.is_empty() {
            return bound;
        }
        let mut best = bound * bound;
        // The tree is balanced (median splits): a depth-d tree never holds more than d + 1
        // entries here, and d ≤ 31 for any u32-indexed triangle count.
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = self.nodes[stack[top] as usize];
            if box_distance2(p, node.min, node.max) >= best {
                continue;
            }
            if node.count > 0 {
                let s = node.start as usize;
                for t in &self.tris[s..s + node.count as usize] {
                    let q = closest_point_on_triangle(p, t[0], t[1], t[2]);
                    best = best.min(q.distance_squared(p));
                }
                continue;
            }
            // Visit the nearer child first: push it last.
            let (l, r) = (node.start, node.start + 1);
            let dl = {
                let n = self.nodes[l as usize];
                box_distance2(p, n.min, n.max)
            };
            let dr = {
                let n = self.nodes[r as usize];
                box_distance2(p, n.min, n.max)
            };
            let (near, far) = if dl <= dr { (l, r) } else { (r, l) };
            stack[top] = far;
            stack[top + 1] = near;
            top += 2;
        }
        best.sqrt()
    }
}

fn bounds(tris: &[[Vec3; 3]]) -> (Vec3, Vec3) {
    tris.iter().flatten().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &v| (lo.min(v), hi.max(v)),
    )
}

/// Fills node `at` with the triangles `tris[start..end]`, splitting them below it.
fn build(nodes: &mut Vec<Node>, tris: &mut [[Vec3; 3]], at: usize, start: usize, end: usize) {
    let (min, max) = bounds(&tris[start..end]);
    if end - start <= LEAF || nodes.len() + 2 > u32::MAX as usize {
        nodes[at] = Node {
            min,
            max,
            start: start as u32,
            count: (end - start) as u32,
        };
        return;
    }
    let centroid = |t: &[Vec3; 3]| t[0] + t[1] + t[2];
    let (cmin, cmax) = tris[start..end].iter().map(centroid).fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), c| (lo.min(c), hi.max(c)),
    );
    let extent = cmax - cmin;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = (start + end) / 2;
    tris[start..end].select_nth_unstable_by(mid - start, |a, b| {
        centroid(a)[axis].total_cmp(&centroid(b)[axis])
    });
    let left = nodes.len();
    let blank = Node {
        min,
        max,
        start: 0,
        count: 0,
    };
    nodes.push(blank);
    nodes.push(blank);
    nodes[at] = Node {
        min,
        max,
        start: left as u32,
        count: 0,
    };
    build(nodes, tris, left, start, mid);
    build(nodes, tris, left + 1, mid, end);
}

/// Squared distance from `p` to the box `[min, max]` (0 inside).
fn box_distance2(p: Vec3, min: Vec3, max: Vec3) -> f32 {
    let d = (min - p).max(p - max).max(Vec3::ZERO);
    d.length_squared()
}
