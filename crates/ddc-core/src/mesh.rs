//! Triangle meshes with optional per-vertex normals and colours and per-corner uvs.

use glam::{Vec2, Vec3};
use std::path::PathBuf;

/// An axis-aligned bounding box in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest coordinate per axis.
    pub min: Vec3,
    /// Largest coordinate per axis.
    pub max: Vec3,
}

impl Aabb {
    /// Bounding box of `points`; `None` for an empty slice.
    pub fn of_points(points: &[Vec3]) -> Option<Aabb> {
        let first = *points.first()?;
        let (min, max) = points
            .iter()
            .fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        Some(Aabb { min, max })
    }

    /// Extent per axis, `max − min`.
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }
}

/// A triangle mesh.
///
/// Texture coordinates are indexed per face corner (`face_uvs[f][c]` indexes `uvs`), as in OBJ,
/// so uv seams do not split the surface: the vertex set stays one connected surface for the
/// embedded graph and the per-vertex networks. Readers of formats with per-vertex uvs (glTF,
/// PLY) weld seam duplicates and keep the uvs per corner.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions in metres: `[N]`.
    pub positions: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from outside: `[F]` indices into `positions`.
    pub faces: Vec<[u32; 3]>,
    /// Per-vertex unit normals: `[N]`, or empty.
    pub normals: Vec<Vec3>,
    /// Per-vertex linear RGB colours in [0, 1]: `[N]`, or empty.
    pub colors: Vec<Vec3>,
    /// Texture coordinates, (0,0) at the bottom-left of the image as in OBJ/OpenGL: `[U]`.
    pub uvs: Vec<Vec2>,
    /// Per-corner uv indices: `[F]` indices into `uvs`, or empty when the mesh has no uvs.
    pub face_uvs: Vec<[u32; 3]>,
    /// The base-colour texture image referenced by the file (`map_Kd`), if any.
    pub texture_path: Option<PathBuf>,
}

impl Mesh {
    /// Number of vertices `N`.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles `F`.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Whether the mesh has per-corner texture coordinates.
    pub fn has_uvs(&self) -> bool {
        !self.face_uvs.is_empty()
    }

    /// Bounding box of the vertex positions; `None` for a mesh without vertices.
    pub fn bbox(&self) -> Option<Aabb> {
        Aabb::of_points(&self.positions)
    }

    /// Area-weighted per-vertex normals of `positions` (which may be a posed copy): `[N]`.
    pub fn vertex_normals(&self, positions: &[Vec3]) -> Vec<Vec3> {
        let mut n = vec![Vec3::ZERO; positions.len()];
        for f in &self.faces {
            let [a, b, c] = f.map(|i| positions[i as usize]);
            let fn_ = (b - a).cross(c - a);
            for &i in f {
                n[i as usize] += fn_;
            }
        }
        n.iter().map(|v| v.normalize_or_zero()).collect()
    }

    /// Undirected edges `(a, b)` with `a < b`, sorted and unique.
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let mut e: Vec<(u32, u32)> = self
            .faces
            .iter()
            .flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])])
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        e.sort_unstable();
        e.dedup();
        e
    }

    /// Vertex adjacency as sorted neighbour lists: `[N][deg]`.
    pub fn adjacency(&self) -> Vec<Vec<u32>> {
        let mut adj = vec![Vec::new(); self.positions.len()];
        for (a, b) in self.edges() {
            adj[a as usize].push(b);
            adj[b as usize].push(a);
        }
        for l in &mut adj {
            l.sort_unstable();
        }
        adj
    }
}
