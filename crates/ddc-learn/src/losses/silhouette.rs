//! The bi-directional multi-view silhouette loss (Eq. 8 of the paper, `eq:lossSil`).
//!
//! Per view `c` it has two sums, both in pixels of the distance image `D_c`:
//! * model → data: `Σ_{i ∈ B_c} ρ_{c,i} D̃_c(π_c(v_i))²`, boundary vertices pushed onto the
//!   image silhouette's edge, `D̃_c` the sub-pixel signed distance to it
//!   ([`SilhouetteImage::signed`], D_c shifted by half a pixel) sampled bilinearly;
//! * data → model: `Σ_p ‖π_c(v_p) − p‖²` over the points p of the edge next to every contour
//!   pixel (`D_c(p) = 0`), each pulling the boundary vertex whose projection is nearest.
//!
//! The half-pixel shift, the segments and the model's own offset ([`SilhouetteView::model`])
//! are deviations from the paper that matter at low resolution; see [`SilhouetteImage`] and
//! [`boundary_edges`]. Together they make the loss vanish when the model's silhouette equals
//! the image's, which the paper's form does not at 64–128² (tested as
//! `regression_silhouette_minimum_is_not_biased_inwards`).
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
use rayon::prelude::*;

/// One view's image silhouette, fixed for the whole training run.
///
/// The silhouette's edge runs *between* pixel centres: between a contour pixel (foreground,
/// with a background 4-neighbour) and that neighbour. The paper's D_c is zero on the contour
/// pixels themselves, half a pixel inside the edge, so minimising it shrinks the model by
/// half a pixel on every side; at the 64–128² silhouettes a 2-core machine trains on, limbs
/// are 3–6 pixels wide and that bias cost ~6 IoU points when a single frame was fitted (98.2
/// → 92.4 %). The loss therefore measures distances to the edge: [`Self::signed`] is zero
/// on it, and the data → model targets [`Self::contour`] are points on it.
#[derive(Debug, Clone)]
pub struct SilhouetteImage {
    /// `D_c`: distance in pixels to the nearest contour pixel ([`dt::contour_distance`]).
    pub distance: GrayImage,
    /// The sub-pixel signed distance to the silhouette's edge, `D_c − ½` outside the mask
    /// and `−(D_c + ½)` inside: −½ on a contour pixel, +½ on its background neighbour, so the
    /// bilinear sample vanishes on the edge between them. The model → data term samples its
    /// square; its gradient (outward everywhere, no crease on the contour) is the image
    /// normal of ρ.
    pub signed: GrayImage,
    /// Points on the silhouette's edge, pixel units: the midpoint between every contour
    /// pixel's centre and each of its background 4-neighbours' (the data → model targets).
    pub contour: Vec<Vec2>,
}

impl SilhouetteImage {
    /// From a foreground mask (the image silhouette of the view).
    pub fn from_mask(mask: &Mask) -> SilhouetteImage {
        Self::from_distance(mask, dt::contour_distance(mask))
    }

    /// From a foreground mask and its contour distance `D_c` ([`dt::contour_distance`] of
    /// the same mask, e.g. cached on disk); `mask` and `distance` must have the same size.
    pub fn from_distance(mask: &Mask, distance: GrayImage) -> SilhouetteImage {
        let signed = signed_from_distance(mask, distance.clone());
        let (w, h) = (mask.width as i64, mask.height as i64);
        let fg = |x: i64, y: i64| mask.data[(y * w + x) as usize];
        let mut contour = Vec::new();
        for (i, _) in (distance.data.iter().enumerate()).filter(|(_, &d)| d == 0.0) {
            let (x, y) = (i as i64 % w, i as i64 / w);
            for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                let (nx, ny) = (x + dx, y + dy);
                if (0..w).contains(&nx) && (0..h).contains(&ny) && !fg(nx, ny) {
                    contour.push(Vec2::new(
                        x as f32 + 0.5 + 0.5 * dx as f32,
                        y as f32 + 0.5 + 0.5 * dy as f32,
                    ));
                }
            }
        }
        SilhouetteImage {
            distance,
            signed,
            contour,
        }
    }

    /// Only [`Self::signed`] of a mask: what the model's own offset of a training step needs
    /// (no contour points, no second copy of the distance image).
    pub fn signed_from_mask(mask: &Mask) -> GrayImage {
        signed_from_distance(mask, dt::contour_distance(mask))
    }

    /// The outward image normal at `(x, y)`: the normalised central-difference gradient
    /// (step 1 pixel) of [`Self::signed`], `None` where it vanishes or is not finite.
    pub fn normal(&self, x: f32, y: f32) -> Option<Vec2> {
        let s = |x, y| sample_gray(&self.signed, x, y);
        let g = Vec2::new(s(x + 1.0, y) - s(x - 1.0, y), s(x, y + 1.0) - s(x, y - 1.0));
        (g.is_finite() && g.length() > 1e-6).then(|| g.normalize())
    }
}

/// [`SilhouetteImage::signed`] from `distance` (`D_c` of `mask`), in place.
fn signed_from_distance(mask: &Mask, mut distance: GrayImage) -> GrayImage {
    for (s, &fg) in distance.data.iter_mut().zip(&mask.data) {
        *s = if fg { -(*s + 0.5) } else { *s - 0.5 };
    }
    distance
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
    m2d_offset: Tensor<2>,
    d2m_rows: Tensor<1, Int>,
    d2m_rows_b: Tensor<1, Int>,
    d2m_t: Tensor<2>,
    d2m_target: Tensor<2>,
    /// ρ per model→data term, in order (views, then boundary list order).
    pub rho: Vec<f32>,
    /// Vertex (within its frame) of each model→data term.
    pub m2d_vertex: Vec<u32>,
    /// Vertex pulled by each contour point, in order (views, then contour order): the end
    /// of the nearest boundary segment nearer to the point.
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
    /// Mesh edges with both ends in `boundary` ([`boundary_edges`]): the projected model
    /// silhouette as segments. Each contour point pulls the nearest point of the nearest
    /// segment (its two ends, blended linearly), or the nearest boundary vertex when that is
    /// nearer or there are no segments. Empty: vertices only, as in the paper.
    pub edges: &'a [[u32; 2]],
    /// The model's own sub-pixel signed distance image (the [`SilhouetteImage::signed`] of
    /// the current model's raster mask, same size as `image`). With it each model → data
    /// term aims its vertex at the signed distance from the image's edge that the vertex
    /// has from the model's own edge, `ρ (D̃_c(π(v)) − D̃_model(π(v)))²`, instead of at the
    /// edge itself; `None`: at the edge, as in the paper.
    ///
    /// Why: the rim of a coarse mesh zigzags, and its inner vertices project up to a pixel
    /// inside the model's own silhouette; pulled onto the image's edge they inflate the
    /// model (the loss of a sphere at 40² was lowest 3 % too large). With the offset, a
    /// model whose silhouette equals the image's has no model → data loss and no gradient.
    pub model: Option<&'a GrayImage>,
}

/// The mesh edges `edges` (any order of ends) whose both ends are in `boundary` (sorted).
///
/// Why segments: with vertices alone, the data → model term is far from zero even when the
/// model's silhouette matches the image exactly — a contour point between two boundary
/// vertices is half a vertex spacing from either, which at 64² is ~0.75 px² per point
/// (553 px² over 5 views of a frame the template fits with IoU 1.0) — and its gradient
/// pulls every vertex towards the centroid of its points, inside a convex contour.
pub fn boundary_edges(edges: &[(u32, u32)], boundary: &[u32]) -> Vec<[u32; 2]> {
    let has = |i: u32| boundary.binary_search(&i).is_ok();
    edges
        .iter()
        .filter(|(a, b)| has(*a) && has(*b))
        .map(|&(a, b)| [a, b])
        .collect()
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
        for view in views {
            let img = view.image;
            if img.distance.size() != first
                || img.signed.size() != first
                || img.distance.data.len() != w * h
                || img.signed.data.len() != w * h
            {
                return Err(shape(
                    "distance image pixels",
                    w * h,
                    img.distance.data.len(),
                ));
            }
            let base = view.frame as usize * n_verts;
            if base + n_verts > positions.len() {
                return Err(LossError::Index {
                    what: "view frame",
                    index: view.frame as usize,
                    len: positions.len() / n_verts.max(1),
                });
            }
            dist.extend(
                img.signed
                    .data
                    .iter()
                    .map(|&d| if d.is_finite() { d } else { 0.0 }),
            );
            cams.push(view.camera.rescaled(first.0, first.1));
        }
        // The views' terms are independent: each view is matched on its own rayon task and
        // the lists are concatenated in view order (the same constants as a serial loop).
        let per_view: Vec<Terms> = views
            .par_iter()
            .zip(&cams)
            .enumerate()
            .map(|(v, (view, cam))| {
                let mut terms = Terms::default();
                let base = view.frame as usize * n_verts;
                if view.image.distance.data.iter().all(|d| d.is_finite()) {
                    terms.view(
                        v,
                        cam,
                        view,
                        &positions[base..base + n_verts],
                        &normals[base..base + n_verts],
                        n_verts,
                        opts,
                    )?;
                }
                Ok(terms)
            })
            .collect::<Result<_, LossError>>()?;
        let mut out = Terms::default();
        for t in per_view {
            out.append(t);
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
            m2d_offset: floats(out.offset, [q, 1], device),
            d2m_rows: ints(&out.d2m_rows, device),
            d2m_rows_b: ints(&out.d2m_rows_b, device),
            d2m_t: floats(out.d2m_t, [r, 1], device),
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
    /// `Σ_c Σ_{i ∈ B_c} ρ_{c,i} D̃_c(π_c(v_i))²`.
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
        ((d - step.m2d_offset.clone()).square() * step.m2d_rho.clone()).sum()
    };
    let data_to_model = if step.d2m_vertex.is_empty() {
        zero()
    } else {
        let (xa, xb) = (xy_of(step.d2m_rows.clone()), xy_of(step.d2m_rows_b.clone()));
        let t = step.d2m_t.clone();
        let xy = xa.clone() + (xb - xa) * t;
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
    offset: Vec<f32>,
    d2m_rows: Vec<u32>,
    d2m_rows_b: Vec<u32>,
    d2m_t: Vec<f32>,
    d2m_vertex: Vec<u32>,
    d2m_target: Vec<f32>,
}

impl Terms {
    /// Appends `other`'s lists after this one's.
    fn append(&mut self, mut other: Terms) {
        self.m2d_rows.append(&mut other.m2d_rows);
        self.m2d_layer.append(&mut other.m2d_layer);
        self.m2d_vertex.append(&mut other.m2d_vertex);
        self.rho.append(&mut other.rho);
        self.offset.append(&mut other.offset);
        self.d2m_rows.append(&mut other.d2m_rows);
        self.d2m_rows_b.append(&mut other.d2m_rows_b);
        self.d2m_t.append(&mut other.d2m_t);
        self.d2m_vertex.append(&mut other.d2m_vertex);
        self.d2m_target.append(&mut other.d2m_target);
    }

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
            let own = view.model.map_or(0.0, |m| sample_gray(m, p.uv.x, p.uv.y));
            self.offset.push(if own.is_finite() { own } else { 0.0 });
            cand.push((i, p.uv));
        }
        if cand.is_empty() {
            return Ok(());
        }
        let mut uv = vec![None; n];
        for &(i, p) in &cand {
            uv[i as usize] = Some(p);
        }
        let segments: Vec<([u32; 2], Vec2, Vec2)> = (view.edges.iter())
            .filter(|e| e.iter().all(|&i| (i as usize) < n))
            .filter_map(|&[a, b]| Some(([a, b], uv[a as usize]?, uv[b as usize]?)))
            .collect();
        // Brute force: |contour| · |B_c| is ~10⁶ at the paper's 350² DT.
        for &p in &view.image.contour {
            // (squared distance, end a, end b, t)
            let mut best = (f32::INFINITY, 0u32, 0u32, 0.0f32);
            for &(i, q) in &cand {
                let d = q.distance_squared(p);
                if d < best.0 {
                    best = (d, i, i, 0.0);
                }
            }
            for &([a, b], qa, qb) in &segments {
                let ab = qb - qa;
                let len2 = ab.length_squared();
                if len2 <= 1e-12 {
                    continue;
                }
                let t = ((p - qa).dot(ab) / len2).clamp(0.0, 1.0);
                let d = (qa + ab * t).distance_squared(p);
                if d < best.0 {
                    best = (d, a, b, t);
                }
            }
            let (_, a, b, t) = best;
            if best.0.is_finite() {
                self.d2m_rows.push((v * n) as u32 + a);
                self.d2m_rows_b.push((v * n) as u32 + b);
                self.d2m_t.push(t);
                self.d2m_vertex.push(if t <= 0.5 { a } else { b });
                self.d2m_target.extend([p.x, p.y]);
            }
        }
        Ok(())
    }
}
