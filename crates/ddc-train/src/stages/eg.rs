//! Stage `eg` (paper Sec. 3.3.4): EGNet regresses the embedded deformation (A, T) from the
//! posed graph M_eg; the coarse character V_co (Eq. 4, `eq:coarseCharacter`, D = 0) is supervised
//! by the multi-view silhouette loss and A, T by ARAP:
//!
//! ```text
//! M_eg [B, K, 6(F+1)] ─ EGNet ─ A, T [B, K, 3] ─ Eq. 2–3 (D = 0, pose data) ─ V_co [B, N, 3]
//!   L = w_sil · L_sil(V_co) + w_arap · L_arap(A, T)        (100 and 1500, Adam lr 1e-4)
//! ```
//!
//! Each step re-decides the discrete parts of the silhouette loss from the current detached
//! geometry — boundary vertices B_c by rasterizing V_co with `ddc-render` in every view, ρ
//! and the nearest boundary vertex of each contour pixel — as the paper fixes visibility per
//! step. Both loss terms are sums as in the paper, divided by the batch size B so that the
//! reported numbers are per frame (Adam is invariant to that global scale).

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use ddc_character::rigidity::neighbor_rigidity;
use ddc_character::{Character, Skinning};
use ddc_core::glam::Vec3;
use ddc_core::Camera;
use ddc_render::BoundaryOptions;
use serde::{Deserialize, Serialize};

use super::silhouette_fit::SilhouetteFit;
use super::{io, standardised, StageError};
use crate::profile::phase;
use ddc_learn::losses::{silhouette_loss, Arap, SilhouetteImage, SilhouetteOptions};
use ddc_learn::model::{PoseTransforms, TensorCharacter};
use ddc_learn::nets::{split_egnet_output, Sagcn, SagcnConfig};
use ddc_sagc::{InputStandardisation, SagcnWeights};

/// File names inside a stage-`eg` checkpoint folder.
const NET_FILE: &str = "egnet.bpk";
/// The checkpoint file with EGNet's plain weights (`ddc_sagc::SagcnWeights`), what the
/// runtime, the evaluation and `ddc pose --run` read.
pub const EGNET_WEIGHTS_FILE: &str = "egnet.safetensors";
const OPTIM_FILE: &str = "egnet-adam.bpk";
/// The input standardisation EGNet is trained with (JSON), where it has one.
pub(crate) const STANDARDISATION_FILE: &str = "egnet-inputs.json";

/// Every number of stage `eg` (serde; defaults are the paper's, Sec. 3.7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EgConfig {
    /// Frames before the current one in the motion window F (the paper: 2).
    pub frames_before: usize,
    /// EGNet; its `input` must be 6(F+1) and `output` 6.
    pub net: SagcnConfig,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Weight of the silhouette loss.
    pub silhouette_weight: f32,
    /// Weight of the ARAP loss.
    pub arap_weight: f32,
    /// Weight of the rigid-part prior Σ_i r_i ‖y_i − v̂_i‖² (metres², canonical space; r_i = 1
    /// on vertices of the rigid class, 0 elsewhere; not in the paper, default 0).
    pub rigid_weight: f32,
    /// Pose with linear blend skinning instead of DQS (the paper: DQS).
    pub linear_skinning: bool,
    /// Depth tolerance of the boundary-vertex visibility test, metres
    /// ([`BoundaryOptions::depth_eps`]).
    pub boundary_depth_eps: f32,
    /// ρ threshold on the cosine of image and model normals ([`SilhouetteOptions::min_cos`]).
    pub rho_min_cos: f32,
}

impl Default for EgConfig {
    fn default() -> Self {
        EgConfig {
            frames_before: 2,
            net: SagcnConfig::egnet(2),
            learning_rate: 1e-4,
            silhouette_weight: 100.0,
            arap_weight: 1500.0,
            rigid_weight: 0.0,
            linear_skinning: false,
            boundary_depth_eps: BoundaryOptions::default().depth_eps,
            rho_min_cos: SilhouetteOptions::default().min_cos,
        }
    }
}

impl EgConfig {
    fn skinning(&self) -> Skinning {
        if self.linear_skinning {
            Skinning::Lbs
        } else {
            Skinning::Dqs
        }
    }

    fn validate(&self) -> Result<(), StageError> {
        let want = 6 * (self.frames_before + 1);
        if self.net.input != want || self.net.output != 6 {
            return Err(StageError::Config(format!(
                "EGNet must map 6(F+1) = {want} → 6 features, configured {} → {}",
                self.net.input, self.net.output
            )));
        }
        let finite = self.learning_rate.is_finite()
            && self.learning_rate > 0.0
            && [
                self.silhouette_weight,
                self.arap_weight,
                self.rigid_weight,
                self.boundary_depth_eps,
            ]
            .iter()
            .all(|w| w.is_finite() && *w >= 0.0);
        if !finite {
            return Err(StageError::Config(
                "learning rate must be positive, weights and ε finite and ≥ 0".into(),
            ));
        }
        Ok(())
    }
}

/// One frame of a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct EgSample {
    /// M_eg of the frame's (normalised) motion window: `[K, 6(F+1)]` row-major
    /// (`ddc_motion::eg_features`, or [`super::posed_graph_features`]).
    pub features: Vec<f32>,
    /// The unnormalised DOFs of the current frame (the pose V_co is posed with): `[D]`.
    pub dofs: Vec<f32>,
    /// Extra global translation z (zero for Skeletool skeletons, whose root DOFs carry it).
    pub z: Vec3,
}

/// One camera view of one frame of the batch.
#[derive(Debug, Clone, Copy)]
pub struct EgView<'a> {
    /// The camera at any resolution (it is rescaled to the distance image).
    pub camera: &'a Camera,
    /// Index into [`EgBatch::samples`].
    pub sample: usize,
    /// The view's image silhouette (distance image D_c, contour).
    pub image: &'a SilhouetteImage,
}

/// The input of one step: `B` frames and the views their silhouette loss uses.
#[derive(Debug, Clone)]
pub struct EgBatch<'a> {
    /// The frames.
    pub samples: Vec<EgSample>,
    /// The views (each of one sample).
    pub views: Vec<EgView<'a>>,
}

/// The losses of one step, before the update, per frame (divided by B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgLosses {
    /// Weighted total `w_sil · silhouette + w_arap · arap`.
    pub total: f32,
    /// L_sil, both directions (squared pixels).
    pub silhouette: f32,
    /// Model → data half of L_sil.
    pub model_to_data: f32,
    /// Data → model half of L_sil.
    pub data_to_model: f32,
    /// L_arap (metres).
    pub arap: f32,
    /// The rigid-part prior (metres²; 0 when its weight is 0).
    pub rigid: f32,
    /// Boundary vertices over all views.
    pub boundary_vertices: usize,
}

/// Stage `eg`: EGNet, its Adam state and the constants of the character.
pub struct StageEg {
    character: Character,
    config: EgConfig,
    device: Device,
    model: TensorCharacter,
    arap: Arap,
    /// The template v̂ `[1, N, 3]` and the rigid-part mask r `[1, N, 1]` of the prior.
    rigid: (Tensor<3>, Tensor<3>),
    silhouette: SilhouetteFit,
    net: Sagcn,
    /// μ, σ of M_eg over the training frames: the burn network sees (M_eg − μ) / σ, the
    /// plain weights it exports take raw M_eg (folded, `ddc_sagc::standardise`).
    standardisation: Option<InputStandardisation>,
    optim: ModuleOptimizer,
    steps: u64,
}

impl StageEg {
    /// A fresh EGNet on `character`'s embedded graph (`config.net.rings`-ring SAGC
    /// neighbourhoods) on `device` (an autodiff device, e.g. `Device::flex().autodiff()`).
    pub fn new(
        character: Character,
        config: EgConfig,
        device: &Device,
    ) -> Result<StageEg, StageError> {
        config.validate()?;
        let graph = &character.graph;
        let adjacency: Vec<Vec<u32>> = (0..graph.node_count())
            .map(|k| graph.node_neighbors(k).to_vec())
            .collect();
        let net = Sagcn::from_adjacency(&config.net, &adjacency, device)?;
        let u = neighbor_rigidity(graph, &character.rigidity)?;
        let arap = Arap::new(
            &graph.positions,
            &graph.neighbors.offsets,
            &graph.neighbors.indices,
            &u,
            device,
        )?;
        let model = TensorCharacter::new(&character, device)?;
        let rigid = rigid_prior(&character, device)?;
        let silhouette = SilhouetteFit::new(
            &character.mesh,
            config.boundary_depth_eps,
            config.rho_min_cos,
        );
        Ok(StageEg {
            character,
            config,
            device: device.clone(),
            model,
            arap,
            rigid,
            silhouette,
            net,
            standardisation: None,
            optim: AdamConfig::new().init(),
            steps: 0,
        })
    }

    /// Trains on M_eg standardised by `standardisation` from now on (set before the first
    /// step; a checkpoint keeps it). Errors: one of another size than M_eg.
    pub fn set_input_standardisation(
        &mut self,
        standardisation: Option<InputStandardisation>,
    ) -> Result<(), StageError> {
        let (k, h) = (self.character.graph.node_count(), self.config.net.input);
        self.standardisation = standardised::checked(standardisation, k, h, "M_eg")?;
        Ok(())
    }

    /// The input standardisation the network is trained with, if any.
    pub fn input_standardisation(&self) -> Option<&InputStandardisation> {
        self.standardisation.as_ref()
    }

    /// EGNet's plain weights for raw M_eg (the standardisation folded into the input layer;
    /// exporting syncs batch norm's running statistics).
    pub fn plain_weights(&self) -> Result<SagcnWeights, StageError> {
        standardised::plain_weights(&self.net, self.standardisation.as_ref())
    }

    /// The configuration.
    pub fn config(&self) -> &EgConfig {
        &self.config
    }

    /// The network being trained.
    pub fn net(&self) -> &Sagcn {
        &self.net
    }

    /// The character.
    pub fn character(&self) -> &Character {
        &self.character
    }

    /// Sets the Adam learning rate of the next steps (the run's schedule).
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.config.learning_rate = lr;
    }

    /// Steps taken (also restored by [`Self::load`]).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// EGNet's A and T `[B, K, 3]` each for the samples' features (no update).
    pub fn predict(&self, samples: &[EgSample]) -> Result<(Tensor<3>, Tensor<3>), StageError> {
        let x = self.features(samples)?;
        Ok(split_egnet_output(self.net.forward(x)?))
    }

    /// The stage with EGNet's parameters no longer tracked by autodiff, for the later stages
    /// that only evaluate it (`light`, `delta`). Batch norm keeps its training behaviour (the
    /// batch's statistics), so A and T are exactly what they were with tracked parameters.
    /// Why: a forward of tracked parameters registers autodiff nodes that no backward ever
    /// consumes; burn keeps them while the parameters live and sweeps all of them at every
    /// backward, so step time grew with the step count (stage `delta` of `--schedule long`
    /// slowed from ~0.3 s to over 3 s a step; on `tiny`, 12 → 4 steps/s within 700 steps).
    pub fn untracked(mut self) -> Self {
        self.net = self.net.no_grad();
        self
    }

    /// How many of EGNet's parameter tensors autodiff tracks: all of them while the stage
    /// trains, none once [`Self::untracked`].
    pub fn tracked_parameters(&self) -> usize {
        struct Count(usize);
        impl burn::module::ModuleVisitor for Count {
            fn visit_float<const D: usize>(&mut self, param: &burn::module::Param<Tensor<D>>) {
                self.0 += usize::from(param.val().is_require_grad());
            }
        }
        let mut c = Count(0);
        self.net.visit(&mut c);
        c.0
    }

    /// V_co `[B, N, 3]` of the samples (Eq. 4, `eq:coarseCharacter`: EGNet's A, T, D = 0, the
    /// samples' poses).
    pub fn coarse_vertices(&self, samples: &[EgSample]) -> Result<Tensor<3>, StageError> {
        let (a, t) = self.predict(samples)?;
        let pose = self.pose(samples)?;
        Ok(self.model.forward(a, t, None, &pose)?)
    }

    /// One Adam step on `batch`; returns the losses before the update.
    pub fn step(&mut self, batch: &EgBatch<'_>) -> Result<EgLosses, StageError> {
        let samples = &batch.samples;
        self.check_views(batch)?;
        let b = samples.len();
        let (a, t) = phase("eg: EGNet forward", || self.predict(samples))?;
        let pose = phase("eg: skinning transforms", || self.pose(samples))?;
        let canonical = phase("eg: deform + pose (graph)", || {
            self.model.deform(a.clone(), t.clone(), None)
        })?;
        let verts = phase("eg: deform + pose (graph)", || {
            self.model.pose(canonical.clone(), &pose)
        })?;
        let sil_step = phase("eg: silhouette constants", || {
            self.silhouette
                .constants(&batch.views, verts.clone(), &self.device)
        })?;
        let boundary = sil_step.model_to_data_count();
        let t0 = std::time::Instant::now();
        let sil = silhouette_loss(verts, &sil_step)?;
        let arap = self.arap.loss(a, t)?;
        let per_frame = 1.0 / b as f32;
        let (m2d, d2m) = (sil.model_to_data * per_frame, sil.data_to_model * per_frame);
        let arap = arap * per_frame;
        let mut total = (m2d.clone() + d2m.clone()) * self.config.silhouette_weight
            + arap.clone() * self.config.arap_weight;
        let mut rigid_value = 0.0;
        if self.config.rigid_weight > 0.0 {
            let (template, mask) = &self.rigid;
            let off = (canonical - template.clone()).square() * mask.clone();
            let rigid = off.sum() * per_frame;
            rigid_value = scalar(&rigid)?;
            total = total + rigid * self.config.rigid_weight;
        }
        let losses = EgLosses {
            total: scalar(&total)?,
            silhouette: scalar(&m2d)? + scalar(&d2m)?,
            model_to_data: scalar(&m2d)?,
            data_to_model: scalar(&d2m)?,
            arap: scalar(&arap)?,
            rigid: rigid_value,
            boundary_vertices: boundary,
        };
        crate::profile::add("eg: losses (graph)", t0.elapsed());
        if !losses.total.is_finite() {
            return Err(StageError::Batch(format!(
                "non-finite loss {losses:?}; not updating"
            )));
        }
        let grads = phase("eg: backward", || {
            GradientsParams::from_grads(total.backward(), &self.net)
        });
        self.net = phase("eg: Adam", || {
            self.optim
                .step(self.config.learning_rate, self.net.clone(), grads)
        });
        self.steps += 1;
        Ok(losses)
    }

    /// Writes EGNet (burn record and plain weights), the Adam state and the step count into folder `dir` (created).
    pub fn save(&self, dir: &Path) -> Result<(), StageError> {
        io::create_dir(dir)?;
        // Plain weights first: exporting syncs batch norm's running statistics, which the
        // burn record then stores too.
        let plain = dir.join(EGNET_WEIGHTS_FILE);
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
            &steps_file(dir),
        )
    }

    /// Restores what [`Self::save`] wrote (same character and configuration); the files are
    /// read into memory first (see [`super::io`]).
    pub fn load(mut self, dir: &Path) -> Result<StageEg, StageError> {
        self.net = io::load_module(self.net, &dir.join(NET_FILE))?;
        let (optim, steps) =
            io::load_optim_and_steps(self.optim, &dir.join(OPTIM_FILE), &steps_file(dir))?;
        self.optim = optim;
        self.steps = steps;
        let loaded = standardised::load(&dir.join(STANDARDISATION_FILE))?;
        self.set_input_standardisation(loaded)?;
        Ok(self)
    }

    /// The samples' M_eg as `[B, K, 6(F+1)]`.
    fn features(&self, samples: &[EgSample]) -> Result<Tensor<3>, StageError> {
        let (k, h) = (self.character.graph.node_count(), self.config.net.input);
        if samples.is_empty() {
            return Err(StageError::Batch("no samples".into()));
        }
        let mut x = Vec::with_capacity(samples.len() * k * h);
        for (i, s) in samples.iter().enumerate() {
            if s.features.len() != k * h {
                return Err(StageError::Batch(format!(
                    "sample {i}: M_eg has {} values, expected K · 6(F+1) = {k} · {h}",
                    s.features.len()
                )));
            }
            x.extend_from_slice(&s.features);
        }
        standardised::apply(self.standardisation.as_ref(), &mut x);
        Ok(Tensor::from_data(
            TensorData::new(x, [samples.len(), k, h]),
            &self.device,
        ))
    }

    fn pose(&self, samples: &[EgSample]) -> Result<PoseTransforms, StageError> {
        let dofs: Vec<&[f32]> = samples.iter().map(|s| s.dofs.as_slice()).collect();
        let z: Vec<Vec3> = samples.iter().map(|s| s.z).collect();
        Ok(PoseTransforms::from_dofs(
            &self.character,
            &dofs,
            &z,
            self.config.skinning(),
            &self.device,
        )?)
    }

    fn check_views(&self, batch: &EgBatch<'_>) -> Result<(), StageError> {
        for (i, v) in batch.views.iter().enumerate() {
            if v.sample >= batch.samples.len() {
                return Err(StageError::Batch(format!(
                    "view {i} shows sample {} of {}",
                    v.sample,
                    batch.samples.len()
                )));
            }
        }
        Ok(())
    }
}

/// The rigid-part prior's constants: the template v̂ `[1, N, 3]` and r `[1, N, 1]`, 1 on
/// vertices whose rigidity is the RIGID class's (`ddc_character::rigidity::RIGID`: skin, hair,
/// shoes; every vertex of a character without a segmentation) and 0 elsewhere.
fn rigid_prior(
    character: &Character,
    device: &Device,
) -> Result<(Tensor<3>, Tensor<3>), StageError> {
    let n = character.vertex_count();
    let template: Vec<f32> = character
        .mesh
        .positions
        .iter()
        .flat_map(|p| p.to_array())
        .collect();
    let mask: Vec<f32> = character
        .rigidity
        .iter()
        .map(|&s| {
            if s >= ddc_character::rigidity::RIGID {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    if template.len() != 3 * n || mask.len() != n {
        return Err(StageError::Config(format!(
            "rigid prior: {} template values and {} rigidities for {n} vertices",
            template.len(),
            mask.len()
        )));
    }
    Ok((
        Tensor::from_data(TensorData::new(template, [1, n, 3]), device),
        Tensor::from_data(TensorData::new(mask, [1, n, 1]), device),
    ))
}

/// The values of `verts: [B, N, 3]` as `B · N` points, detached.
pub(crate) fn detached_points(verts: Tensor<3>) -> Result<Vec<Vec3>, StageError> {
    let flat = verts
        .detach()
        .into_data()
        .try_into_vec::<f32>()
        .map_err(|e| StageError::Batch(format!("vertices are not f32: {e:?}")))?;
    Ok(flat.chunks_exact(3).map(Vec3::from_slice).collect())
}

/// The first value of a scalar tensor, if it is a finite f32.
pub(crate) fn scalar(x: &Tensor<1>) -> Result<f32, StageError> {
    x.clone()
        .into_data()
        .try_into_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .ok_or_else(|| StageError::Batch("loss is not an f32 scalar".into()))
}

fn steps_file(dir: &Path) -> PathBuf {
    dir.join("egnet-steps.txt")
}
