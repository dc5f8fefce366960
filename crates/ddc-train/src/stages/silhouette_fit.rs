//! What a stage needs to build the silhouette loss's constants each step (Eq. 8, `eq:lossSil`),
//! made once per stage: the mesh's faces, its edges and the rim finder depend only on the
//! topology, so they are not rebuilt per step.

use burn::tensor::{Device, Tensor};
use ddc_core::glam::Vec3;
use ddc_core::Mesh;
use ddc_render::GrayImage;
use ddc_render::{boundary_vertices_on_rim, rasterize, BoundaryOptions, RasterOptions, RimFinder};
use rayon::prelude::*;

use super::eg::detached_points;
use super::{EgView, StageError};
use ddc_learn::losses::{
    boundary_edges, SilhouetteImage, SilhouetteOptions, SilhouetteStep, SilhouetteView,
};

/// The topology-constant part of the silhouette loss of one mesh, and its options.
pub(crate) struct SilhouetteFit {
    mesh: Mesh,
    edges: Vec<(u32, u32)>,
    rims: RimFinder,
    boundary: BoundaryOptions,
    options: SilhouetteOptions,
}

impl SilhouetteFit {
    /// For `mesh` with the boundary-vertex depth tolerance `depth_eps` (metres) and the ρ
    /// threshold `min_cos`.
    pub(crate) fn new(mesh: &Mesh, depth_eps: f32, min_cos: f32) -> SilhouetteFit {
        SilhouetteFit {
            edges: mesh.edges(),
            rims: RimFinder::new(&mesh.faces, mesh.vertex_count()),
            mesh: mesh.clone(),
            boundary: BoundaryOptions {
                depth_eps,
                ..BoundaryOptions::default()
            },
            options: SilhouetteOptions { min_cos },
        }
    }

    /// The constants of one step from the detached current geometry `verts: [B, N, 3]`: per
    /// view, the mesh rasterized at the distance image's resolution, its boundary vertices
    /// (on the rim: [`boundary_vertices_on_rim`]) and the mesh edges between them, the
    /// model's own signed distance, ρ and the nearest boundary segment of each contour point.
    pub(crate) fn constants(
        &self,
        views: &[EgView<'_>],
        verts: Tensor<3>,
        device: &Device,
    ) -> Result<SilhouetteStep, StageError> {
        let mesh = &self.mesh;
        let [b, n, _] = verts.dims();
        let positions = detached_points(verts)?;
        let normals: Vec<Vec3> = positions
            .chunks(n.max(1))
            .flat_map(|frame| mesh.vertex_normals(frame))
            .collect();
        if let Some((i, v)) = views.iter().enumerate().find(|(_, v)| v.sample >= b) {
            return Err(StageError::Batch(format!(
                "view {i} shows sample {} of {b}",
                v.sample
            )));
        }
        // Views are independent: each is rasterized and analysed on its own rayon task, and
        // the results are collected in view order (the same constants as a serial loop).
        let per_view: Vec<(Vec<u32>, Vec<[u32; 2]>, GrayImage)> = views
            .par_iter()
            .map(|v| {
                let (w, h) = v.image.distance.size();
                let cam = v.camera.rescaled(w, h);
                let frame = &positions[v.sample * n..(v.sample + 1) * n];
                let raster = rasterize(&cam, frame, &mesh.faces, &RasterOptions::default());
                let rim = self.rims.rim(&cam, frame);
                let on_rim = boundary_vertices_on_rim(&cam, frame, &raster, &rim, &self.boundary);
                let segments = boundary_edges(&self.edges, &on_rim);
                let own = SilhouetteImage::signed_from_mask(&raster.mask());
                (on_rim, segments, own)
            })
            .collect();
        let (boundaries, rest): (Vec<_>, Vec<_>) =
            per_view.into_iter().map(|(b, e, m)| (b, (e, m))).unzip();
        let (segments, own): (Vec<_>, Vec<_>) = rest.into_iter().unzip();
        let sil_views: Vec<SilhouetteView<'_>> = views
            .iter()
            .zip(boundaries.iter().zip(&segments).zip(&own))
            .map(|(v, ((b, e), m))| SilhouetteView {
                camera: v.camera,
                frame: v.sample as u32,
                image: v.image,
                boundary: b,
                edges: e,
                model: Some(m),
            })
            .collect();
        Ok(SilhouetteStep::new(
            &sil_views,
            &positions,
            &normals,
            n,
            &self.options,
            device,
        )?)
    }
}
