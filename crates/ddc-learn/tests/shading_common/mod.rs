//! Helpers shared by the shading and loss tests: a deterministic generator, a small scene,
//! and the finite-difference comparison.
#![allow(dead_code)]

use burn::tensor::{Device, Tensor, TensorData};
use ddc_core::glam::Vec3;
use ddc_core::{Camera, Mesh};
use ddc_render::procedural::{orbit_cameras, uv_sphere};
use ddc_render::{rasterize, Raster, RasterOptions};

/// A tiny deterministic generator (64-bit LCG, high bits).
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }

    /// Uniform index below `n`.
    pub fn index(&mut self, n: usize) -> usize {
        ((self.next() * n as f32) as usize).min(n.saturating_sub(1))
    }
}

/// The autodiff flex device every test runs on.
pub fn device() -> Device {
    Device::flex().autodiff()
}

/// A bumpy uv sphere (radius ~0.8, so normals are not radial), `views` orbit cameras at
/// 2.5 m and their rasters at `size²`.
pub fn scene(size: u32, views: usize, rings: u32) -> (Mesh, Vec<Camera>, Vec<Raster>) {
    let mut mesh = uv_sphere(0.8, rings, 2 * rings);
    let mut rng = Lcg(7);
    for p in &mut mesh.positions {
        *p *= 1.0 + rng.range(-0.06, 0.06);
    }
    let cams = orbit_cameras(views, size, size, 50f32.to_radians(), Vec3::ZERO, 2.5, 0.4);
    let rasters = cams
        .iter()
        .map(|c| rasterize(c, &mesh.positions, &mesh.faces, &RasterOptions::default()))
        .collect();
    (mesh, cams, rasters)
}

/// Row-major `[rows, cols]` tensor.
pub fn t2(v: Vec<f32>, shape: [usize; 2], device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(v, shape), device)
}

/// `[1, N, 3]` tensor of points.
pub fn t_points(p: &[Vec3], device: &Device) -> Tensor<3> {
    let v: Vec<f32> = p.iter().flat_map(|q| q.to_array()).collect();
    Tensor::from_data(TensorData::new(v, [1, p.len(), 3]), device)
}

/// The tensor's values as f32.
pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32 tensor")
}
