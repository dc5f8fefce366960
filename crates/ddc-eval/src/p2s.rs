//! The symmetric point-to-surface distance (a Chamfer distance between surfaces, as avatar
//! papers report it) of a predicted mesh against the ground-truth mesh:
//!
//! - [`P2S_SAMPLES`] points are placed on the predicted surface in proportion to triangle area
//!   ([`sample_surface`]: deterministic, a low-discrepancy sequence, no random state), and each
//!   is measured to the nearest point of the whole ground-truth surface ([`TriangleBvh`]);
//! - as many points placed on the ground-truth surface (by its own areas) are measured to the
//!   whole predicted surface;
//! - both directions' distances are pooled: the mean and p95 of `p2s_mm` are over the
//!   `2 × P2S_SAMPLES` distances of every evaluated frame.
//!
//! A sample counts as `garment` when the triangle it lies on is a garment triangle (at least
//! two of its three corners carry a loose-garment label, [`crate::geometry_error`]).

use crate::bvh::TriangleBvh;
use crate::error::EvalError;
use crate::geometry_error::{ErrorSamples, GeometryError};
use ddc_core::glam::Vec3;
use rayon::prelude::*;

/// Points placed on each surface per frame (predicted and ground truth alike).
pub const P2S_SAMPLES: usize = 2000;

/// A point fixed on a mesh's surface: face and barycentric coordinates, so that the same
/// samples follow the surface as it deforms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceSample {
    /// Face index.
    pub face: u32,
    /// Barycentric weights of the face's corners (sum 1).
    pub weights: [f32; 3],
}

impl SurfaceSample {
    /// The sample's position on `verts: [N]` with `faces: [F][3]`; `None` where the face or
    /// one of its corners does not exist.
    pub fn position(&self, verts: &[Vec3], faces: &[[u32; 3]]) -> Option<Vec3> {
        let f = faces.get(self.face as usize)?;
        let w = self.weights;
        let v = |k: usize| verts.get(f[k] as usize).copied();
        Some(v(0)? * w[0] + v(1)? * w[1] + v(2)? * w[2])
    }
}

/// `count` samples spread over the surface of `faces: [F][3]` on `verts: [N]` in proportion
/// to area (the faces' cumulative areas at evenly spaced positions, each at a point of the R2
/// low-discrepancy sequence folded into its face), deterministic: the same mesh gives the
/// same samples. Faces naming a vertex out of range have no area (get no samples); a mesh
/// without area gets none.
pub fn sample_surface(verts: &[Vec3], faces: &[[u32; 3]], count: usize) -> Vec<SurfaceSample> {
    let area = |f: &[u32; 3]| {
        let [a, b, c] = f.map(|i| verts.get(i as usize).copied());
        match (a, b, c) {
            (Some(a), Some(b), Some(c)) => 0.5 * (b - a).cross(c - a).length(),
            _ => 0.0,
        }
    };
    let mut cumulative = Vec::with_capacity(faces.len());
    let mut total = 0.0f64;
    for f in faces {
        total += area(f) as f64;
        cumulative.push(total);
    }
    if !(total > 0.0 && total.is_finite()) || count == 0 {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(count);
    let mut face = 0usize;
    for i in 0..count {
        let target = (i as f64 + 0.5) / count as f64 * total;
        while face + 1 < faces.len() && cumulative[face] < target {
            face += 1;
        }
        // Golden-ratio sequence (R2) folded into the triangle.
        let (mut u, mut v) = (
            (0.5 + i as f64 * 0.754_877_666_246_692_8).fract() as f32,
            (0.5 + i as f64 * 0.569_840_290_998_053_3).fract() as f32,
        );
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        out.push(SurfaceSample {
            face: face as u32,
            weights: [1.0 - u - v, u, v],
        });
    }
    out
}

/// One mesh prepared for point-to-surface queries: the hierarchy over its triangles and
/// [`sample_surface`]'s points placed on it.
pub struct SampledSurface<'a> {
    verts: &'a [Vec3],
    faces: &'a [[u32; 3]],
    bvh: TriangleBvh,
    /// The samples `[S]` and their positions `[S]`, metres.
    samples: Vec<(SurfaceSample, Vec3)>,
}

impl<'a> SampledSurface<'a> {
    /// `verts: [N]` with `faces: [F][3]` and `count` samples on it.
    pub fn new(verts: &'a [Vec3], faces: &'a [[u32; 3]], count: usize) -> SampledSurface<'a> {
        let samples = sample_surface(verts, faces, count)
            .into_iter()
            .filter_map(|s| Some((s, s.position(verts, faces)?)))
            .collect();
        SampledSurface {
            verts,
            faces,
            bvh: TriangleBvh::new(verts, faces),
            samples,
        }
    }

    /// The sample positions `[S]`.
    pub fn points(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.samples.iter().map(|s| s.1)
    }

    /// Distance from `p` to the nearest point of this surface.
    pub fn distance(&self, p: Vec3) -> f32 {
        self.bvh.distance(p)
    }

    /// Distances of this surface's samples to the surface `other`, `[S]` (in parallel). Where
    /// both meshes have one topology, the same face and barycentric point on `other` bounds
    /// each query (the result is still the distance to the whole surface, only found faster).
    pub fn distances_to(&self, other: &SampledSurface) -> Vec<f32> {
        let same_topology = self.faces == other.faces && self.verts.len() == other.verts.len();
        self.samples
            .par_iter()
            .map(|(s, p)| {
                let bound = if same_topology {
                    (s.position(other.verts, other.faces)).map_or(f32::INFINITY, |q| q.distance(*p))
                } else {
                    f32::INFINITY
                };
                other.bvh.distance_within(*p, bound)
            })
            .collect()
    }

    /// The garment flag of each sample `[S]` from per-face flags `[F]`.
    fn garment_flags(&self, garment_faces: &[bool]) -> Result<Vec<bool>, EvalError> {
        self.samples
            .iter()
            .map(|(s, _)| {
                let f = s.face;
                garment_faces.get(f as usize).copied().ok_or_else(|| {
                    EvalError::Invalid(format!(
                        "garment mask: {} faces, a surface sample lies on face {f}",
                        garment_faces.len()
                    ))
                })
            })
            .collect()
    }
}

/// Point-to-surface distances both ways: `a`'s samples to `b`'s surface and `b`'s samples to
/// `a`'s surface, `([S_a], [S_b])`.
pub fn point_to_surface(a: &SampledSurface, b: &SampledSurface) -> (Vec<f32>, Vec<f32>) {
    (a.distances_to(b), b.distances_to(a))
}

/// Collects the pooled symmetric point-to-surface distances over frames.
#[derive(Debug, Clone, Default)]
pub struct P2sErrors {
    samples: ErrorSamples,
}

impl P2sErrors {
    /// Appends `other`'s frames after this one's.
    pub fn merge(&mut self, other: P2sErrors) {
        self.samples.merge(other.samples);
    }

    /// Adds one frame: the distances of `predicted`'s samples to `truth` and of `truth`'s
    /// samples to `predicted` (both meshes of the template's topology, `garment_faces: [F]`
    /// the garment triangles; `None`: no segmentation).
    pub fn push(
        &mut self,
        predicted: &SampledSurface,
        truth: &SampledSurface,
        garment_faces: Option<&[bool]>,
    ) -> Result<(), EvalError> {
        let (pt, tp) = point_to_surface(predicted, truth);
        let flags = match garment_faces {
            Some(g) => {
                let mut flags = predicted.garment_flags(g)?;
                flags.extend(truth.garment_flags(g)?);
                Some(flags)
            }
            None => None,
        };
        self.samples
            .push_frame(pt.into_iter().chain(tp), flags.as_deref())
    }

    /// The statistics in millimetres, `None` without frames.
    pub fn finish(&self) -> Option<GeometryError> {
        self.samples.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::closest_point_on_triangle;

    fn naive(p: Vec3, verts: &[Vec3], faces: &[[u32; 3]]) -> f32 {
        faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| verts[i as usize]);
                closest_point_on_triangle(p, a, b, c).distance(p)
            })
            .fold(f32::INFINITY, f32::min)
    }

    /// A UV sphere of radius `r`.
    fn sphere(r: f32, rings: u32, segs: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut v = vec![Vec3::Y * r];
        for i in 1..rings {
            let th = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..segs {
                let ph = std::f32::consts::TAU * j as f32 / segs as f32;
                v.push(Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()) * r);
            }
        }
        v.push(-Vec3::Y * r);
        let mut f = Vec::new();
        let idx = |i: u32, j: u32| 1 + (i - 1) * segs + j % segs;
        for j in 0..segs {
            f.push([0, idx(1, j + 1), idx(1, j)]);
            let last = v.len() as u32 - 1;
            f.push([last, idx(rings - 1, j), idx(rings - 1, j + 1)]);
        }
        for i in 1..rings - 1 {
            for j in 0..segs {
                f.push([idx(i, j), idx(i, j + 1), idx(i + 1, j)]);
                f.push([idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j)]);
            }
        }
        (v, f)
    }

    /// The unit square in the xz-plane as a `n × n` grid of triangle pairs.
    fn plane(n: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut v = Vec::new();
        let mut f = Vec::new();
        for i in 0..=n {
            for j in 0..=n {
                v.push(Vec3::new(i as f32 / n as f32, 0.0, j as f32 / n as f32));
            }
        }
        for i in 0..n {
            for j in 0..n {
                let a = i * (n + 1) + j;
                f.push([a, a + 1, a + n + 1]);
                f.push([a + 1, a + n + 2, a + n + 1]);
            }
        }
        (v, f)
    }

    #[test]
    fn bvh_distance_equals_brute_force() {
        let (v, f) = sphere(1.0, 12, 16);
        let bvh = TriangleBvh::new(&v, &f);
        let mut s = 1u64;
        for k in 0..500 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = |sh: u32| ((s >> sh) & 0xffff) as f32 / 65535.0 * 4.0 - 2.0;
            let p = Vec3::new(r(0), r(16), r(32));
            let want = naive(p, &v, &f);
            // Unbounded, and bounded by the distance to a vertex (a point on the surface).
            let bound = p.distance(v[k % v.len()]);
            for got in [bvh.distance(p), bvh.distance_within(p, bound)] {
                assert!(
                    (got - want).abs() < 1e-6,
                    "point {k} {p}: bvh {got} naive {want}, difference {}",
                    got - want
                );
            }
        }
    }

    #[test]
    fn degenerate_triangles_have_finite_distances() {
        let (a, b) = (Vec3::ZERO, Vec3::X);
        let p = Vec3::new(0.5, 1.0, 0.0);
        // Coincident corners and collinear corners.
        for (t, want) in [
            ([a, a, b], 1.0),
            ([a, b, b * 2.0], 1.0),
            ([a, a, a], p.length()),
        ] {
            let q = closest_point_on_triangle(p, t[0], t[1], t[2]);
            let d = q.distance(p);
            assert!((d - want).abs() < 1e-6, "{t:?}: {d} vs {want}");
        }
    }

    #[test]
    fn p2s_unit_sphere_against_scaled_sphere() {
        let (v, f) = sphere(1.0, 24, 32);
        let scaled: Vec<Vec3> = v.iter().map(|p| *p * 1.1).collect();
        let (a, b) = (
            SampledSurface::new(&v, &f, 4000),
            SampledSurface::new(&scaled, &f, 4000),
        );
        let (ab, ba) = point_to_surface(&a, &b);
        let mean = |x: &[f32]| x.iter().sum::<f32>() / x.len() as f32;
        // Every sample of either sphere is ~0.1 from the other (less the tessellation's sag).
        assert!((mean(&ab) - 0.1).abs() < 0.01, "a→b {}", mean(&ab));
        assert!((mean(&ba) - 0.1).abs() < 0.01, "b→a {}", mean(&ba));
        // Pooled, in mm.
        let mut e = P2sErrors::default();
        e.push(&a, &b, None).unwrap();
        let s = e.finish().unwrap();
        assert!((s.mean - 100.0).abs() < 10.0, "p2s {s:?}");
        assert!(s.p95 >= s.mean && s.garment.is_none(), "{s:?}");
    }

    #[test]
    fn p2s_offset_plane() {
        let (v, f) = plane(10);
        let up: Vec<Vec3> = v.iter().map(|p| *p + Vec3::Y * 0.02).collect();
        let (a, b) = (
            SampledSurface::new(&v, &f, 1000),
            SampledSurface::new(&up, &f, 1000),
        );
        let (ab, ba) = point_to_surface(&a, &b);
        assert_eq!((ab.len(), ba.len()), (1000, 1000));
        for (i, d) in ab.iter().chain(&ba).enumerate() {
            assert!(
                (d - 0.02).abs() < 1e-5,
                "sample {i}: {d}, difference {}",
                d - 0.02
            );
        }
        // The same plane against itself is 0 both ways.
        let (ab, _) = point_to_surface(&a, &a);
        assert!(
            ab.iter().all(|&d| d < 1e-6),
            "{:?}",
            ab.iter().cloned().fold(0.0, f32::max)
        );
    }

    #[test]
    fn p2s_garment_split_follows_the_triangles() {
        // Vertices with x ≤ 0.4 are skirt, the others arm. The ground truth is the plane
        // lifted by 10 mm at skirt vertices and 30 mm at arm vertices (a ramp in between).
        let (v, f) = plane(10);
        let labels: Vec<u8> = v.iter().map(|p| if p.x < 0.45 { 12 } else { 14 }).collect();
        let mask = crate::geometry_error::GarmentMask::new(&labels, &f).unwrap();
        let lifted: Vec<Vec3> = v
            .iter()
            .zip(&labels)
            .map(|(p, &l)| *p + Vec3::Y * if l == 12 { 0.01 } else { 0.03 })
            .collect();
        let (a, b) = (
            SampledSurface::new(&v, &f, 2000),
            SampledSurface::new(&lifted, &f, 2000),
        );
        let mut e = P2sErrors::default();
        e.push(&a, &b, Some(&mask.faces)).unwrap();
        let s = e.finish().unwrap();
        let (g, body) = (s.garment.unwrap(), s.body.unwrap());
        // Garment triangles: x ≤ 0.4 (10 mm off) and, on the ramp 0.4 ≤ x ≤ 0.5, the half
        // with two skirt corners (10–30 mm): ~10.7 mm. Body: 30 mm off, ~23 mm on its half
        // of the ramp: ~29.4 mm.
        assert!(g.mean > 9.5 && g.mean < 12.0, "garment {g:?}");
        assert!(body.mean > 27.0 && body.mean < 30.5, "body {body:?}");
        assert!(e.push(&a, &b, Some(&mask.faces[..3])).is_err());
    }

    #[test]
    fn samples_follow_area() {
        // Two triangles, one with 3× the area of the other.
        let v = vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::Z,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0 + 3.0f32.sqrt(), 0.0, 0.0),
            Vec3::new(2.0, 0.0, 3.0f32.sqrt()),
        ];
        let f = vec![[0, 2, 1], [3, 5, 4]];
        let s = sample_surface(&v, &f, 400);
        let first = s.iter().filter(|s| s.face == 0).count();
        assert_eq!(first, 100, "samples on the small triangle");
        for x in &s {
            assert!(x.weights.iter().all(|w| (0.0..=1.0).contains(w)), "{x:?}");
        }
        // Deterministic; a face out of range gets no samples and no panic.
        assert_eq!(s, sample_surface(&v, &f, 400));
        let bad = sample_surface(&v, &[[0, 2, 1], [3, 5, 40]], 10);
        assert!(bad.iter().all(|s| s.face == 0), "{bad:?}");
    }
}
