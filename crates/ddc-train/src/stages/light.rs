//! Stage `light` (paper Sec. 3.4, Eq. 13, `eq:losslight`): 27 SH coefficients per camera
//! (9 per colour channel) fitted so that the static texture T_st on the stage-`eg` geometry
//! V_co, shaded by the differentiable renderer, matches the captured images:
//!
//! ```text
//! L_light(l_c) = Σ_u ‖Φ_c,u(V_co, T_st, l_c) − I_c,u‖²      (Adam, lr 1e-4, batch 4)
//! ```
//!
//! Geometry and texture are constants; only the lighting table `[C, 27]` is learned. Each
//! step rasterizes V_co in every view for the visibility (fixed during the step, as in the
//! paper); the sum runs over the covered pixels, the others do not depend on the lighting.
//! The loss is divided by the number of frames, as in stage `eg`.

use std::path::Path;

use burn::module::{Module, Param};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Int, Tensor, TensorData};
use ddc_core::glam::Vec3;
use ddc_core::{Camera, Mesh};
use ddc_render::{rasterize, RasterOptions, RgbImage};
use serde::{Deserialize, Serialize};

use super::{io, StageError};

const LIGHT_FILE: &str = "lighting.bpk";
const OPTIM_FILE: &str = "lighting-adam.bpk";
const STEPS_FILE: &str = "lighting-steps.txt";
use ddc_learn::losses::{lighting_loss, LossError};
use ddc_learn::shading::{
    identity_lighting, shade, PixelSet, ShadeInputs, Texture, ViewCameras, ViewRaster,
};

/// The learned lighting table: SH coefficients per camera, `[C, 27]` with coefficient `j`
/// of channel `c` at column `3 j + c` (as [`ddc_learn::shading::sh_irradiance`] reads it).
#[derive(Module, Debug)]
pub struct CameraLighting {
    /// `[C, 27]`.
    pub coefficients: Param<Tensor<2>>,
}

/// Every number of stage `light` (serde; defaults are the paper's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LightConfig {
    /// Adam learning rate.
    pub learning_rate: f64,
}

impl Default for LightConfig {
    fn default() -> Self {
        LightConfig {
            learning_rate: 1e-4,
        }
    }
}

/// One view of one frame: the captured image and which camera's lighting it uses.
#[derive(Debug, Clone, Copy)]
pub struct LightView<'a> {
    /// Row of the lighting table (the capture's camera index).
    pub camera_index: usize,
    /// The camera at any resolution (rescaled to the image).
    pub camera: &'a Camera,
    /// Index into [`LightBatch::frames`].
    pub frame: usize,
    /// The captured image `I_c`, RGB in [0, 1]; every view of a batch has one size.
    pub image: &'a RgbImage,
}

/// The input of one step.
#[derive(Debug, Clone)]
pub struct LightBatch<'a> {
    /// V_co of each frame (stage `eg`'s posed, coarsely deformed vertices): `[B][N]`.
    pub frames: Vec<Vec<Vec3>>,
    /// The views.
    pub views: Vec<LightView<'a>>,
}

/// The losses of one step, before the update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightLosses {
    /// L_light per frame (sum of squared RGB differences over the covered pixels).
    pub lighting: f32,
    /// Covered pixels over all views.
    pub pixels: usize,
}

/// Stage `light`: the lighting table, its Adam state and the static texture.
pub struct StageLight {
    mesh: Mesh,
    texture: Texture,
    config: LightConfig,
    device: Device,
    lighting: CameraLighting,
    optim: ModuleOptimizer,
    steps: u64,
}

impl StageLight {
    /// Identity lighting for `cameras` cameras; `mesh` is the template (topology and uvs),
    /// `texture` the static texture T_st.
    pub fn new(
        mesh: Mesh,
        texture: &image::RgbImage,
        cameras: usize,
        config: LightConfig,
        device: &Device,
    ) -> Result<StageLight, StageError> {
        if !(config.learning_rate.is_finite() && config.learning_rate > 0.0) {
            return Err(StageError::Config("learning rate must be positive".into()));
        }
        if !mesh.has_uvs() {
            return Err(StageError::Config("the template has no uvs".into()));
        }
        let texture = Texture::from_image(texture, device)
            .map_err(|e| StageError::Config(format!("static texture: {e}")))?;
        let coefficients = Param::from_tensor(identity_lighting(cameras, device));
        Ok(StageLight {
            mesh,
            texture,
            config,
            device: device.clone(),
            lighting: CameraLighting { coefficients },
            optim: AdamConfig::new().init(),
            steps: 0,
        })
    }

    /// The lighting table `[C][27]`.
    pub fn lighting(&self) -> Result<Vec<[f32; 27]>, StageError> {
        let v = self
            .lighting
            .coefficients
            .val()
            .into_data()
            .try_into_vec::<f32>()
            .map_err(|e| StageError::Batch(format!("lighting is not f32: {e:?}")))?;
        Ok(v.chunks_exact(27)
            .map(|c| std::array::from_fn(|i| c[i]))
            .collect())
    }

    /// Sets the Adam learning rate of the next steps (the run's schedule).
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.config.learning_rate = lr;
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// One Adam step on `batch`; returns the loss before the update.
    pub fn step(&mut self, batch: &LightBatch<'_>) -> Result<LightLosses, StageError> {
        let (rendered, target, pixels) = self.render(batch)?;
        let loss = lighting_loss(rendered, target)? * (1.0 / batch.frames.len() as f32);
        let value = loss
            .clone()
            .into_data()
            .try_into_vec::<f32>()
            .ok()
            .and_then(|v| v.first().copied())
            .filter(|v| v.is_finite())
            .ok_or_else(|| StageError::Batch("lighting loss is not finite".into()))?;
        let grads = GradientsParams::from_grads(loss.backward(), &self.lighting);
        self.lighting = self
            .optim
            .step(self.config.learning_rate, self.lighting.clone(), grads);
        self.steps += 1;
        Ok(LightLosses {
            lighting: value,
            pixels,
        })
    }

    /// Shaded colours and captured colours `[P, 3]` at the covered pixels of every view.
    fn render(&self, batch: &LightBatch<'_>) -> Result<(Tensor<2>, Tensor<2>, usize), StageError> {
        let n = self.mesh.vertex_count();
        if let Some(i) = batch.frames.iter().position(|f| f.len() != n) {
            return Err(StageError::Batch(format!(
                "frame {i}: {} vertices, want {n}",
                batch.frames[i].len()
            )));
        }
        let flat: Vec<f32> = batch
            .frames
            .iter()
            .flatten()
            .flat_map(|p| p.to_array())
            .collect();
        let verts = Tensor::from_data(
            TensorData::new(flat, [batch.frames.len(), n, 3]),
            &self.device,
        );
        shade_views(
            &self.mesh,
            &self.texture,
            self.lighting.coefficients.val(),
            verts,
            &batch.views,
        )
    }

    /// Writes the lighting table and the Adam state into folder `dir` (created).
    pub fn save(&self, dir: &Path) -> Result<(), StageError> {
        let err = io::error;
        io::create_dir(dir)?;
        // The table twice: burnpack for resuming (keeps the parameter id the Adam state is
        // keyed by), JSON for people and for stage `delta`'s configuration.
        let bpk = dir.join(LIGHT_FILE);
        self.lighting
            .clone()
            .save_file(&bpk)
            .map_err(|e| err(&bpk, &e))?;
        let table = dir.join("lighting.json");
        let rows: Vec<Vec<f32>> = self.lighting()?.iter().map(|r| r.to_vec()).collect();
        let json = serde_json::to_string(&rows).map_err(|e| err(&table, &e))?;
        std::fs::write(&table, json).map_err(|e| err(&table, &e))?;
        io::save_optim_and_steps(
            &self.optim,
            &dir.join(OPTIM_FILE),
            self.steps,
            &dir.join(STEPS_FILE),
        )
    }

    /// Restores what [`Self::save`] wrote (same camera count); files are read into memory
    /// (see [`super::io`]).
    pub fn load(mut self, dir: &Path) -> Result<StageLight, StageError> {
        self.lighting = io::load_module(self.lighting, &dir.join(LIGHT_FILE))?;
        let (optim, steps) =
            io::load_optim_and_steps(self.optim, &dir.join(OPTIM_FILE), &dir.join(STEPS_FILE))?;
        self.optim = optim;
        self.steps = steps;
        Ok(self)
    }
}

/// The differentiable renderer Φ (Eq. 10, `eq:renderingfunction`) of `verts: [B, N, 3]`
/// (topology and uvs of `mesh`) with `texture` and the rows `lighting: [C, 27]` of the views'
/// cameras, and the captured colours: `(rendered [P, 3], captured [P, 3], P)` at the covered
/// pixels of every view.
/// Visibility comes from rasterizing the detached `verts` (fixed for the step).
pub(crate) fn shade_views(
    mesh: &Mesh,
    texture: &Texture,
    lighting: Tensor<2>,
    verts: Tensor<3>,
    views: &[LightView<'_>],
) -> Result<(Tensor<2>, Tensor<2>, usize), StageError> {
    let device = verts.device();
    let [b, n, _] = verts.dims();
    let positions = super::eg::detached_points(verts.clone())?;
    let first = views
        .first()
        .ok_or_else(|| StageError::Batch("no views".into()))?;
    let (w, h) = first.image.size();
    let c = lighting.dims()[0];
    let mut cams = Vec::with_capacity(views.len());
    let mut rasters = Vec::with_capacity(views.len());
    let mut images: Vec<f32> = Vec::with_capacity(views.len() * (w * h) as usize * 3);
    for (i, v) in views.iter().enumerate() {
        if v.frame >= b || v.image.size() != (w, h) || v.camera_index >= c {
            return Err(StageError::Batch(format!(
                "view {i}: frame {} of {b}, image {:?} (want {:?}), camera {} of {c}",
                v.frame,
                v.image.size(),
                (w, h),
                v.camera_index
            )));
        }
        let cam = v.camera.rescaled(w, h);
        let frame = &positions[v.frame * n..(v.frame + 1) * n];
        rasters.push(rasterize(
            &cam,
            frame,
            &mesh.faces,
            &RasterOptions::default(),
        ));
        cams.push(cam);
        images.extend(v.image.data.iter().flatten());
    }
    let rs: Vec<ViewRaster<'_>> = rasters.iter().map(ViewRaster::from).collect();
    let frame_of_view: Vec<u32> = views.iter().map(|v| v.frame as u32).collect();
    let pixels =
        PixelSet::from_mesh(mesh, &rs, &frame_of_view, &device).map_err(LossError::from)?;
    let cameras = ViewCameras::new(&cams, &frame_of_view, &device).map_err(LossError::from)?;
    let idx: Vec<i64> = views.iter().map(|v| v.camera_index as i64).collect();
    let idx = Tensor::<1, Int>::from_data(TensorData::new(idx, [views.len()]), &device);
    let shaded = shade(ShadeInputs {
        verts,
        cameras: &cameras,
        pixels: &pixels,
        texture,
        lighting: lighting.select(0, idx),
    })
    .map_err(LossError::from)?;
    let rows = views.len() * (w * h) as usize;
    let target = pixels.gather(Tensor::from_data(
        TensorData::new(images, [rows, 3]),
        &device,
    ));
    Ok((shaded.color, target, pixels.len()))
}
