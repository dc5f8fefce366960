//! `shade_ms` of `ddc bench raster`: the differentiable shading forward + backward time on a
//! demo-sized problem.

use burn::tensor::{Device, Tensor, TensorData};
use ddc_core::glam::Vec3;
use ddc_learn::shading::{
    shade, PixelSet, ShadeError, ShadeInputs, Texture, ViewCameras, ViewRaster,
};
use ddc_render::procedural::{orbit_cameras, uv_sphere};
use ddc_render::{rasterize, RasterOptions};
use std::time::Instant;

/// What [`bench_shade`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadeBench {
    /// Median forward + backward time of one shading pass, milliseconds.
    pub shade_ms: f64,
    /// Median forward-only part of it, milliseconds.
    #[allow(dead_code)]
    pub forward_ms: f64,
    /// Covered pixels `P` over all views.
    pub pixels: usize,
    /// Vertices of the mesh.
    pub verts: usize,
    /// Views rendered.
    #[allow(dead_code)]
    pub views: usize,
}

/// Times [`shade`] forward + backward (a sum of the colours as loss) at `size²` pixels ×
/// `views` views of a ~`target_verts`-vertex textured sphere (radius 0.8 m, cameras at 2.5 m,
/// 50° field of view, 256² texture), median of `reps` runs after one warm-up. The raster is
/// made once by [`ddc_render::rasterize`] (visibility is constant per step, so it is not part
/// of the differentiable pass). `device` should have autodiff enabled.
pub fn bench_shade(
    device: &Device,
    size: u32,
    views: usize,
    target_verts: usize,
    reps: usize,
) -> Result<ShadeBench, ShadeError> {
    // 2 + (rings − 1) · 2 rings vertices.
    let rings = ((target_verts as f32 / 2.0).sqrt().round() as u32).max(3);
    let mesh = uv_sphere(0.8, rings, 2 * rings);
    let fov = 50f32.to_radians();
    let cams = orbit_cameras(views, size, size, fov, Vec3::ZERO, 2.5, 0.3);
    let opts = RasterOptions::default();
    let raster: Vec<_> = cams
        .iter()
        .map(|c| rasterize(c, &mesh.positions, &mesh.faces, &opts))
        .collect();
    let rasters: Vec<ViewRaster<'_>> = raster.iter().map(ViewRaster::from).collect();
    let frames = vec![0u32; views];
    let pixels = PixelSet::from_mesh(&mesh, &rasters, &frames, device)?;
    let cameras = ViewCameras::new(&cams, &frames, device)?;
    let n = mesh.vertex_count();
    let pos: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
    let s = 256usize;
    let tex: Vec<f32> = (0..s * s * 3)
        .map(|i| 0.3 + 0.4 * ((i % 97) as f32 / 97.0))
        .collect();
    let mut light = vec![0.0f32; views * 27];
    for (i, l) in light.iter_mut().enumerate() {
        *l = if i % 27 < 3 {
            3.0
        } else {
            0.1 * ((i % 7) as f32 - 3.0)
        };
    }
    let (mut times, mut fwd) = (Vec::with_capacity(reps), Vec::with_capacity(reps));
    for rep in 0..=reps {
        let verts: Tensor<3> =
            Tensor::from_data(TensorData::new(pos.clone(), [1, n, 3]), device).require_grad();
        let tex_rows: Tensor<2> =
            Tensor::from_data(TensorData::new(tex.clone(), [s * s, 3]), device).require_grad();
        let lighting: Tensor<2> =
            Tensor::from_data(TensorData::new(light.clone(), [views, 27]), device).require_grad();
        let texture = Texture::from_rows(tex_rows, s, s)?;
        let t0 = Instant::now();
        let out = shade(ShadeInputs {
            verts: verts.clone(),
            cameras: &cameras,
            pixels: &pixels,
            texture: &texture,
            lighting,
        })?;
        // Reading a value forces the backend to finish the forward pass.
        let _ = out.color.clone().slice([0..1, 0..1]).into_scalar::<f32>();
        let f_ms = t0.elapsed().as_secs_f64() * 1e3;
        let grads = out.color.sum().backward();
        // Reading one gradient back forces the lazy backend to finish the pass.
        let g = verts.grad(&grads).map(|g| g.sum().into_scalar::<f32>());
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        if rep > 0 && g.is_some() {
            times.push(ms);
            fwd.push(f_ms);
        }
    }
    times.sort_by(|a, b| a.total_cmp(b));
    fwd.sort_by(|a, b| a.total_cmp(b));
    Ok(ShadeBench {
        shade_ms: times.get(times.len() / 2).copied().unwrap_or(f64::NAN),
        forward_ms: fwd.get(fwd.len() / 2).copied().unwrap_or(f64::NAN),
        pixels: pixels.len(),
        verts: n,
        views,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_shade_runs() {
        let device = Device::flex().autodiff();
        let b = bench_shade(&device, 32, 2, 200, 1).expect("bench");
        assert!(
            b.shade_ms.is_finite() && b.shade_ms > 0.0 && b.pixels > 100,
            "{b:?}"
        );
    }
}
