//! `ddc bench raster`: rasterizer throughput against the naive single-threaded reference.
//!
//! Scene: a UV sphere of ~11k triangles (the size of a body template) seen by a ring of
//! cameras at 512², covering ~30 % of each image like a person in a capture view. Each
//! round rasterises every camera once with the banded parallel rasterizer (reusing one
//! [`Rasterizer`] and one output [`Raster`], as training and inference loops do); the naive
//! single-threaded reference rasterises the same cameras for the baseline ratio.

use ddc_render::procedural::{orbit_cameras, uv_sphere};
use ddc_render::raster::{rasterize_naive, Raster, RasterOptions, Rasterizer};
use glam::Vec3;
use std::time::Instant;

/// Options of [`raster`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RasterBenchOptions {
    /// Image width and height in pixels. Default 512.
    pub size: u32,
    /// Sphere latitude bands; triangles = `2 · segments · (rings − 1)`. Default 58.
    pub rings: u32,
    /// Sphere longitude slices. Default 96 (with 58 rings: 10,944 triangles).
    pub segments: u32,
    /// Number of distinct cameras. Default 8.
    pub cameras: usize,
    /// Timed rounds of the fast rasterizer over all cameras. Default 20.
    pub rounds: usize,
    /// Rounds of the naive reference over all cameras (best one counts). Default 5.
    pub naive_rounds: usize,
}

impl Default for RasterBenchOptions {
    fn default() -> Self {
        RasterBenchOptions {
            size: 512,
            rings: 58,
            segments: 96,
            cameras: 8,
            rounds: 20,
            naive_rounds: 5,
        }
    }
}

/// Benchmark results.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RasterBench {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Triangles in the mesh.
    pub triangles: usize,
    /// Distinct cameras per round.
    pub cameras: usize,
    /// Timed rounds of the fast rasterizer.
    pub rounds: usize,
    /// Rayon threads used.
    pub threads: usize,
    /// Views per second of the best round (the machine is shared: the best round is the
    /// least disturbed one).
    pub views_per_s: f64,
    /// Views per second of the median round.
    pub views_per_s_median: f64,
    /// Milliseconds per view of the best round.
    pub ms_per_view: f64,
    /// Views per second of the naive single-threaded reference (best round).
    pub naive_views_per_s: f64,
    /// `views_per_s / naive_views_per_s`.
    pub speedup: f64,
    /// Mean covered fraction of the image.
    pub coverage: f64,
    /// Whether the fast and the naive rasters were identical for every camera.
    pub matches_naive: bool,
}

/// Runs the benchmark; see the module documentation. Zero sizes or counts are raised to 1.
pub fn raster(opts: &RasterBenchOptions) -> RasterBench {
    let size = opts.size.max(1);
    let mesh = uv_sphere(0.9, opts.rings, opts.segments);
    // fov so that the sphere's silhouette radius is ~0.31 of the image height (~30 % area).
    let dist = 3.0f32;
    let fov = 2.0 * ((0.9 / (dist * dist - 0.81).sqrt()) / 0.62).atan();
    let cams = orbit_cameras(opts.cameras.max(1), size, size, fov, Vec3::ZERO, dist, 0.6);
    let ro = RasterOptions::default();
    let mut rz = Rasterizer::default();
    let mut out = Raster::default();
    // Warm-up (allocations, thread pool) and the reference comparison.
    let mut coverage = 0.0;
    let mut matches = true;
    for cam in &cams {
        rz.rasterize_into(cam, &mesh.positions, &mesh.faces, &ro, &mut out);
        coverage += out.covered_count() as f64 / (size as f64 * size as f64);
        matches &= out == rasterize_naive(cam, &mesh.positions, &mesh.faces, &ro);
    }
    let mut times = Vec::new();
    for _ in 0..opts.rounds.max(1) {
        let t = Instant::now();
        for cam in &cams {
            rz.rasterize_into(cam, &mesh.positions, &mesh.faces, &ro, &mut out);
        }
        times.push(t.elapsed().as_secs_f64());
    }
    let mut naive_best = f64::INFINITY;
    for _ in 0..opts.naive_rounds.max(1) {
        let t = Instant::now();
        for cam in &cams {
            std::hint::black_box(rasterize_naive(cam, &mesh.positions, &mesh.faces, &ro));
        }
        naive_best = naive_best.min(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let n = cams.len() as f64;
    let best = times[0];
    let median = times[times.len() / 2];
    let views_per_s = n / best;
    let naive_views_per_s = n / naive_best;
    RasterBench {
        width: size,
        height: size,
        triangles: mesh.faces.len(),
        cameras: cams.len(),
        rounds: times.len(),
        threads: rayon::current_num_threads(),
        views_per_s,
        views_per_s_median: n / median,
        ms_per_view: best / n * 1e3,
        naive_views_per_s,
        speedup: views_per_s / naive_views_per_s,
        coverage: coverage / n,
        matches_naive: matches,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_benchmark_runs_and_matches_the_reference() {
        let r = raster(&RasterBenchOptions {
            size: 64,
            rings: 12,
            segments: 16,
            cameras: 3,
            rounds: 2,
            naive_rounds: 1,
        });
        assert!(r.matches_naive, "fast and naive rasters differ");
        assert_eq!(r.triangles, 2 * 16 * 11);
        assert!(
            r.views_per_s > 0.0 && r.naive_views_per_s > 0.0 && r.speedup > 0.0,
            "{r:?}"
        );
        assert!(
            r.coverage > 0.15 && r.coverage < 0.5,
            "coverage {}",
            r.coverage
        );
    }
}
