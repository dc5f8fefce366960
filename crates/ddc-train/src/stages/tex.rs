//! Stage `tex` (paper Sec. 3.6, Eq. 18, `eq:lossTexture`): TexNet regresses the dynamic
//! texture T_dyn from the uv-space encoding of the motion window and the camera
//! ([`ddc_render::uvmaps`]), supervised by the photometric loss of the render of the frozen
//! `delta`-stage geometry V_fi with T_dyn under the identity lighting I_sh against the
//! conditioning camera's image, inside its eroded foreground mask:
//!
//! ```text
//! L_texture(T_dyn) = Σ_u |F̂_c',u (Φ_c',u(V_fi, T_dyn, I_sh) − I_c',u)|
//! ```
//!
//! Only the conditioning view is supervised (one camera per sample, as in the paper). The
//! geometry is a constant, so the visibility and the texture coordinate of every covered pixel
//! are computed once per step in plain Rust from the rasterizer's perspective-correct
//! barycentrics; the gradient reaches TexNet through the bilinear texture lookup. The sum is
//! divided by three times the number of supervised pixels (a mean absolute error per colour
//! channel in 0–1), so that the learning rate does not depend on the image size.

use std::path::Path;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use ddc_core::glam::Vec3;
use ddc_core::{Camera, Mesh};
use ddc_learn::losses::{erode_mask, photometric_loss, LossError};
use ddc_learn::nets::texnet::TexNet;
use ddc_learn::shading::{PixelSet, Texture, ViewRaster};
use ddc_render::{rasterize, Mask, RasterOptions, RgbImage};
use ddc_texnet::{TexNetArch, TexNetWeights};
use serde::{Deserialize, Serialize};

use super::{io, StageError};

/// TexNet's plain weights in a `tex` checkpoint (what the runtime reads).
pub const TEXNET_WEIGHTS_FILE: &str = "texnet.safetensors";
const NET_FILE: &str = "texnet.bpk";
const OPTIM_FILE: &str = "texnet-adam.bpk";
const STEPS_FILE: &str = "texnet-steps.txt";

/// Every number of stage `tex`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TexConfig {
    /// TexNet's architecture (input channels `3(F+1) + 6`, texture side).
    pub arch: TexNetArch,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Erosion of the foreground mask F̂, pixels of the training images.
    pub erosion: usize,
    /// Weight of L_texture in the loss the optimiser sees (`[texnet.weights] photometric`).
    pub photometric_weight: f32,
    /// Mixed into the seed of each step's dropout masks.
    pub seed: u64,
}

/// One sample: a frame of the frozen geometry seen by its conditioning camera.
#[derive(Debug, Clone)]
pub struct TexSample<'a> {
    /// TexNet's input `[3(F+1) + 6, S, S]` (see [`ddc_render::uvmaps::texnet_input_into`]).
    pub input: &'a [f32],
    /// V_fi of the frame: `[N]`.
    pub vertices: &'a [Vec3],
    /// The conditioning camera at any resolution (rescaled to the image).
    pub camera: &'a Camera,
    /// The captured image `I_c'`, RGB in [0, 1]; every sample of a batch has one size.
    pub image: &'a RgbImage,
    /// The image's foreground mask F (eroded by the stage).
    pub mask: &'a Mask,
}

/// The losses of one step, before the update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TexLosses {
    /// L_texture as a mean absolute error per channel over the supervised pixels.
    pub photometric: f32,
    /// Supervised pixels (covered by the render and inside F̂) over all samples.
    pub pixels: usize,
}

/// Stage `tex`: TexNet, its Adam state, the template and the static texture it refines.
pub struct StageTex {
    mesh: Mesh,
    config: TexConfig,
    device: Device,
    net: TexNet,
    /// logit of the clamped static texture at TexNet's size: `[1, 3, S, S]`.
    static_logit: Tensor<4>,
    optim: ModuleOptimizer,
    steps: u64,
}

impl StageTex {
    /// A fresh TexNet for `mesh` (the template: topology and uvs) refining `texture` (T_st,
    /// resampled to the architecture's size when it differs).
    pub fn new(
        mesh: Mesh,
        texture: &image::RgbImage,
        config: TexConfig,
        device: &Device,
    ) -> Result<StageTex, StageError> {
        if !(config.learning_rate.is_finite() && config.learning_rate > 0.0) {
            return Err(StageError::Config("learning rate must be positive".into()));
        }
        if !mesh.has_uvs() {
            return Err(StageError::Config("the template has no uvs".into()));
        }
        let net = TexNet::new(&config.arch, device)
            .map_err(|e| StageError::Config(format!("TexNet: {e}")))?;
        let s = config.arch.size;
        let planar = static_planar(texture, config.arch.size);
        let logit = ddc_texnet::static_logit(&planar);
        let static_logit = Tensor::from_data(TensorData::new(logit, [1, 3, s, s]), device);
        Ok(StageTex {
            mesh,
            config,
            device: device.clone(),
            net,
            static_logit,
            optim: AdamConfig::new().init(),
            steps: 0,
        })
    }

    /// TexNet's plain weights (what the runtime and the evaluation run).
    pub fn plain_weights(&self) -> Result<TexNetWeights, StageError> {
        self.net
            .plain_weights()
            .map_err(|e| StageError::Batch(format!("TexNet weights: {e}")))
    }

    /// The configuration.
    pub fn config(&self) -> &TexConfig {
        &self.config
    }

    /// Sets the Adam learning rate of the next steps (the run's schedule).
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.config.learning_rate = lr;
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// One Adam step on `samples`; returns the loss before the update (unweighted). A batch
    /// without a supervised pixel has no loss (0 / 0): it is an error the stage loop treats as
    /// a non-finite loss (no update, the step not counted, the batch redrawn).
    pub fn step(&mut self, samples: &[TexSample<'_>]) -> Result<TexLosses, StageError> {
        // Dropout masks from (seed, step): a resumed run draws what an uninterrupted one would.
        self.device
            .seed(self.config.seed ^ (self.steps + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let (loss, pixels) = self.loss(samples, true)?;
        if pixels == 0 {
            return Err(StageError::Batch(
                "photometric loss is not finite: no supervised pixel in the batch".into(),
            ));
        }
        let value = loss
            .clone()
            .into_data()
            .try_into_vec::<f32>()
            .ok()
            .and_then(|v| v.first().copied())
            .filter(|v| v.is_finite())
            .ok_or_else(|| StageError::Batch("photometric loss is non-finite".into()))?;
        let weighted = loss * self.config.photometric_weight;
        let grads = GradientsParams::from_grads(weighted.backward(), &self.net);
        self.net = self
            .optim
            .step(self.config.learning_rate, self.net.clone(), grads);
        self.steps += 1;
        Ok(TexLosses {
            photometric: value,
            pixels,
        })
    }

    /// The loss of `samples` without a step (dropout off when `train` is false).
    pub fn evaluate(&self, samples: &[TexSample<'_>]) -> Result<TexLosses, StageError> {
        let (loss, pixels) = self.loss(samples, false)?;
        let v = loss.into_data().try_into_vec::<f32>().unwrap_or_default();
        Ok(TexLosses {
            photometric: v.first().copied().unwrap_or(f32::NAN),
            pixels,
        })
    }

    /// The normalised photometric loss `[1]` and the number of supervised pixels.
    fn loss(
        &self,
        samples: &[TexSample<'_>],
        train: bool,
    ) -> Result<(Tensor<1>, usize), StageError> {
        let first = samples
            .first()
            .ok_or_else(|| StageError::Batch("no samples".into()))?;
        let (w, h) = first.image.size();
        let arch = &self.config.arch;
        let s = arch.size;
        let plane = arch.in_channels * s * s;
        let n = self.mesh.vertex_count();
        let mut input = Vec::with_capacity(samples.len() * plane);
        let mut images: Vec<f32> = Vec::with_capacity(samples.len() * (w * h) as usize * 3);
        let mut masks: Vec<f32> = Vec::with_capacity(samples.len() * (w * h) as usize);
        for (i, x) in samples.iter().enumerate() {
            if x.input.len() != plane
                || x.vertices.len() != n
                || x.image.size() != (w, h)
                || x.mask.size() != (w, h)
            {
                return Err(StageError::Batch(format!(
                    "sample {i}: input {} (want {plane}), {} vertices (want {n}), image {:?} \
                     and mask {:?} (want {:?})",
                    x.input.len(),
                    x.vertices.len(),
                    x.image.size(),
                    x.mask.size(),
                    (w, h)
                )));
            }
            input.extend_from_slice(x.input);
            images.extend(x.image.data.iter().flatten());
            let eroded = erode_mask(&x.mask.data, w as usize, h as usize, self.config.erosion)?;
            masks.extend(eroded.iter().map(|&m| m as u8 as f32));
        }
        let b = samples.len();
        let input = Tensor::from_data(
            TensorData::new(input, [b, arch.in_channels, s, s]),
            &self.device,
        );
        let textures = self
            .net
            .forward(input, self.static_logit.clone(), train)
            .map_err(|e| StageError::Batch(format!("TexNet: {e}")))?;
        let views: Vec<(&Camera, &[Vec3])> =
            samples.iter().map(|x| (x.camera, x.vertices)).collect();
        let (pixels, rendered) = render_unlit(&self.mesh, &views, (w, h), textures)?;
        let rows = b * (w * h) as usize;
        let target = pixels.gather(Tensor::from_data(
            TensorData::new(images, [rows, 3]),
            &self.device,
        ));
        // Counted on the host: exact (the weights are 0 / 1 per covered pixel).
        let supervised = pixels
            .pixel_rows()
            .iter()
            .filter(|&&r| masks.get(r as usize).is_some_and(|&m| m > 0.5))
            .count();
        let weight = pixels.gather(Tensor::from_data(
            TensorData::new(masks, [rows, 1]),
            &self.device,
        ));
        let loss =
            photometric_loss(rendered, target, weight)? * (1.0 / (3 * supervised.max(1)) as f32);
        Ok((loss, supervised))
    }

    /// Writes TexNet (plain weights and burnpack), the Adam state and the step count into
    /// folder `dir` (created).
    pub fn save(&self, dir: &Path) -> Result<(), StageError> {
        io::create_dir(dir)?;
        let plain = dir.join(TEXNET_WEIGHTS_FILE);
        self.plain_weights()?
            .save(&plain)
            .map_err(|e| io::error(&plain, &e))?;
        let bpk = dir.join(NET_FILE);
        self.net
            .clone()
            .save_file(&bpk)
            .map_err(|e| io::error(&bpk, &e))?;
        io::save_optim_and_steps(
            &self.optim,
            &dir.join(OPTIM_FILE),
            self.steps,
            &dir.join(STEPS_FILE),
        )
    }

    /// Restores what [`Self::save`] wrote (same architecture).
    pub fn load(mut self, dir: &Path) -> Result<StageTex, StageError> {
        self.net = io::load_module(self.net, &dir.join(NET_FILE))?;
        let (optim, steps) =
            io::load_optim_and_steps(self.optim, &dir.join(OPTIM_FILE), &dir.join(STEPS_FILE))?;
        self.optim = optim;
        self.steps = steps;
        Ok(self)
    }
}

/// The unlit render Φ(V, T, I_sh) (Eq. 18, `eq:lossTexture`) of `views` — each a camera (at
/// any resolution, rescaled to `size`) and the vertices `[N]` of `mesh` it sees — where view
/// `v` reads layer `v` of `textures: [V, 3, S, S]`: the covered pixels and their colours
/// `[P, 3]`, differentiable in the textures. Visibility and the texture coordinate of each
/// pixel come from the rasterizer's perspective-correct barycentrics (the geometry is a
/// constant), so this is the plain renderer's colour (`ddc_render::shade` with the identity
/// lighting) written on tensors.
pub fn render_unlit(
    mesh: &Mesh,
    views: &[(&Camera, &[Vec3])],
    size: (u32, u32),
    textures: Tensor<4>,
) -> Result<(PixelSet, Tensor<2>), StageError> {
    let device = textures.device();
    let [layers, ..] = textures.dims();
    if layers != views.len() {
        return Err(StageError::Batch(format!(
            "{layers} texture layers for {} views",
            views.len()
        )));
    }
    let (w, h) = size;
    let rasters: Vec<ddc_render::Raster> = views
        .iter()
        .map(|(camera, verts)| {
            rasterize(
                &camera.rescaled(w, h),
                verts,
                &mesh.faces,
                &RasterOptions::default(),
            )
        })
        .collect();
    let rs: Vec<ViewRaster<'_>> = rasters.iter().map(ViewRaster::from).collect();
    let frame_of_view: Vec<u32> = (0..views.len() as u32).collect();
    let pixels = PixelSet::from_mesh(mesh, &rs, &frame_of_view, &device)
        .and_then(|p| p.with_texture_layers(&frame_of_view))
        .map_err(LossError::from)?;
    let uv = pixel_uvs(mesh, &rasters, &pixels, (w * h) as usize);
    let uv = Tensor::from_data(TensorData::new(uv, [pixels.len(), 2]), &device);
    let rendered = Texture::from_nchw(textures)
        .sample_uv(uv, &pixels)
        .map_err(LossError::from)?;
    Ok((pixels, rendered))
}

pub use ddc_render::uvmaps::static_planar;

/// The texture coordinate of every covered pixel of `pixels` (`[P, 2]` flattened), from the
/// rasterizer's perspective-correct barycentrics and the mesh's per-corner uvs.
fn pixel_uvs(
    mesh: &Mesh,
    rasters: &[ddc_render::Raster],
    pixels: &PixelSet,
    per_view: usize,
) -> Vec<f32> {
    let mut uv = Vec::with_capacity(2 * pixels.len());
    for ((&v, &row), &face) in pixels
        .pixel_views()
        .iter()
        .zip(pixels.pixel_rows())
        .zip(pixels.pixel_faces())
    {
        let r = &rasters[v as usize];
        let b = r.bary[row as usize - v as usize * per_view];
        let c = mesh.face_uvs[face as usize].map(|i| mesh.uvs[i as usize]);
        let p = c[0] * b[0] + c[1] * b[1] + c[2] * b[2];
        uv.extend([p.x, p.y]);
    }
    uv
}
