//! A straightforward single-threaded reference rasterizer: the same triangle setup and
//! coverage/depth arithmetic as the banded one, but every triangle loops over its bounding
//! box in the full image and writes barycentrics for every fragment that passes the depth
//! test. It must produce bit-identical rasters; the tests compare against it and `ddc bench
//! raster` uses it as the baseline.

use super::setup::{self, TriSetup};
use super::{inv_near, k_sign, sanitised, Raster, RasterOptions};
use ddc_core::Camera;
use glam::Vec3;

/// Reference rasterizer with the conventions of [`super::rasterize`] (and identical output);
/// public for the tests and the `ddc bench raster` baseline.
pub fn rasterize_naive(
    camera: &Camera,
    positions: &[Vec3],
    faces: &[[u32; 3]],
    opts: &RasterOptions,
) -> Raster {
    let (w, h) = (camera.width, camera.height);
    let mut out = Raster::empty(w, h);
    if w == 0 || h == 0 {
        return out;
    }
    let opts = sanitised(opts);
    let inv_near = inv_near(&opts);
    let ks = k_sign(camera);
    let mut hp = Vec::new();
    setup::homogeneous(camera, positions, &mut hp);
    let mut inv_z = vec![0.0f32; out.tri_id.len()];
    for (f, &face) in faces.iter().enumerate() {
        let Some(t) = setup::setup(&hp, face, w, h, &opts, ks) else {
            continue;
        };
        for y in t.y0..=t.y1 {
            for x in t.x0..=t.x1 {
                let e = t.edges(x as f64 + 0.5, y as f64 + 0.5);
                let i = (y * w + x) as usize;
                if let Some(z) = t.fragment(e, inv_near) {
                    if z as f32 > inv_z[i] {
                        inv_z[i] = z as f32;
                        out.tri_id[i] = f as u32;
                        out.bary[i] = TriSetup::bary(e);
                        out.depth[i] = (1.0 / z) as f32;
                    }
                }
            }
        }
    }
    out
}
