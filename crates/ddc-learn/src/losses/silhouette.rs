//! The bi-directional multi-view silhouette loss (Eq. 8 of the paper, `eq:lossSil`).
//!
//! Per view `c` it has two sums, both in pixels of the distance image `D_c`:
//! * model → data: `Σ_{i ∈ B_c} ρ_{c,i} D_c(π_c(v_i))²`, boundary vertices pushed onto the
//!   image contour, `D_c` sampled bilinearly at the projected vertex;
//! * data → model: `Σ_{p : D_c(p) = 0} ‖π_c(v_p) − p‖²`, every contour pixel pulling the
//!   boundary vertex whose projection is nearest to it.
//!
//! The discrete choices (boundary set, ρ, nearest vertex) are made in plain Rust from the
//! current geometry by [`SilhouetteStep::new`] and are constants of the step, as the paper's
//! visibility is; only the projections π_c(v) are differentiable.

use super::{floats, ints, shape, LossError};
use crate::shading::{sample_bilinear, ViewCameras};
use burn::tensor::{Device, Int, Tensor};
use ddc_core::glam::{Vec2, Vec3};
use ddc_core::Camera;
use ddc_render::texture::sample_gray;
use ddc_render::{dt, project_with_jacobian, GrayImage, Mask};

/// One view's image silhouette, fixed for the whole training run.
#[derive(Debug, Clone)]
pub struct SilhouetteImage {
    /// `D_c`: distance in pixels to the nearest contour pixel ([`dt::contour_distance`]).
    pub distance: GrayImage,
    /// `D_c` with the sign of the outside: `+D` outside the mask, `−D` inside. Its gradient
    /// points out of the silhouette everywhere, including across the contour, which is what
    /// the image normal of ρ needs (the unsigned `D_c` has a crease on the contour).
    pub signed: GrayImage,
    /// Centres of the contour pixels `{p : D_c(p) = 0}`, pixel units.
    pub contour: Vec<Vec2>,
}

impl SilhouetteImage {
    /// From a foreground mask (the image silhouette of the view).
    pub fn from_mask(mask: &Mask) -> SilhouetteImage {
        let distance = dt::contour_distance(mask);
        let mut signed = distance.clone();
        for (s, &fg) in signed.data.iter_mut().zip(&mask.data) {
            if fg {
                *s = -*s;
            }
        }
        let w = mask.width as usize;
        let contour = (distance.data.iter().enumerate())
            .filter(|(_, &d)| d == 0.0)
            .map(|(i, _)| Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5))
            .collect();
        SilhouetteImage {
            distance,
            signed,
            contour,
        }
    }

    /// The outward image normal at `(x, y)`: the normalised central-difference gradient
    /// (step 1 pixel) of [`Self::signed`], `None` where it vanishes or is not finite.
    pub fn normal(&self, x: f32, y: f32) -> Option<Vec2> {
        let s = |x, y| sample_gray(&self.signed, x, y);
        let g = Vec2::new(s(x + 1.0, y) - s(x - 1.0, y), s(x, y + 1.0) - s(x, y - 1.0));
        (g.is_finite() && g.length() > 1e-6).then(|| g.normalize())
    }
}

/// Options of [`SilhouetteStep::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SilhouetteOptions {
    /// ρ_{c,i} = 1 when the cosine between the image normal and the model normal is at least
    /// this, else 0 (default 0: normals within 90°). ρ is also 1 when either normal is
    /// undefined (no evidence against the match).
    pub min_cos: f32,
}

impl Default for SilhouetteOptions {
    fn default() -> Self {
        SilhouetteOptions { min_cos: 0.0 }
    }
}

/// The constants of one step of the silhouette loss for `V` views.
#[derive(Debug, Clone)]
pub struct SilhouetteStep {
    cameras: ViewCameras,
    n_verts: usize,
    width: usize,
    height: usize,
    distance: Tensor<2>,
    m2d_rows: Tensor<1, Int>,
    m2d_layer: Tensor<1, Int>,
    m2d_rho: Tensor<2>,
    d2m_rows: Tensor<1, Int>,
    d2m_target: Tensor<2>,
    /// ρ per model→data term, in order (views, then boundary list order).
    pub rho: Vec<f32>,
    /// Vertex (within its frame) of each model→data term.
    pub m2d_vertex: Vec<u32>,
    /// Vertex pulled by each contour pixel, in order (views, then contour order).
    pub d2m_vertex: Vec<u32>,
}

/// The inputs of [`SilhouetteStep::new`] for one view.
#[derive(Debug, Clone, Copy)]
pub struct SilhouetteView<'a> {
    /// The view's camera at any resolution; it is rescaled to the distance image's size.
    pub camera: &'a Camera,
    /// The frame of the vertex batch this view shows.
    pub frame: u32,
    /// The image silhouette.
    pub image: &'a SilhouetteImage,
    /// `B_c`: boundary vertices of the current model in this view
    /// ([`ddc_render::boundary_vertices`]).
    pub boundary: &'a [u32],
}

impl SilhouetteStep {
    /// Makes the step's constants from the current (detached) geometry: `positions: [B · N]`
    /// world points and `normals: [B · N]` unit vertex normals of `B` frames of `N` vertices.
    ///
    /// ρ_{c,i} compares the image normal ([`SilhouetteImage::normal`] at the projected vertex)
    /// with the model normal, the vertex normal pushed through the projection's Jacobian
    /// (its 2-D direction in the image, outward for a silhouette vertex). Views whose image
    /// has no contour (empty or full mask) contribute no terms.
    pub fn new(
        views: &[SilhouetteView<'_>],
        positions: &[Vec3],
        normals: &[Vec3],
        n_verts: usize,
        opts: &SilhouetteOptions,
        device: &Device,
    ) -> Result<SilhouetteStep, LossError> {
        let first = views
            .first()
            .map(|v| v.image.distance.size())
            .unwrap_or((1, 1));
        let (w, h) = (first.0 as usize, first.1 as usize);
        if normals.len() != positions.len() {
            return Err(shape("vertex normals", positions.len(), normals.len()));
        }
        let mut cams = Vec::with_capacity(views.len());
        let mut dist = Vec::with_capacity(views.len() * w * h);
        let mut out = Terms::default();
        for (v, view) in views.iter().enumerate() {
            let img = view.image;
            if img.distance.size() != first || img.signed.size() != first {
                return Err(shape(
                    "distance image pixels",
                    w * h,
                    img.distance.data.len(),
                ));
            }
            if img.distance.data.len() != w * h || img.signed.data.len() != w * h {
                return Err(shape(
                    "distance image pixels",
                    w * h,
                    img.distance.data.len(),
                ));
            }
            let cam = view.camera.rescaled(first.0, first.1);
            let base = view.frame as usize * n_verts;
            if base + n_verts > positions.len() {
                return Err(LossError::Index {
                    what: "view frame",
                    index: view.frame as usize,
                    len: positions.len() / n_verts.max(1),
                });
            }
            let contour_ok = img.distance.data.iter().all(|d| d.is_finite());
            dist.extend(
                img.distance
                    .data
                    .iter()
                    .map(|&d| if d.is_finite() { d } else { 0.0 }),
            );
            if contour_ok {
                out.view(
                    v,
                    &cam,
                    view,
                    &positions[base..base + n_verts],
                    &normals[base..base + n_verts],
                    n_verts,
                    opts,
                )?;
            }
            cams.push(cam);
        }
        let frames: Vec<u32> = views.iter().map(|v| v.frame).collect();
        let cameras = ViewCameras::new(&cams, &frames, device)?;
        let (q, r) = (out.m2d_rows.len(), out.d2m_rows.len());
        Ok(SilhouetteStep {
            cameras,
            n_verts,
            width: w,
            height: h,
            distance: floats(dist, [views.len() * w * h, 1], device),
            m2d_rows: ints(&out.m2d_rows, device),
            m2d_layer: ints(&out.m2d_layer, device),
            m2d_rho: floats(out.rho.clone(), [q, 1], device),
            d2m_rows: ints(&out.d2m_rows, device),
            d2m_target: floats(out.d2m_target, [r, 2], device),
            rho: out.rho,
            m2d_vertex: out.m2d_vertex,
            d2m_vertex: out.d2m_vertex,
        })
    }

    /// Number of model → data terms (boundary vertices over all views).
    pub fn model_to_data_count(&self) -> usize {
        self.rho.len()
    }

    /// Number of data → model terms (contour pixels over all views with a boundary).
    pub fn data_to_model_count(&self) -> usize {
        self.d2m_vertex.len()
    }
}

/// The two halves of the silhouette loss, scalars `[1]` in squared pixels.
#[derive(Debug, Clone)]
pub struct SilhouetteLoss {
    /// `Σ_c Σ_{i ∈ B_c} ρ_{c,i} D_c(π_c(v_i))²`.
    pub model_to_data: Tensor<1>,
    /// `Σ_c Σ_p ‖π_c(v_p) − p‖²`.
    pub data_to_model: Tensor<1>,
}

impl SilhouetteLoss {
    /// The sum of both halves (the paper weighs them equally).
    pub fn total(&self) -> Tensor<1> {
        self.model_to_data.clone() + self.data_to_model.clone()
    }
}

/// The silhouette loss of `verts: [B, N, 3]` for the constants of `step`.
///
/// An empty half is a zero that stays attached to `verts` (so `backward` never fails on it).
pub fn silhouette_loss(
    verts: Tensor<3>,
    step: &SilhouetteStep,
) -> Result<SilhouetteLoss, LossError> {
    let [b, n, _] = verts.dims();
    if b < step.cameras.frame_count() {
        return Err(shape("vertex frames", step.cameras.frame_count(), b));
    }
    if n != step.n_verts {
        return Err(shape("vertices per frame", step.n_verts, n));
    }
    let zero = || verts.clone().sum() * 0.0;
    let proj = step.cameras.project(verts.clone());
    let v = proj.dims()[0];
    let flat = proj.reshape([v * n, 3]);
    let xy_of = |rows: Tensor<1, Int>| {
        let g = flat.clone().select(0, rows);
        let k = g.dims()[0];
        g.slice([0..k, 0..2])
    };
    let model_to_data = if step.rho.is_empty() {
        zero()
    } else {
        let xy = xy_of(step.m2d_rows.clone());
        let d = sample_bilinear(
            step.distance.clone(),
            step.width,
            step.height,
            step.m2d_layer.clone(),
            xy,
        );
        (d.square() * step.m2d_rho.clone()).sum()
    };
    let data_to_model = if step.d2m_vertex.is_empty() {
        zero()
    } else {
        let xy = xy_of(step.d2m_rows.clone());
        (xy - step.d2m_target.clone()).square().sum()
    };
    Ok(SilhouetteLoss {
        model_to_data,
        data_to_model,
    })
}

/// The plain-Rust lists the step's tensors are made of.
#[derive(Default)]
struct Terms {
    m2d_rows: Vec<u32>,
    m2d_layer: Vec<u32>,
    m2d_vertex: Vec<u32>,
    rho: Vec<f32>,
    d2m_rows: Vec<u32>,
    d2m_vertex: Vec<u32>,
    d2m_target: Vec<f32>,
}

impl Terms {
    /// Adds view `v`'s terms; `pos`, `nrm` are the view's frame (`[N]`).
    #[allow(clippy::too_many_arguments)]
    fn view(
        &mut self,
        v: usize,
        cam: &Camera,
        view: &SilhouetteView<'_>,
        pos: &[Vec3],
        nrm: &[Vec3],
        n: usize,
        opts: &SilhouetteOptions,
    ) -> Result<(), LossError> {
        let mut cand: Vec<(u32, Vec2)> = Vec::with_capacity(view.boundary.len());
        for &i in view.boundary {
            if i as usize >= n {
                return Err(LossError::Index {
                    what: "boundary vertex",
                    index: i as usize,
                    len: n,
                });
            }
            let Some(p) = project_with_jacobian(cam, pos[i as usize]) else {
                continue;
            };
            let nm = nrm[i as usize];
            let model = Vec2::new(p.jacobian[0].dot(nm), p.jacobian[1].dot(nm));
            let rho = match (view.image.normal(p.uv.x, p.uv.y), model.try_normalize()) {
                (Some(a), Some(b)) if a.dot(b) < opts.min_cos => 0.0,
                _ => 1.0,
            };
            self.m2d_rows.push((v * n) as u32 + i);
            self.m2d_layer.push(v as u32);
            self.m2d_vertex.push(i);
            self.rho.push(rho);
            cand.push((i, p.uv));
        }
        if cand.is_empty() {
            return Ok(());
        }
        // Brute-force nearest neighbour: |contour| · |B_c| is ~10⁶ at the paper's 350² DT.
        for &p in &view.image.contour {
            let best = cand
                .iter()
                .min_by(|a, b| a.1.distance_squared(p).total_cmp(&b.1.distance_squared(p)))
                .map(|c| c.0);
            if let Some(i) = best {
                self.d2m_rows.push((v * n) as u32 + i);
                self.d2m_vertex.push(i);
                self.d2m_target.extend([p.x, p.y]);
            }
        }
        Ok(())
    }
}
