//! Stage `delta` (paper Sec. 3.5): DeltaNet regresses per-vertex displacements D from the
//! posed template M_delta; the fine character V_fi (Eq. 14, `eq:fineCharacter`: EGNet's A, T
//! plus D) is supervised by the chroma loss (Eq. 16, unlabelled, rendered with the static
//! texture and the stage `light` lighting), the silhouette loss and the Laplacian against V_co
//! (Eq. 17, `eq:lossLaplace`):
//!
//! ```text
//! M_delta [B, N, 3(F+1)] ─ DeltaNet ─ D [B, N, 3] ─ Eq. 2–3 with A, T of EGNet ─ V_fi
//!   L = 0.03775 · L_chroma(V_fi) + 500 · L_sil(V_fi) + 1e5 · L_lap(V_fi, V_co)
//! ```
//!
//! EGNet is frozen here: the batch carries its A, T per frame (`StageEg::predict`), so V_co
//! is a constant. As in the other stages, the discrete parts (visibility, boundary vertices)
//! are decided per step from the detached V_fi and every term is divided by B.

use std::path::Path;

use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use ddc_character::{Character, Skinning};
use ddc_core::glam::Vec3;
use ddc_core::Camera;
use ddc_render::{BoundaryOptions, RgbImage};
use serde::{Deserialize, Serialize};

use super::eg::scalar;
use super::light::shade_views;
use super::silhouette_fit::SilhouetteFit;
use super::{io, standardised, EgView, LightView, StageError};
use crate::profile::phase;
use ddc_learn::losses::{
    chroma_loss, silhouette_loss, Laplacian, SilhouetteImage, SilhouetteOptions,
};
use ddc_learn::model::{PoseTransforms, TensorCharacter};
use ddc_learn::nets::{Sagcn, SagcnConfig};
use ddc_learn::shading::Texture;
use ddc_sagc::{InputStandardisation, SagcnWeights};

const NET_FILE: &str = "deltanet.bpk";
/// The checkpoint file with DeltaNet's plain weights (`ddc_sagc::SagcnWeights`), what the
/// runtime, the evaluation and `ddc pose --run` read.
pub const DELTANET_WEIGHTS_FILE: &str = "deltanet.safetensors";
const OPTIM_FILE: &str = "deltanet-adam.bpk";
const STEPS_FILE: &str = "deltanet-steps.txt";
/// The input standardisation DeltaNet is trained with (JSON), where it has one.
pub(crate) const STANDARDISATION_FILE: &str = "deltanet-inputs.json";

/// Every number of stage `delta` (serde; defaults are the paper's, Sec. 3.7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DeltaConfig {
    /// Frames before the current one F.
    pub frames_before: usize,
    /// DeltaNet; `input` must be 3(F+1) and `output` 3.
    pub net: SagcnConfig,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Weight of the chroma loss.
    pub chroma_weight: f32,
    /// Weight of the silhouette loss.
    pub silhouette_weight: f32,
    /// Weight of the Laplacian loss.
    pub laplacian_weight: f32,
    /// Weight of the displacement penalty `Σ_i ‖d_i‖²` (metres², canonical space; not in the
    /// paper, default 0). The Laplacian loss is blind to smooth offsets, and a vertex that is
    /// rarely on a silhouette rim (inside the thighs, under the arms) is then held by nothing
    /// but the chroma term: with 8 cameras per step at 128², DeltaNet moved such regions by
    /// decimetres. A small pull towards V_co keeps them where stage `eg` put them.
    pub displacement_weight: f32,
    /// Pose with LBS instead of DQS.
    pub linear_skinning: bool,
    /// Depth tolerance of the boundary-vertex test, metres.
    pub boundary_depth_eps: f32,
    /// ρ threshold on the cosine of image and model normals.
    pub rho_min_cos: f32,
}

impl Default for DeltaConfig {
    fn default() -> Self {
        DeltaConfig {
            frames_before: 2,
            net: SagcnConfig::deltanet(2),
            learning_rate: 1e-4,
            chroma_weight: 0.03775,
            silhouette_weight: 500.0,
            laplacian_weight: 1e5,
            displacement_weight: 0.0,
            linear_skinning: false,
            boundary_depth_eps: BoundaryOptions::default().depth_eps,
            rho_min_cos: SilhouetteOptions::default().min_cos,
        }
    }
}

/// One frame of a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct DeltaSample {
    /// M_delta of the frame's window: `[N, 3(F+1)]` row-major.
    pub features: Vec<f32>,
    /// Unnormalised DOFs of the current frame `[D]`.
    pub dofs: Vec<f32>,
    /// Extra global translation z.
    pub z: Vec3,
    /// EGNet's Euler angles A `[K]` for this frame.
    pub a: Vec<Vec3>,
    /// EGNet's translations T `[K]` for this frame.
    pub t: Vec<Vec3>,
}

/// One camera view of one frame.
#[derive(Debug, Clone, Copy)]
pub struct DeltaView<'a> {
    /// Row of the lighting table.
    pub camera_index: usize,
    /// The camera at any resolution.
    pub camera: &'a Camera,
    /// Index into [`DeltaBatch::samples`].
    pub sample: usize,
    /// The image silhouette (distance image).
    pub silhouette: &'a SilhouetteImage,
    /// The captured image, RGB in [0, 1]; one size for all views of a batch.
    pub image: &'a RgbImage,
}

/// The input of one step.
#[derive(Debug, Clone)]
pub struct DeltaBatch<'a> {
    /// The frames.
    pub samples: Vec<DeltaSample>,
    /// The views.
    pub views: Vec<DeltaView<'a>>,
}

/// The losses of one step, before the update, per frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeltaLosses {
    /// Weighted total.
    pub total: f32,
    /// L_chroma.
    pub chroma: f32,
    /// L_sil, both directions.
    pub silhouette: f32,
    /// `Σ_i ‖d_i‖²` (metres²).
    pub displacement: f32,
    /// L_lap.
    pub laplacian: f32,
    /// Covered pixels over all views.
    pub pixels: usize,
}

/// Stage `delta`: DeltaNet, its Adam state, the texture and the fixed lighting.
pub struct StageDelta {
    character: Character,
    config: DeltaConfig,
    device: Device,
    model: TensorCharacter,
    laplacian: Laplacian,
    silhouette: SilhouetteFit,
    texture: Texture,
    lighting: Tensor<2>,
    net: Sagcn,
    /// μ, σ of M_delta over the training frames: the burn network sees (M_delta − μ) / σ,
    /// the plain weights it exports take raw M_delta.
    standardisation: Option<InputStandardisation>,
    optim: ModuleOptimizer,
    steps: u64,
}

impl StageDelta {
    /// A fresh DeltaNet on `character`'s template mesh, with the stage-`light` table
    /// `lighting: [C][27]` and the character's static texture.
    pub fn new(
        character: Character,
        config: DeltaConfig,
        lighting: &[[f32; 27]],
        device: &Device,
    ) -> Result<StageDelta, StageError> {
        let want = 3 * (config.frames_before + 1);
        if config.net.input != want || config.net.output != 3 {
            return Err(StageError::Config(format!(
                "DeltaNet must map 3(F+1) = {want} → 3 features, configured {} → {}",
                config.net.input, config.net.output
            )));
        }
        if !(config.learning_rate.is_finite() && config.learning_rate > 0.0) {
            return Err(StageError::Config("learning rate must be positive".into()));
        }
        let tex = character
            .texture
            .as_ref()
            .ok_or_else(|| StageError::Config("the character has no static texture".into()))?;
        if !character.mesh.has_uvs() {
            return Err(StageError::Config("the template has no uvs".into()));
        }
        let texture = Texture::from_image(tex, device)
            .map_err(|e| StageError::Config(format!("static texture: {e}")))?;
        let flat: Vec<f32> = lighting.iter().flatten().copied().collect();
        let lighting = Tensor::from_data(TensorData::new(flat, [lighting.len(), 27]), device);
        let adjacency = character.mesh.adjacency();
        let net = Sagcn::from_adjacency(&config.net, &adjacency, device)?;
        let laplacian = Laplacian::new(&adjacency, &character.rigidity, device)?;
        let model = TensorCharacter::new(&character, device)?;
        let silhouette = SilhouetteFit::new(
            &character.mesh,
            config.boundary_depth_eps,
            config.rho_min_cos,
        );
        Ok(StageDelta {
            character,
            config,
            device: device.clone(),
            model,
            laplacian,
            silhouette,
            texture,
            lighting,
            net,
            standardisation: None,
            optim: AdamConfig::new().init(),
            steps: 0,
        })
    }

    /// Trains on M_delta standardised by `standardisation` from now on (set before the first
    /// step; a checkpoint keeps it). Errors: one of another size than M_delta.
    pub fn set_input_standardisation(
        &mut self,
        standardisation: Option<InputStandardisation>,
    ) -> Result<(), StageError> {
        let (n, h) = (self.character.vertex_count(), self.config.net.input);
        self.standardisation = standardised::checked(standardisation, n, h, "M_delta")?;
        Ok(())
    }

    /// The input standardisation the network is trained with, if any.
    pub fn input_standardisation(&self) -> Option<&InputStandardisation> {
        self.standardisation.as_ref()
    }

    /// DeltaNet's plain weights for raw M_delta (the standardisation folded into the input
    /// layer).
    pub fn plain_weights(&self) -> Result<SagcnWeights, StageError> {
        standardised::plain_weights(&self.net, self.standardisation.as_ref())
    }

    /// The network being trained.
    pub fn net(&self) -> &Sagcn {
        &self.net
    }

    /// Sets the Adam learning rate of the next steps (the run's schedule).
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.config.learning_rate = lr;
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// DeltaNet's displacements D `[B, N, 3]` for the samples (no update).
    pub fn predict(&self, samples: &[DeltaSample]) -> Result<Tensor<3>, StageError> {
        let (n, h) = (self.character.vertex_count(), self.config.net.input);
        if samples.is_empty() {
            return Err(StageError::Batch("no samples".into()));
        }
        let mut x = Vec::with_capacity(samples.len() * n * h);
        for (i, s) in samples.iter().enumerate() {
            if s.features.len() != n * h {
                return Err(StageError::Batch(format!(
                    "sample {i}: M_delta has {} values, expected N · 3(F+1) = {n} · {h}",
                    s.features.len()
                )));
            }
            x.extend_from_slice(&s.features);
        }
        standardised::apply(self.standardisation.as_ref(), &mut x);
        let x = Tensor::from_data(TensorData::new(x, [samples.len(), n, h]), &self.device);
        Ok(self.net.forward(x)?)
    }

    /// V_fi `[B, N, 3]` of the samples (Eq. 14, `eq:fineCharacter`: their A, T, DeltaNet's D,
    /// their poses; no update).
    pub fn fine_vertices(&self, samples: &[DeltaSample]) -> Result<Tensor<3>, StageError> {
        let d = self.predict(samples)?;
        let (a, t) = (
            self.node_params(samples, true)?,
            self.node_params(samples, false)?,
        );
        let pose = self.pose(samples)?;
        Ok(self.model.forward(a, t, Some(d), &pose)?)
    }

    /// One Adam step on `batch`; returns the losses before the update.
    pub fn step(&mut self, batch: &DeltaBatch<'_>) -> Result<DeltaLosses, StageError> {
        let samples = &batch.samples;
        let d = phase("delta: DeltaNet forward", || self.predict(samples))?;
        let b = samples.len();
        let t0 = std::time::Instant::now();
        let (a, t) = (
            self.node_params(samples, true)?,
            self.node_params(samples, false)?,
        );
        let pose = self.pose(samples)?;
        crate::profile::add("delta: skinning transforms", t0.elapsed());
        let (coarse, fine) = phase("delta: deform + pose (graph)", || {
            let coarse = self.model.forward(a.clone(), t.clone(), None, &pose)?;
            let fine = self.model.forward(a, t, Some(d.clone()), &pose)?;
            Ok::<_, StageError>((coarse, fine))
        })?;
        let disp = d.square().sum();
        let eg_views: Vec<EgView<'_>> = batch
            .views
            .iter()
            .map(|v| EgView {
                camera: v.camera,
                sample: v.sample,
                image: v.silhouette,
            })
            .collect();
        let sil_step = phase("delta: silhouette constants", || {
            self.silhouette
                .constants(&eg_views, fine.clone(), &self.device)
        })?;
        let mesh = &self.character.mesh;
        let t0 = std::time::Instant::now();
        let sil = silhouette_loss(fine.clone(), &sil_step)?.total();
        let light_views: Vec<LightView<'_>> = batch
            .views
            .iter()
            .map(|v| LightView {
                camera_index: v.camera_index,
                camera: v.camera,
                frame: v.sample,
                image: v.image,
            })
            .collect();
        crate::profile::add("delta: silhouette loss (graph)", t0.elapsed());
        let t0 = std::time::Instant::now();
        let (rendered, target, pixels) = shade_views(
            mesh,
            &self.texture,
            self.lighting.clone(),
            fine.clone(),
            &light_views,
        )?;
        let chroma = chroma_loss(rendered, target)?;
        crate::profile::add("delta: shading + chroma (graph)", t0.elapsed());
        let t0 = std::time::Instant::now();
        let lap = self.laplacian.loss(fine, coarse)?;
        let per = 1.0 / b as f32;
        let (chroma, sil, lap, disp) = (chroma * per, sil * per, lap * per, disp * per);
        let c = &self.config;
        let total = chroma.clone() * c.chroma_weight
            + sil.clone() * c.silhouette_weight
            + lap.clone() * c.laplacian_weight
            + disp.clone() * c.displacement_weight;
        let losses = DeltaLosses {
            total: scalar(&total)?,
            chroma: scalar(&chroma)?,
            silhouette: scalar(&sil)?,
            laplacian: scalar(&lap)?,
            displacement: scalar(&disp)?,
            pixels,
        };
        crate::profile::add("delta: other losses (graph)", t0.elapsed());
        if !losses.total.is_finite() {
            return Err(StageError::Batch(format!(
                "non-finite loss {losses:?}; not updating"
            )));
        }
        let grads = phase("delta: backward", || {
            GradientsParams::from_grads(total.backward(), &self.net)
        });
        self.net = phase("delta: Adam", || {
            self.optim
                .step(self.config.learning_rate, self.net.clone(), grads)
        });
        self.steps += 1;
        Ok(losses)
    }

    /// A (`rotations`) or T of the samples as `[B, K, 3]` constants.
    fn node_params(
        &self,
        samples: &[DeltaSample],
        rotations: bool,
    ) -> Result<Tensor<3>, StageError> {
        let k = self.character.graph.node_count();
        let mut v = Vec::with_capacity(samples.len() * k * 3);
        for (i, s) in samples.iter().enumerate() {
            let x = if rotations { &s.a } else { &s.t };
            if x.len() != k {
                return Err(StageError::Batch(format!(
                    "sample {i}: {} node parameters, want K = {k}",
                    x.len()
                )));
            }
            v.extend(x.iter().flat_map(|p| p.to_array()));
        }
        Ok(Tensor::from_data(
            TensorData::new(v, [samples.len(), k, 3]),
            &self.device,
        ))
    }

    fn pose(&self, samples: &[DeltaSample]) -> Result<PoseTransforms, StageError> {
        let dofs: Vec<&[f32]> = samples.iter().map(|s| s.dofs.as_slice()).collect();
        let z: Vec<Vec3> = samples.iter().map(|s| s.z).collect();
        let method = if self.config.linear_skinning {
            Skinning::Lbs
        } else {
            Skinning::Dqs
        };
        Ok(PoseTransforms::from_dofs(
            &self.character,
            &dofs,
            &z,
            method,
            &self.device,
        )?)
    }

    /// Writes DeltaNet (burn record and plain weights), the Adam state and the step count into folder `dir` (created).
    pub fn save(&self, dir: &Path) -> Result<(), StageError> {
        io::create_dir(dir)?;
        // Plain weights first: exporting syncs batch norm's running statistics, which the
        // burn record then stores too.
        let plain = dir.join(DELTANET_WEIGHTS_FILE);
        self.plain_weights()?
            .save(&plain)
            .map_err(|e| io::error(&plain, &e))?;
        self.net.save(&dir.join(NET_FILE))?;
        standardised::save(
            self.standardisation.as_ref(),
            &dir.join(STANDARDISATION_FILE),
        )?;
        io::save_optim_and_steps(
            &self.optim,
            &dir.join(OPTIM_FILE),
            self.steps,
            &dir.join(STEPS_FILE),
        )
    }

    /// Restores what [`Self::save`] wrote; files are read into memory (see [`super::io`]).
    pub fn load(mut self, dir: &Path) -> Result<StageDelta, StageError> {
        self.net = io::load_module(self.net, &dir.join(NET_FILE))?;
        let (optim, steps) =
            io::load_optim_and_steps(self.optim, &dir.join(OPTIM_FILE), &dir.join(STEPS_FILE))?;
        self.optim = optim;
        self.steps = steps;
        let loaded = standardised::load(&dir.join(STANDARDISATION_FILE))?;
        self.set_input_standardisation(loaded)?;
        Ok(self)
    }
}
