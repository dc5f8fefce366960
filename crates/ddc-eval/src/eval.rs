//! Evaluation of the geometry on the four splits (train/test motion × train/test camera),
//! every `stride`-th frame, all cameras of the split:
//!
//! - **AMVIoU** in percent: the mean over frames and cameras of the IoU of the rendered model
//!   mask and the capture's foreground mask (paper Sec. 4.4.1).
//! - **Static-texture MSE / SSIM** against the captured images: the character's static
//!   texture rendered on the geometry (`ddc-render`, Lambertian SH shading) with the fitted
//!   lighting of stage `light` (training cameras: their own row; held-out cameras: the mean of
//!   the rows). MSE is on the 0–255 scale over the union of the rendered and the image
//!   silhouette; SSIM is over the whole image with the pixels outside that union set to black
//!   in both images.
//! - **Vertex error** in mm (mean and 95th percentile over frames × vertices) against the
//!   studio's ground-truth meshes (`ddc_groundtruth`, [`crate::vertex_error`]), where the
//!   capture has them. It
//!   depends only on the motion split; both camera rows of a motion split carry it.
//!
//! Methods: `skinning` (DQS alone), `eg` (EGNet, stage `eg`), `eg+delta` (EGNet + DeltaNet,
//! only with a stage-`delta` checkpoint), and `static` (the static texture on the `eg`
//! geometry with identity lighting: the baseline the fitted lighting must beat; only texture
//! metrics).

use crate::error::EvalError;
use crate::vertex_error::{VertexError, VertexErrors};
use ddc_character::{Character, Skinning};
use ddc_core::glam::Vec3;
use ddc_core::Camera;
use ddc_groundtruth::GroundTruth;
use ddc_render::metrics::{iou, mse, ssim};
use ddc_render::{
    rasterize, shade, Albedo, Mask, RasterOptions, RgbImage, ShLighting, ShadeOptions, Surface,
};
use ddc_runtime::{GeometryRuntime, NetSource, RuntimeOptions};
use ddc_train::capture::{Capture, LoadOptions, Split, View};
use ddc_train::pipeline::{latest_lighting, open_training_capture, trained_weights};
use ddc_train::run::RunDir;
use std::cell::RefCell;
use std::path::Path;

/// Which geometry (and shading) is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The template posed by DQS alone.
    Skinning,
    /// EGNet's embedded deformation, then DQS (stage `eg`).
    Eg,
    /// EGNet and DeltaNet's per-vertex displacements (stage `delta`).
    EgDelta,
    /// The static texture on the `eg` geometry with identity lighting (texture metrics only).
    Static,
}

impl Method {
    /// All methods, in table order.
    pub const ALL: [Method; 4] = [
        Method::Skinning,
        Method::Eg,
        Method::EgDelta,
        Method::Static,
    ];

    /// The method's name in the table: `skinning`, `eg`, `eg+delta`, `static`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Skinning => "skinning",
            Method::Eg => "eg",
            Method::EgDelta => "eg+delta",
            Method::Static => "static",
        }
    }
}

/// One cell of the split table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalSplit {
    /// Training or held-out motions.
    pub motions: Split,
    /// Training or held-out cameras.
    pub cameras: Split,
}

impl EvalSplit {
    /// All four cells, train/train first.
    pub const ALL: [EvalSplit; 4] = [
        EvalSplit {
            motions: Split::Train,
            cameras: Split::Train,
        },
        EvalSplit {
            motions: Split::Train,
            cameras: Split::Test,
        },
        EvalSplit {
            motions: Split::Test,
            cameras: Split::Train,
        },
        EvalSplit {
            motions: Split::Test,
            cameras: Split::Test,
        },
    ];

    /// `train-motion/test-camera` etc.
    pub fn name(&self) -> String {
        let s = |x: Split| if x == Split::Train { "train" } else { "test" };
        format!("{}-motion/{}-camera", s(self.motions), s(self.cameras))
    }
}

/// One row of the evaluation table; `None` where a value does not apply.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalRow {
    /// The method evaluated.
    pub method: Method,
    /// The split it was evaluated on.
    pub split: EvalSplit,
    /// AMVIoU in percent.
    pub amviou: Option<f64>,
    /// Static-texture MSE (0–255 scale, union of silhouettes).
    pub mse: Option<f64>,
    /// Static-texture SSIM.
    pub ssim: Option<f64>,
    /// Vertex error against the ground truth, mm.
    pub vertex_err_mm: Option<VertexError>,
    /// Frames × cameras evaluated.
    pub views: usize,
}

/// Sums of one method over a split.
#[derive(Debug, Clone, Default)]
struct Sums {
    iou: (f64, usize),
    mse: (f64, usize),
    ssim: (f64, usize),
    vertex: VertexErrors,
}

impl Sums {
    fn mean(s: (f64, usize)) -> Option<f64> {
        (s.1 > 0).then(|| s.0 / s.1 as f64)
    }
}

/// The trained parts of a run, as far as they exist: the shipped methods as the runtime
/// evaluates them (plain weights, batch norm with its running statistics). One runtime
/// serves both `eg` and `eg+delta`: EGNet runs once per frame, and the `eg` row is the same
/// pass posed without DeltaNet's displacements.
struct Trained {
    /// EGNet, with DeltaNet where the run has a delta stage.
    runtime: Option<RefCell<GeometryRuntime>>,
    /// Whether the runtime holds DeltaNet (method `eg+delta`).
    has_delta: bool,
    lighting: Option<Vec<[f32; 27]>>,
}

/// Evaluates every method the run has checkpoints for on every split the capture has.
pub fn evaluate(data: &Path, run: &RunDir, stride: usize) -> Result<Vec<EvalRow>, EvalError> {
    let stride = stride.max(1);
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
    let runtime = match &weights {
        Some(w) => Some(RefCell::new(GeometryRuntime::new(
            character.clone(),
            NetSource::Weights(&w.egnet),
            deltanet.map(NetSource::Weights),
            RuntimeOptions::default(),
        )?)),
        None => None,
    };
    let trained = Trained {
        runtime,
        has_delta: deltanet.is_some(),
        lighting,
    };
    let character = &character;
    let texture = character.texture.as_ref().map(float_texture);
    let mut rows = Vec::new();
    // Vertex errors of each motion split, filled by its first camera split.
    let mut vertex: [Option<[Option<VertexError>; 4]>; 2] = [None, None];
    for split in EvalSplit::ALL {
        let options = LoadOptions {
            frames: split.motions,
            cameras: split.cameras,
            resolution: Some(run.config().data.resolution),
            cache_dir: Some(run.cache_dir()),
            ..LoadOptions::default()
        };
        // A capture without held-out motions or cameras has no such cell.
        let Ok(capture) = Capture::open(data, &options) else {
            continue;
        };
        if capture.frames().is_empty() || capture.cameras().is_empty() {
            continue;
        }
        let m = usize::from(split.motions == Split::Test);
        let ground_truth = match vertex[m] {
            Some(_) => None,
            None => {
                let names: Vec<&str> = capture.motions().iter().map(|m| m.name.as_str()).collect();
                GroundTruth::load(data, &names)?
            }
        };
        let lights = split_lighting(trained.lighting.as_deref(), &capture, split.cameras);
        let mut sums: [Sums; 4] = Default::default();
        let ctx = SplitContext {
            capture: &capture,
            character,
            trained: &trained,
            texture: texture.as_ref(),
            lights: &lights,
            ground_truth: ground_truth.as_ref(),
        };
        for f in (0..capture.frames().len()).step_by(stride) {
            ctx.frame(f, &mut sums)?;
        }
        let errs =
            *vertex[m].get_or_insert_with(|| std::array::from_fn(|i| sums[i].vertex.finish()));
        for (i, method) in Method::ALL.into_iter().enumerate() {
            let s = &sums[i];
            let row = EvalRow {
                method,
                split,
                amviou: Sums::mean(s.iou).map(|x| 100.0 * x),
                mse: Sums::mean(s.mse),
                ssim: Sums::mean(s.ssim),
                vertex_err_mm: errs[i],
                views: s.iou.1.max(s.mse.1),
            };
            if row.views > 0 {
                rows.push(row);
            }
        }
    }
    Ok(rows)
}

/// The lighting of each camera of an evaluation capture: training cameras their fitted row
/// (the evaluation capture lists them in the training capture's order), held-out cameras the
/// mean of all rows. `None` without a fitted table.
fn split_lighting(
    table: Option<&[[f32; 27]]>,
    capture: &Capture,
    cameras: Split,
) -> Option<Vec<ShLighting>> {
    let table = table.filter(|t| !t.is_empty())?;
    let n = capture.cameras().len();
    if cameras == Split::Train && table.len() == n {
        return Some(table.iter().map(ShLighting::from_flat).collect());
    }
    let mut mean = [0.0f32; 27];
    for row in table {
        for (m, v) in mean.iter_mut().zip(row) {
            *m += v / table.len() as f32;
        }
    }
    Some(vec![ShLighting::from_flat(&mean); n])
}

fn float_texture(t: &image::RgbImage) -> RgbImage {
    ddc_render::Image {
        width: t.width(),
        height: t.height(),
        data: t.pixels().map(|p| p.0.map(|c| c as f32 / 255.0)).collect(),
    }
}

/// What evaluating the frames of one split needs.
struct SplitContext<'a> {
    capture: &'a Capture,
    character: &'a Character,
    trained: &'a Trained,
    texture: Option<&'a RgbImage>,
    lights: &'a Option<Vec<ShLighting>>,
    ground_truth: Option<&'a GroundTruth>,
}

impl SplitContext<'_> {
    /// Adds frame `f` (every camera) to the sums, indexed as [`Method::ALL`].
    fn frame(&self, f: usize, sums: &mut [Sums; 4]) -> Result<(), EvalError> {
        let character = self.character;
        let r = self.capture.frames()[f];
        let motion = &self.capture.motions()[r.motion].motion.frames;
        let dofs = motion.get(r.row).ok_or_else(|| {
            EvalError::Invalid(format!(
                "frame {f}: motion row {} of {}",
                r.row,
                motion.len()
            ))
        })?;
        let skinned = character.pose(dofs, Skinning::Dqs)?;
        // The window of row `r.row` (first-frame padding), as training builds it.
        let mut geometry: [Option<Vec<Vec3>>; 3] = [Some(skinned), None, None];
        if let Some(rt) = &self.trained.runtime {
            let mut rt = rt.borrow_mut();
            let fine = rt.frame(motion, r.row)?.to_vec();
            if self.trained.has_delta {
                let mut coarse = Vec::new();
                rt.coarse_vertices_into(&mut coarse)?;
                geometry[1] = Some(coarse);
                geometry[2] = Some(fine);
            } else {
                geometry[1] = Some(fine);
            }
        }
        if let Some(gt) = self.ground_truth {
            let name = &self.capture.motions()[r.motion].name;
            if let Some(truth) = gt.positions(name, r.frame_id) {
                for (m, verts) in geometry.iter().enumerate() {
                    if let Some(v) = verts {
                        sums[m].vertex.push(v, truth)?;
                    }
                }
            }
        }
        let identity = ShLighting::identity();
        for c in 0..self.capture.cameras().len() {
            let view = self.capture.view(c, f)?;
            let camera = &self.capture.cameras()[c].camera;
            for (m, verts) in geometry.iter().enumerate() {
                let Some(verts) = verts else { continue };
                let fitted = self.lights.as_ref().map(|l| &l[c]);
                // The eg geometry is also shaded without lighting: method `static`.
                let shadings: &[(usize, Option<&ShLighting>)] = if m == 1 {
                    &[(1, fitted), (3, Some(&identity))]
                } else if m == 2 {
                    &[(2, fitted)]
                } else {
                    &[]
                };
                let raster = rasterize(
                    camera,
                    verts,
                    &character.mesh.faces,
                    &RasterOptions::default(),
                );
                let value = iou(&raster.mask(), &view.mask)?;
                sums[m].iou.0 += value;
                sums[m].iou.1 += 1;
                let Some(texture) = self.texture else {
                    continue;
                };
                for &(row, light) in shadings {
                    let Some(light) = light else { continue };
                    let (e, s) =
                        texture_error(camera, character, verts, &raster, texture, light, &view)?;
                    sums[row].mse.0 += e;
                    sums[row].mse.1 += 1;
                    sums[row].ssim.0 += s;
                    sums[row].ssim.1 += 1;
                }
            }
        }
        Ok(())
    }
}

/// MSE (union of silhouettes, 0–255) and SSIM (outside the union black in both) of the static
/// texture on `verts` shaded with `light` against the view's image.
fn texture_error(
    camera: &Camera,
    character: &Character,
    verts: &[Vec3],
    raster: &ddc_render::Raster,
    texture: &RgbImage,
    light: &ShLighting,
    view: &View,
) -> Result<(f64, f64), EvalError> {
    let mesh = &character.mesh;
    let normals = mesh.vertex_normals(verts);
    let surface = Surface {
        positions: verts,
        faces: &mesh.faces,
        normals: &normals,
        albedo: Albedo::Texture {
            uvs: &mesh.uvs,
            face_uvs: &mesh.face_uvs,
            texture,
        },
    };
    let shaded = shade(raster, camera, &surface, light, &ShadeOptions::default());
    let union = Mask {
        width: view.mask.width,
        height: view.mask.height,
        data: (shaded.mask.data.iter().zip(&view.mask.data))
            .map(|(&a, &b)| a || b)
            .collect(),
    };
    let e = mse(&shaded.rgb, &view.image, Some(&union))?;
    let masked = |img: &RgbImage| RgbImage {
        width: img.width,
        height: img.height,
        data: (img.data.iter().zip(&union.data))
            .map(|(&p, &u)| if u { p } else { [0.0; 3] })
            .collect(),
    };
    let s = ssim(&masked(&shaded.rgb), &masked(&view.image))?;
    Ok((e, s))
}
