//! Evaluation of the geometry on the splits (train/test/unseen-kind motion × train/test
//! camera; a capture without unseen-kind motions has four),
//! every `stride`-th frame, all cameras of the split:
//!
//! - **AMVIoU** in percent: the mean over frames and cameras of the IoU of the rendered model
//!   mask and the capture's foreground mask (paper Sec. 4.4.1). The `truth` row renders the
//!   ground-truth meshes (template faces) through the same cameras: the ceiling at the
//!   capture's resolution.
//! - **Gap ratio**: (truth − method) / (truth − skinning) of the split's AMVIoU
//!   ([`crate::rows::gap_ratio`]).
//! - **Texture MSE / SSIM / PSNR** against the captured images: the character's static
//!   texture rendered on the geometry (`ddc-render`, Lambertian SH shading) with the fitted
//!   lighting of stage `light` (training cameras: their own row; held-out cameras: the mean of
//!   the rows). `mse` is on the 0–255 scale over the union of the rendered and the image
//!   silhouette, `mse_inner` over their intersection (the texture without the outline's
//!   error); SSIM is over the whole image with the pixels outside the union set to black in
//!   both images; PSNR is the mean over views of `10 log10(255² / mse)`. The `truth` row
//!   shades the ground-truth meshes the same way. The texture metrics may be computed on a
//!   subset of the frames ([`EvalOptions::texture_every`]).
//! - **Geometry errors** against the studio's ground-truth meshes (`ddc_groundtruth`), where
//!   the capture has them, each with mean / p95 and the garment / body split
//!   ([`crate::geometry_error`]): the vertex error ([`crate::vertex_error`]), the symmetric
//!   point-to-surface distance ([`crate::p2s`]) and the acceleration error ([`crate::accel`],
//!   which also poses the frames before and after each evaluated frame). They depend only on
//!   the motion split; both camera rows of a motion split carry them. The `truth` row has
//!   none (0 by definition, reported as `None`).
//!
//! Methods ([`Method`]): `truth`, `skinning` (DQS alone), `eg` (EGNet, stage `eg`),
//! `eg+delta` (EGNet + DeltaNet, only with a stage-`delta` checkpoint), and the texture rows
//! on the finest learned geometry (`eg+delta`, or `eg` without a delta stage), laid out like
//! the paper's `tab:texture`: `static` (static texture, identity lighting), `static+light`
//! (static texture, fitted lighting: the texture numbers of that geometry's own row) and
//! `dynamic` (TexNet's texture of each frame and camera, unlit as trained; only with a `tex`
//! checkpoint). With an [`Oracle`] ([`evaluate_with`], `ddc eval
//! --oracle`) also the diagnostics `graph-fit` (the embedded graph fitted to each frame's
//! ground truth, [`crate::graph_fit`]) and `window-oracle` (EGNet trained supervised on the
//! training motions' fits, through the runtime like `eg`, [`crate::oracle`]).

use crate::accel::{accel_frames, AccelErrors};
use crate::error::EvalError;
use crate::geometry_error::{GarmentMask, GeometryError};
use crate::oracle::{Oracle, OracleRuns};
use crate::p2s::{P2sErrors, SampledSurface, P2S_SAMPLES};
use crate::rows::{fill_gap_ratios, EvalRow, EvalSplit, Lighting, Method};
use crate::texture::{split_lighting, texture_error};
use crate::vertex_error::VertexErrors;
use ddc_character::{Character, Skinning};
use ddc_core::glam::Vec3;
use ddc_core::pool::Pool;
use ddc_groundtruth::GroundTruth;
use ddc_render::metrics::iou;
use ddc_render::uvmaps::static_planar;
use ddc_render::{rasterize, RasterOptions, RgbImage, ShLighting};
use ddc_runtime::{GeometryRuntime, NetSource, RuntimeError, RuntimeOptions, TextureRuntime};
use ddc_train::capture::{Capture, FrameRef, LoadOptions, MotionSplit};
use ddc_train::pipeline::{
    latest_lighting, open_training_capture, run_capture_options, trained_texnet, trained_weights,
};
use ddc_train::run::RunDir;
use rayon::prelude::*;
use std::path::Path;

/// Frames evaluated in parallel before their sums are merged (bounds the per-frame samples
/// held at once).
const FRAMES_PER_BLOCK: usize = 32;

/// Sums of one method over a split.
#[derive(Debug, Clone, Default)]
struct Sums {
    iou: (f64, usize),
    mse: (f64, usize),
    mse_inner: (f64, usize),
    ssim: (f64, usize),
    psnr: (f64, usize),
    vertex: VertexErrors,
    p2s: P2sErrors,
    accel: AccelErrors,
}

impl Sums {
    /// Adds `other`'s frames after this one's.
    fn merge(&mut self, other: Sums) {
        for (a, b) in [
            (&mut self.iou, other.iou),
            (&mut self.mse, other.mse),
            (&mut self.mse_inner, other.mse_inner),
            (&mut self.ssim, other.ssim),
            (&mut self.psnr, other.psnr),
        ] {
            a.0 += b.0;
            a.1 += b.1;
        }
        self.vertex.merge(other.vertex);
        self.p2s.merge(other.p2s);
        self.accel.merge(other.accel);
    }

    fn mean(s: (f64, usize)) -> Option<f64> {
        (s.1 > 0).then(|| s.0 / s.1 as f64)
    }

    fn geometry(&self) -> GeometryErrors {
        GeometryErrors {
            vertex: self.vertex.finish(),
            p2s: self.p2s.finish(),
            accel: self.accel.finish(),
        }
    }
}

/// The geometry errors of one method on one motion split.
#[derive(Debug, Clone, Copy)]
struct GeometryErrors {
    vertex: Option<GeometryError>,
    p2s: Option<GeometryError>,
    accel: Option<GeometryError>,
}

/// The trained parts of a run, as far as they exist: the shipped methods as the runtime
/// evaluates them (plain weights, batch norm with its running statistics). One runtime
/// serves both `eg` and `eg+delta`: EGNet runs once per frame, and the `eg` row is the same
/// pass posed without DeltaNet's displacements. Frames are evaluated in parallel, each on a
/// runtime of a pool ([`Pool`]: a worker per concurrent frame; each poses whole windows, no
/// state between frames).
struct Trained<'w> {
    /// EGNet, with DeltaNet where the run has a delta stage; `None` without an `eg`
    /// checkpoint.
    runtimes: Option<Pool<'w, GeometryRuntime, RuntimeError>>,
    /// Whether the runtime holds DeltaNet (method `eg+delta`).
    has_delta: bool,
    lighting: Option<Vec<[f32; 27]>>,
    /// TexNet (stage `tex`, method `dynamic`); `None` without a `tex` checkpoint or a delta
    /// stage.
    texnets: Option<Pool<'w, TextureRuntime, RuntimeError>>,
}

/// What [`evaluate_options`] evaluates.
#[derive(Clone, Copy)]
pub struct EvalOptions<'a> {
    /// Every n-th frame of each split (≥ 1).
    pub every: usize,
    /// The texture metrics on every n-th of those frames (≥ 1): TexNet runs once per frame
    /// and camera, so the texture rows may be subsampled further.
    pub texture_every: usize,
    /// The diagnostics `graph-fit` and `window-oracle`, where given.
    pub oracle: Option<&'a Oracle>,
}

/// Evaluates every method the run has checkpoints for on every split the capture has.
pub fn evaluate(data: &Path, run: &RunDir, stride: usize) -> Result<Vec<EvalRow>, EvalError> {
    evaluate_with(data, run, stride, None)
}

/// [`evaluate`] of every `stride`-th frame, with the texture metrics on each of them and the
/// rows `graph-fit` and `window-oracle` of `oracle` where given ([`crate::oracle`]).
pub fn evaluate_with(
    data: &Path,
    run: &RunDir,
    stride: usize,
    oracle: Option<&Oracle>,
) -> Result<Vec<EvalRow>, EvalError> {
    evaluate_options(
        data,
        run,
        &EvalOptions {
            every: stride,
            texture_every: 1,
            oracle,
        },
    )
}

/// Evaluates every method the run has checkpoints for on every split the capture has, as
/// `options` say.
pub fn evaluate_options(
    data: &Path,
    run: &RunDir,
    options: &EvalOptions<'_>,
) -> Result<Vec<EvalRow>, EvalError> {
    let stride = options.every.max(1);
    let texture_every = options.texture_every.max(1);
    let oracle = options.oracle;
    let train = open_training_capture(data, run)?;
    let lighting = latest_lighting(run)?;
    let weights = trained_weights(&train, run)?;
    let character = match &weights {
        Some(w) => w.character.clone(),
        None => train.load_character(&ddc_character::load::LoadOptions::default())?,
    };
    // DeltaNet is trained with the fitted lighting: without it there is no delta stage.
    let deltanet = match (
        &lighting,
        weights.as_ref().and_then(|w| w.deltanet.as_ref()),
    ) {
        (Some(_), Some(d)) => Some(d),
        _ => None,
    };
    let normalise = run.config().inputs.normalise();
    let runtimes = weights.as_ref().map(|w| {
        let character = &character;
        Pool::new(move || {
            GeometryRuntime::new(
                character.clone(),
                NetSource::Weights(&w.egnet),
                deltanet.map(NetSource::Weights),
                RuntimeOptions {
                    normalise,
                    ..RuntimeOptions::default()
                },
            )
        })
    });
    let texnet = match (deltanet, trained_texnet(run)?, character.texture.as_ref()) {
        (Some(_), Some(w), Some(t)) => Some((static_planar(t, w.arch.size), w)),
        _ => None,
    };
    let texnets = texnet.as_ref().map(|(planar, w)| {
        let mesh = &character.mesh;
        Pool::new(move || TextureRuntime::new(mesh, planar.clone(), w))
    });
    let trained = Trained {
        runtimes,
        has_delta: deltanet.is_some(),
        lighting,
        texnets,
    };
    let oracle = oracle
        .map(|o| OracleRuns::new(o, &character, normalise))
        .transpose()?;
    let character = &character;
    let garment = GarmentMask::of_character(character)?;
    let texture = character.texture.as_ref().map(RgbImage::from_image);
    let mut rows = Vec::new();
    // Per motion split (train, test, unseen-kind): its ground truth, loaded by its first
    // camera split, and the geometry errors of each method (indexed as `Method::ALL`),
    // measured there.
    let mut ground_truth: [Option<Option<GroundTruth>>; 3] = [None, None, None];
    let mut geometry: [Option<Vec<GeometryErrors>>; 3] = [None, None, None];
    for split in EvalSplit::ALL {
        let options = LoadOptions {
            frames: split.motions,
            cameras: split.cameras,
            ..run_capture_options(run)
        };
        // A capture without held-out motions or cameras has no such cell; any other failure
        // to open a split is an error, not a missing row.
        let capture = match Capture::open(data, &options) {
            Ok(c) => c,
            Err(e) if e.is_no_such_split() => continue,
            Err(e) => return Err(e.into()),
        };
        if capture.frames().is_empty() || capture.cameras().is_empty() {
            continue;
        }
        let m = MotionSplit::ALL
            .iter()
            .position(|&x| x == split.motions)
            .unwrap_or(0);
        if ground_truth[m].is_none() {
            let names: Vec<&str> = capture.motions().iter().map(|m| m.name.as_str()).collect();
            ground_truth[m] = Some(GroundTruth::load(data, &names)?);
        }
        let lights = split_lighting(trained.lighting.as_deref(), &capture, split.cameras);
        let mut sums: Vec<Sums> = vec![Sums::default(); Method::ALL.len()];
        let ctx = SplitContext {
            capture: &capture,
            character,
            trained: &trained,
            texture: texture.as_ref(),
            lights: &lights,
            ground_truth: ground_truth[m].as_ref().and_then(Option::as_ref),
            garment: garment.as_ref(),
            measure_geometry: geometry[m].is_none(),
            oracle: oracle.as_ref(),
        };
        // Frames in parallel, a block at a time, merged in frame order.
        let frames: Vec<usize> = (0..capture.frames().len()).step_by(stride).collect();
        for (b, block) in frames.chunks(FRAMES_PER_BLOCK).enumerate() {
            let per_frame = block
                .par_iter()
                .enumerate()
                .map(|(i, &f)| {
                    let mut s = vec![Sums::default(); Method::ALL.len()];
                    let textured = (b * FRAMES_PER_BLOCK + i).is_multiple_of(texture_every);
                    ctx.frame(f, textured, &mut s)?;
                    Ok(s)
                })
                .collect::<Result<Vec<_>, EvalError>>()?;
            for frame in per_frame {
                for (total, s) in sums.iter_mut().zip(frame) {
                    total.merge(s);
                }
            }
        }
        let errs = geometry[m].get_or_insert_with(|| sums.iter().map(Sums::geometry).collect());
        for method in Method::ALL {
            let (s, e) = (&sums[method.index()], errs[method.index()]);
            let row = EvalRow {
                method,
                split,
                amviou: Sums::mean(s.iou).map(|x| 100.0 * x),
                gap_ratio: None,
                mse: Sums::mean(s.mse),
                mse_inner: Sums::mean(s.mse_inner),
                ssim: Sums::mean(s.ssim),
                psnr: Sums::mean(s.psnr),
                vertex_err_mm: e.vertex,
                p2s_mm: e.p2s,
                accel_err_mm: e.accel,
                views: s.iou.1.max(s.mse.1),
            };
            if row.views > 0 {
                rows.push(row);
            }
        }
    }
    fill_gap_ratios(&mut rows);
    Ok(rows)
}

/// The posed geometry `[N]` of each method that has its own, in a fixed method order.
pub(crate) type Geometries = Vec<(Method, Vec<Vec3>)>;

/// What evaluating the frames of one split needs.
struct SplitContext<'a> {
    capture: &'a Capture,
    character: &'a Character,
    trained: &'a Trained<'a>,
    texture: Option<&'a RgbImage>,
    lights: &'a Option<Vec<ShLighting>>,
    ground_truth: Option<&'a GroundTruth>,
    garment: Option<&'a GarmentMask>,
    /// Whether this split measures the geometry errors (the first camera split of a motion
    /// split).
    measure_geometry: bool,
    /// The `graph-fit` and `window-oracle` methods, where asked for.
    oracle: Option<&'a OracleRuns<'a>>,
}

impl SplitContext<'_> {
    /// The geometry of every posed method at frame `f` (index into `Capture::frames`), from
    /// the frame's motion window as training builds it (`Capture::window`: reaching into the
    /// previous motion of a continuous performance, first-frame padding otherwise).
    fn geometry(&self, f: usize) -> Result<Geometries, EvalError> {
        let window = self.capture.window(f)?;
        let row = window.dofs.len() - 1;
        let r = self.capture.frames()[f];
        let mut out = vec![(
            Method::Skinning,
            self.character.pose(&window.dofs[row], Skinning::Dqs)?,
        )];
        if let Some(runtimes) = &self.trained.runtimes {
            let has_delta = self.trained.has_delta;
            let posed = runtimes.with(|rt| -> Result<_, RuntimeError> {
                let fine = rt.frame(&window.dofs, row)?.to_vec();
                let mut coarse = Vec::new();
                if has_delta {
                    rt.coarse_vertices_into(&mut coarse)?;
                }
                Ok((fine, coarse))
            })??;
            if has_delta {
                out.push((Method::Eg, posed.1));
                out.push((Method::EgDelta, posed.0));
            } else {
                out.push((Method::Eg, posed.0));
            }
        }
        if let Some(oracle) = self.oracle {
            let name = &self.capture.motions()[r.motion].name;
            oracle.push(
                name,
                r.frame_id,
                self.truth(&r)?,
                &window.dofs,
                row,
                &mut out,
            )?;
        }
        Ok(out)
    }

    /// The ground-truth vertices `[N]` of frame `r`, where the capture has them.
    fn truth(&self, r: &FrameRef) -> Result<Option<&[Vec3]>, EvalError> {
        let Some(gt) = self.ground_truth else {
            return Ok(None);
        };
        let name = &self.capture.motions()[r.motion].name;
        let Some(truth) = gt.positions(name, r.frame_id) else {
            return Ok(None);
        };
        let n = self.character.mesh.vertex_count();
        if truth.len() != n {
            return Err(EvalError::VertexCount {
                truth: truth.len(),
                predicted: n,
            });
        }
        Ok(Some(truth))
    }

    /// The unit vertex normals of `eg+delta`'s V_fi at each frame of frame `f`'s motion
    /// window (oldest first; the current frame's V_fi is `current`): TexNet's normal maps.
    fn window_normals(&self, f: usize, current: &[Vec3]) -> Result<Vec<Vec<Vec3>>, EvalError> {
        let window = self.capture.window(f)?;
        let mesh = &self.character.mesh;
        let mut out = Vec::with_capacity(window.frames.len());
        for &w in &window.frames {
            if w == f {
                out.push(mesh.vertex_normals(current));
                continue;
            }
            // Only eg+delta's V_fi: the other methods (and the oracle's fits) are not needed.
            let runtimes = self
                .trained
                .runtimes
                .as_ref()
                .ok_or_else(|| EvalError::Invalid("TexNet without eg+delta geometry".into()))?;
            let earlier = self.capture.window(w)?;
            let row = earlier.dofs.len() - 1;
            let normals = runtimes
                .with(|rt| rt.frame(&earlier.dofs, row).map(|v| mesh.vertex_normals(v)))??;
            out.push(normals);
        }
        Ok(out)
    }

    /// Adds frame `f` (every camera) to the sums, indexed as [`Method::ALL`]; the texture
    /// rows only when `textured`.
    fn frame(&self, f: usize, textured: bool, sums: &mut [Sums]) -> Result<(), EvalError> {
        let character = self.character;
        let r = self.capture.frames()[f];
        let geometry = self.geometry(f)?;
        let truth = self.truth(&r)?;
        if let (true, Some(truth)) = (self.measure_geometry, truth) {
            self.geometry_errors(f, &geometry, truth, sums)?;
        }
        let shapes: Vec<(Method, &[Vec3])> = (truth.map(|t| (Method::Truth, t)).into_iter())
            .chain(geometry.iter().map(|(m, v)| (*m, v.as_slice())))
            .collect();
        let identity = ShLighting::identity();
        let finest = if self.trained.has_delta {
            Method::EgDelta
        } else {
            Method::Eg
        };
        let texnets = self.trained.texnets.as_ref();
        let dynamic = match geometry.iter().find(|(m, _)| *m == Method::EgDelta) {
            Some((_, fine)) if textured && texnets.is_some() && self.texture.is_some() => {
                Some((fine.as_slice(), self.window_normals(f, fine)?))
            }
            _ => None,
        };
        for c in 0..self.capture.cameras().len() {
            let view = self.capture.view(c, f)?;
            let camera = &self.capture.cameras()[c].camera;
            let fitted = self.lights.as_ref().map(|l| &l[c]);
            for &(method, verts) in &shapes {
                let raster = rasterize(
                    camera,
                    verts,
                    &character.mesh.faces,
                    &RasterOptions::default(),
                );
                let value = iou(&raster.mask(), &view.mask)?;
                let s = &mut sums[method.index()];
                s.iou.0 += value;
                s.iou.1 += 1;
                let Some(texture) = self.texture else {
                    continue;
                };
                if !textured {
                    continue;
                }
                // The fitted-light scores of this geometry and view: `static+light` is the
                // finest geometry's own row, so it reuses them instead of shading again.
                let mut fitted_scores = None;
                for &(row, lighting) in method.shadings(method == finest) {
                    let dynamic_texture;
                    let (light, texture) = match lighting {
                        Lighting::Fitted => (fitted, texture),
                        Lighting::Identity => (Some(&identity), texture),
                        Lighting::Dynamic => {
                            let (Some((fine, normals)), Some(texnets)) = (&dynamic, texnets) else {
                                continue;
                            };
                            let refs: Vec<&[Vec3]> = normals.iter().map(Vec::as_slice).collect();
                            dynamic_texture = texnets
                                .with(|rt| rt.texture_image(&refs, fine, camera.center()))??;
                            (Some(&identity), &dynamic_texture)
                        }
                    };
                    let Some(light) = light else { continue };
                    let t = match (lighting, fitted_scores) {
                        (Lighting::Fitted, Some(t)) => t,
                        _ => {
                            let t = texture_error(
                                camera, character, verts, &raster, texture, light, &view,
                            )?;
                            if lighting == Lighting::Fitted {
                                fitted_scores = Some(t);
                            }
                            t
                        }
                    };
                    let sum = &mut sums[row.index()];
                    sum.mse.0 += t.mse;
                    sum.mse.1 += 1;
                    if let Some(m) = t.mse_inner {
                        sum.mse_inner.0 += m;
                        sum.mse_inner.1 += 1;
                    }
                    sum.ssim.0 += t.ssim;
                    sum.ssim.1 += 1;
                    if let Some(p) = t.psnr {
                        sum.psnr.0 += p;
                        sum.psnr.1 += 1;
                    }
                }
            }
        }
        Ok(())
    }

    /// The vertex, point-to-surface and (where frame `f` has both neighbours in its motion)
    /// acceleration errors of `geometry` against `truth: [N]`.
    fn geometry_errors(
        &self,
        f: usize,
        geometry: &Geometries,
        truth: &[Vec3],
        sums: &mut [Sums],
    ) -> Result<(), EvalError> {
        let faces = &self.character.mesh.faces;
        let vertex_garment = self.garment.map(|g| g.vertices.as_slice());
        let face_garment = self.garment.map(|g| g.faces.as_slice());
        let truth_surface = SampledSurface::new(truth, faces, P2S_SAMPLES);
        for (method, verts) in geometry {
            let s = &mut sums[method.index()];
            s.vertex.push(verts, truth, vertex_garment)?;
            let surface = SampledSurface::new(verts, faces, P2S_SAMPLES);
            s.p2s.push(&surface, &truth_surface, face_garment)?;
        }
        let frames = self.capture.frames();
        let Some([before, _, after]) = accel_frames(frames, f) else {
            return Ok(());
        };
        let (Some(truth_before), Some(truth_after)) =
            (self.truth(&frames[before])?, self.truth(&frames[after])?)
        else {
            return Ok(());
        };
        let prev = self.geometry(before)?;
        let next = self.geometry(after)?;
        for ((p, x), n) in prev.iter().zip(geometry).zip(&next) {
            if p.0 != x.0 || n.0 != x.0 {
                return Err(EvalError::Invalid(format!(
                    "frame {f}: methods {:?}, {:?}, {:?} of consecutive frames differ",
                    p.0, x.0, n.0
                )));
            }
            sums[x.0.index()].accel.push(
                [&p.1, &x.1, &n.1],
                [truth_before, truth, truth_after],
                vertex_garment,
            )?;
        }
        Ok(())
    }
}
