//! The covered pixels of a step: constant indices that turn rasterizer output into gathers.

use super::{check_size, const_f32, const_idx, ShadeError};
use burn::tensor::{Device, IndexingUpdateOp, Int, Tensor};
use ddc_core::glam::Vec2;
use ddc_core::Mesh;

/// One view's rasterizer output as plain data: the triangle covering each pixel.
#[derive(Debug, Clone, Copy)]
pub struct ViewRaster<'a> {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Triangle id per pixel, row-major `[H · W]`; `u32::MAX` for background.
    pub tri_id: &'a [u32],
}

/// The covered pixels of `V` views of `B` frames of one mesh topology, as constant tensors.
///
/// Pixels are listed view by view, row-major inside a view; `P` is their total count. Built in
/// plain Rust from the rasterizer's triangle ids, it is what keeps visibility fixed during a
/// gradient step while positions, texture and lighting stay differentiable.
#[derive(Debug, Clone)]
pub struct PixelSet {
    device: Device,
    width: usize,
    height: usize,
    views: usize,
    frames: usize,
    n_verts: usize,
    faces: Vec<[u32; 3]>,
    pix_view: Vec<u32>,
    pix_linear: Vec<u32>,
    pix_face: Vec<u32>,
    texture_of_view: Vec<u32>,
    xy: Tensor<2>,
    corner_proj: Tensor<1, Int>,
    corner_vert: Tensor<1, Int>,
    corner_uv: Tensor<3>,
    view_idx: Tensor<1, Int>,
    linear_idx: Tensor<1, Int>,
}

impl PixelSet {
    /// Builds the pixel set of `rasters` (one per view, all of one size), where view `v` shows
    /// frame `frame_of_view[v]` of a mesh with `n_verts` vertices, `faces`, and per-corner uvs
    /// (`face_uvs[f][c]` indexes `uvs`; both may be empty, then every uv is 0).
    pub fn new(
        rasters: &[ViewRaster<'_>],
        frame_of_view: &[u32],
        n_verts: usize,
        faces: &[[u32; 3]],
        uvs: &[Vec2],
        face_uvs: &[[u32; 3]],
        device: &Device,
    ) -> Result<PixelSet, ShadeError> {
        check_size("frame per view", rasters.len(), frame_of_view.len())?;
        let (width, height) = rasters
            .first()
            .map_or((0, 0), |r| (r.width as usize, r.height as usize));
        let frames = frame_of_view
            .iter()
            .map(|&f| f as usize + 1)
            .max()
            .unwrap_or(0);
        if !face_uvs.is_empty() {
            check_size("face uvs", faces.len(), face_uvs.len())?;
        }
        for f in faces.iter().flatten() {
            index_ok("face vertex", *f as usize, n_verts)?;
        }
        for t in face_uvs.iter().flatten() {
            index_ok("face uv", *t as usize, uvs.len())?;
        }
        let (mut pix_view, mut pix_linear, mut pix_face) = (Vec::new(), Vec::new(), Vec::new());
        let (mut xy, mut corner_proj, mut corner_vert, mut corner_uv) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (v, r) in rasters.iter().enumerate() {
            check_size("raster width", width, r.width as usize)?;
            check_size("raster height", height, r.height as usize)?;
            check_size("raster pixels", width * height, r.tri_id.len())?;
            let frame = frame_of_view[v] as usize;
            for (i, &t) in r.tri_id.iter().enumerate() {
                if t == u32::MAX {
                    continue;
                }
                index_ok("triangle id", t as usize, faces.len())?;
                pix_view.push(v as u32);
                pix_linear.push((v * width * height + i) as u32);
                pix_face.push(t);
                xy.extend([(i % width) as f32 + 0.5, (i / width) as f32 + 0.5]);
                for c in 0..3 {
                    let vi = faces[t as usize][c] as usize;
                    corner_proj.push((v * n_verts + vi) as u32);
                    corner_vert.push((frame * n_verts + vi) as u32);
                    let uv = face_uvs
                        .get(t as usize)
                        .map_or(Vec2::ZERO, |fu| uvs[fu[c] as usize]);
                    corner_uv.extend([uv.x, uv.y]);
                }
            }
        }
        let p = pix_view.len();
        Ok(PixelSet {
            device: device.clone(),
            width,
            height,
            views: rasters.len(),
            frames,
            n_verts,
            faces: faces.to_vec(),
            texture_of_view: vec![0; rasters.len()],
            xy: const_f32(xy, [p, 2], device),
            corner_proj: const_idx(&corner_proj, device),
            corner_vert: const_idx(&corner_vert, device),
            corner_uv: const_f32(corner_uv, [p, 3, 2], device),
            view_idx: const_idx(&pix_view, device),
            linear_idx: const_idx(&pix_linear, device),
            pix_view,
            pix_linear,
            pix_face,
        })
    }

    /// [`PixelSet::new`] with the topology and uvs of `mesh`.
    pub fn from_mesh(
        mesh: &Mesh,
        rasters: &[ViewRaster<'_>],
        frame_of_view: &[u32],
        device: &Device,
    ) -> Result<PixelSet, ShadeError> {
        let n = mesh.vertex_count();
        PixelSet::new(
            rasters,
            frame_of_view,
            n,
            &mesh.faces,
            &mesh.uvs,
            &mesh.face_uvs,
            device,
        )
    }

    /// Lets view `v` read texture layer `layers[v]` (default: layer 0 for every view).
    pub fn with_texture_layers(mut self, layers: &[u32]) -> Result<PixelSet, ShadeError> {
        check_size("texture layer per view", self.views, layers.len())?;
        self.texture_of_view = layers.to_vec();
        Ok(self)
    }

    /// Number of covered pixels `P`.
    pub fn len(&self) -> usize {
        self.pix_view.len()
    }

    /// Whether no pixel is covered.
    pub fn is_empty(&self) -> bool {
        self.pix_view.is_empty()
    }

    /// Number of views `V`.
    pub fn view_count(&self) -> usize {
        self.views
    }

    /// Smallest frame count `B` the views refer to.
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// Vertices per frame `N`.
    pub fn vertex_count(&self) -> usize {
        self.n_verts
    }

    /// Image size `(W, H)` shared by all views.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The triangles `[F]`.
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// The device of the constant tensors.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The covered pixels of view `v` are rows `offsets[v]..offsets[v + 1]`: `[V + 1]`.
    pub fn view_offsets(&self) -> Vec<usize> {
        let mut off = vec![0usize; self.views + 1];
        for &v in &self.pix_view {
            off[v as usize + 1] += 1;
        }
        for v in 0..self.views {
            off[v + 1] += off[v];
        }
        off
    }

    /// View of each covered pixel: `[P]`.
    pub fn pixel_views(&self) -> &[u32] {
        &self.pix_view
    }

    /// Row of each covered pixel in the `[V · H · W]` image stack: `[P]`.
    pub fn pixel_rows(&self) -> &[u32] {
        &self.pix_linear
    }

    /// Triangle of each covered pixel: `[P]`.
    pub fn pixel_faces(&self) -> &[u32] {
        &self.pix_face
    }

    /// Texture layer of each view: `[V]`.
    pub fn texture_layers(&self) -> &[u32] {
        &self.texture_of_view
    }

    /// Pixel-centre coordinates: `[P, 2]` (x + 0.5, y + 0.5).
    pub fn xy(&self) -> Tensor<2> {
        self.xy.clone()
    }

    /// Corner rows in the flattened projection `[V · N]`: `[3 P]`.
    pub(crate) fn corner_proj(&self) -> Tensor<1, Int> {
        self.corner_proj.clone()
    }

    /// Corner rows in the flattened vertices `[B · N]`: `[3 P]`.
    pub(crate) fn corner_vert(&self) -> Tensor<1, Int> {
        self.corner_vert.clone()
    }

    /// Corner uvs: `[P, 3, 2]`.
    pub(crate) fn corner_uv(&self) -> Tensor<3> {
        self.corner_uv.clone()
    }

    /// View index per pixel: `[P]`.
    pub(crate) fn view_idx(&self) -> Tensor<1, Int> {
        self.view_idx.clone()
    }

    /// Gathers rows of an image stack `[V · H · W, C]` at the covered pixels: `[P, C]`.
    pub fn gather(&self, images: Tensor<2>) -> Tensor<2> {
        images.select(0, self.linear_idx.clone())
    }

    /// Scatters per-pixel rows `[P, C]` into an image stack `[V · H · W, C]`, zero elsewhere.
    pub fn scatter(&self, values: Tensor<2>) -> Tensor<2> {
        let c = values.dims()[1];
        let rows = self.views * self.width * self.height;
        Tensor::zeros([rows, c], &values.device()).select_assign(
            0,
            self.linear_idx.clone(),
            values,
            IndexingUpdateOp::Add,
        )
    }
}

fn index_ok(what: &'static str, index: usize, len: usize) -> Result<(), ShadeError> {
    if index < len {
        Ok(())
    } else {
        Err(ShadeError::Index { what, index, len })
    }
}

impl<'a> From<&'a ddc_render::Raster> for ViewRaster<'a> {
    fn from(r: &'a ddc_render::Raster) -> ViewRaster<'a> {
        ViewRaster {
            width: r.width,
            height: r.height,
            tri_id: &r.tri_id,
        }
    }
}
