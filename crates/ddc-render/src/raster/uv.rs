//! Rasterization in texture space, for uv-space maps (e.g. the normal maps TexNet takes).

use super::setup::HVert;
use super::{Raster, RasterOptions, Rasterizer};
use glam::{DVec2, DVec3, Vec2};

impl Rasterizer {
    /// Like [`rasterize_uv`], writing into `out` and reusing scratch memory.
    pub fn rasterize_uv_into(
        &mut self,
        face_uvs: &[[u32; 3]],
        uvs: &[Vec2],
        width: u32,
        height: u32,
        out: &mut Raster,
    ) {
        out.reset(width, height);
        let (w, h) = (width as f64, height as f64);
        self.hp.clear();
        self.hp.extend(uvs.iter().map(|uv| {
            // uv (0,0) is the bottom-left of the texture, rows run top to bottom.
            let s = DVec2::new(uv.x as f64 * w, (1.0 - uv.y as f64) * h);
            HVert {
                h: DVec3::new(s.x, s.y, 1.0),
                screen: s,
            }
        }));
        self.run(face_uvs, &RasterOptions::default(), 1.0, out);
    }
}

/// Rasterises the mesh's uv layout (`face_uvs: [F]` indexing `uvs: [U]`) into a
/// `width × height` texture-space image with the conventions of [`super::rasterize`]:
/// `tri_id` is the face index (so per-vertex attributes interpolate through `faces` with
/// [`crate::interp`]), `bary` are the (affine) barycentrics of the texel centre in the face's
/// corner order, `depth` is 1 where covered. uv (0,0) is the bottom-left texel corner, so
/// texel `(x, y)` has uv `((x + 0.5)/W, 1 − (y + 0.5)/H)`. Where uv islands overlap, the
/// depth test on the (rounded, all ≈ 1) depths picks one of them.
pub fn rasterize_uv(face_uvs: &[[u32; 3]], uvs: &[Vec2], width: u32, height: u32) -> Raster {
    let mut out = Raster::default();
    Rasterizer::default().rasterize_uv_into(face_uvs, uvs, width, height, &mut out);
    out
}
