//! The run configuration (`config.toml`): preset defaults, every value overridable.
//!
//! A config file names a preset and overrides what it wants; missing keys take the preset's
//! value and unknown keys are errors (typos must not silently train with defaults):
//! ```toml
//! preset = "demo"
//! seed = 1
//! [data]
//! capture = "captures/demo"
//! [egnet]
//! iterations = 4000
//! [egnet.weights]
//! arap = 2000.0
//! ```
//! Paper values (Sec. 3.7): Adam with lr 1e-4 everywhere; 40 sampled cameras; distance
//! images 350², rendering 512² (1024² for TexNet); EGNet 360k iterations, batch 40,
//! silhouette 100 / ARAP 1500; lighting 30k iterations, batch 4; DeltaNet 360k iterations,
//! batch 8, chroma 0.03775 / silhouette 500 / Laplacian 1e5; TexNet 720k iterations, batch 12.

use super::error::{Result, TrainError};
use serde::{Deserialize, Serialize};

pub use super::limits::{LIMITS, MAX_ITERATIONS, MAX_LR, MAX_WEIGHT};

/// Size presets (see ARCHITECTURE.md): `tiny` for tests (seconds), `demo` for two CPU
/// cores (minutes), `paper` for the paper's setting on a GPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// Seconds: unit and integration tests.
    Tiny,
    /// Minutes on two CPU cores.
    Demo,
    /// The paper's values.
    Paper,
}

/// How long the preset trains: its `default` schedule or a `long` one (`ddc train
/// --schedule long`): for tiny and demo, EGNet 5×, DeltaNet 4× and TexNet 4× the default steps
/// with the learning rate decayed by a half cosine to a tenth (the lighting unchanged); for
/// paper the paper's schedule either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Schedule {
    /// The preset's own schedule.
    #[default]
    Default,
    /// The long schedule.
    Long,
}

impl Schedule {
    /// `default` or `long`.
    pub fn name(self) -> &'static str {
        match self {
            Schedule::Default => "default",
            Schedule::Long => "long",
        }
    }

    /// The schedule named `name`, if any.
    pub fn from_name(name: &str) -> Option<Schedule> {
        [Schedule::Default, Schedule::Long]
            .into_iter()
            .find(|s| s.name() == name)
    }
}

/// The whole run configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The preset the defaults came from.
    pub preset: Preset,
    /// The preset's schedule the defaults came from.
    #[serde(default)]
    pub schedule: Schedule,
    /// Seed of every random draw of the run (stage RNGs derive from it).
    pub seed: u64,
    /// Data loading.
    pub data: DataConfig,
    /// How motion windows become network inputs (shared by every geometry stage and by the
    /// runtime that poses the trained networks).
    pub inputs: InputConfig,
    /// Checkpointing.
    pub checkpoints: CheckpointConfig,
    /// Stage 1: EGNet (silhouette + ARAP).
    pub egnet: StageConfig<EgnetWeights>,
    /// Stage 2: lighting (SH coefficients per camera against the static texture).
    pub lighting: StageConfig<LightingWeights>,
    /// Stage 3: DeltaNet (chroma + silhouette + Laplacian).
    pub deltanet: StageConfig<DeltanetWeights>,
    /// Stage 4: TexNet (photometric L1).
    pub texnet: StageConfig<TexnetWeights>,
}

/// Where the data comes from and at what size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// The capture folder (empty: given on the command line).
    pub capture: String,
    /// Longer side of training images, masks and distance images in pixels (tiny 64,
    /// demo 128, paper 512; the paper's distance images are 350²).
    pub resolution: u32,
    /// Cameras sampled per step for the multi-view losses (paper: 40).
    pub cameras_per_step: usize,
    /// Read files the capture's character names outside the capture folder
    /// (`--allow-outside-capture`; written to `config.toml` only when set).
    #[serde(default, skip_serializing_if = "is_false")]
    pub allow_outside_capture: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// The motion-window normalisation of the network inputs (`ddc_motion::Normaliser`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputConfig {
    /// `Heading` (every preset): the relative root translations of the window's earlier
    /// frames in the current frame's heading, so the input does not depend on which way the
    /// actor faces in the world; `World`: the paper's plain difference z_t' − z_t, in world
    /// axes while the heading itself is removed.
    pub translation_frame: ddc_motion::TranslationFrame,
    /// Standardise EGNet's input M_eg per node and feature with the mean and spread over the
    /// training frames (`ddc_sagc::InputStandardisation`, folded into the shipped weights so
    /// that readers see raw-input weights). Off when absent, as runs made before it were.
    #[serde(default)]
    pub standardise: bool,
    /// The same for DeltaNet's input M_delta, per vertex and feature.
    #[serde(default)]
    pub standardise_delta: bool,
}

impl InputConfig {
    /// The normalisation of `ddc-motion` these inputs stand for.
    pub fn normalise(&self) -> ddc_motion::NormaliseConfig {
        ddc_motion::NormaliseConfig {
            translation_frame: self.translation_frame,
            ..ddc_motion::NormaliseConfig::default()
        }
    }
}

/// How often and how many checkpoints a stage keeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointConfig {
    /// Write a checkpoint every this many steps (and always at the end of a stage).
    pub every: u64,
    /// Keep this many most recent checkpoints per stage (at least 1).
    pub keep: usize,
}

/// One stage's optimisation settings; `W` its loss weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageConfig<W> {
    /// Optimiser steps (paper: EGNet 360k, lighting 30k, DeltaNet 360k, TexNet 720k).
    pub iterations: u64,
    /// Frames per step (paper: EGNet 40, lighting 4, DeltaNet 8, TexNet 12).
    pub batch_size: usize,
    /// Adam learning rate (paper: 1e-4).
    pub lr: f64,
    /// Learning-rate schedule: the rate follows a half cosine from `lr` at the first step to
    /// `lr · lr_final_fraction` at the last; 1 keeps it constant (the paper's fixed rate).
    /// In (0, 1].
    #[serde(default = "constant_rate")]
    pub lr_final_fraction: f64,
    /// Loss weights.
    pub weights: W,
}

fn constant_rate() -> f64 {
    1.0
}

impl<W> StageConfig<W> {
    /// The learning rate of step `step` (1-based) of the stage ([`Self::lr_final_fraction`]).
    pub fn lr_at(&self, step: u64) -> f64 {
        lr_at(self.lr, self.lr_final_fraction, step, self.iterations)
    }
}

/// `lr` decayed by a half cosine to `lr · final_fraction` over steps `1 ..= iterations`.
pub fn lr_at(lr: f64, final_fraction: f64, step: u64, iterations: u64) -> f64 {
    if iterations <= 1 || final_fraction == 1.0 {
        return lr;
    }
    let x = (step.clamp(1, iterations) - 1) as f64 / (iterations - 1) as f64;
    let cos = 0.5 * (1.0 + (std::f64::consts::PI * x).cos());
    lr * (final_fraction + (1.0 - final_fraction) * cos)
}

/// EGNet loss weights (paper: silhouette 100, ARAP 1500).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EgnetWeights {
    /// Silhouette term (paper 100).
    pub silhouette: f64,
    /// ARAP term (paper 1500, for millimetres at 350²; see [`TrainConfig::preset`] for the
    /// conversion).
    pub arap: f64,
    /// Rigid-part prior (not in the paper; 0 when absent): Σ_i r_i ‖y_i − v̂_i‖² in metres²
    /// over the canonical coarse vertices y (Eq. 2, D = 0) against the template v̂, with
    /// r_i = 1 on rigid vertices (skin, hair, shoes: the RIGID class of Sec. 3.3's rigidity)
    /// and 0 on garments, so EGNet leaves the body at skinning where images do not ask
    /// otherwise.
    #[serde(default)]
    pub rigid: f64,
}

/// Lighting loss weights (the paper's lighting loss is a single RGB term).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightingWeights {
    /// RGB rendering term (1).
    pub rgb: f64,
}

/// DeltaNet loss weights (paper: chroma 0.03775, silhouette 500, Laplacian 1e5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeltanetWeights {
    /// Chroma term (paper 0.03775), for colours on the paper's 0–255 scale: the images are
    /// 0–1 here, so the stage multiplies it by 255² (at 0.03775 on 0–1 colours the term was
    /// ~1e-5 of the loss and a chroma-trained DeltaNet no better than a silhouette-only one).
    pub chroma: f64,
    /// Silhouette term (paper 500).
    pub silhouette: f64,
    /// Laplacian term (paper 100000).
    pub laplacian: f64,
    /// Displacement penalty Σ‖d_i‖² in metres² (not in the paper: 0 in `paper`; see
    /// `DeltaConfig::displacement_weight`).
    #[serde(default)]
    pub displacement: f64,
}

/// The DeltaNet weights of the CPU presets: the paper's plus the displacement penalty (see
/// `DeltaConfig::displacement_weight`), which the sparse camera sampling of 2 cores needs.
fn cpu_delta(paper: DeltanetWeights) -> DeltanetWeights {
    DeltanetWeights {
        displacement: 1e6,
        ..paper
    }
}

/// TexNet loss weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TexnetWeights {
    /// Photometric L1 term (1).
    pub photometric: f64,
}

/// Paper learning rate of every stage.
pub const PAPER_LR: f64 = 1e-4;

fn stage<W>(iterations: u64, batch_size: usize, lr: f64, weights: W) -> StageConfig<W> {
    StageConfig {
        iterations,
        batch_size,
        lr,
        lr_final_fraction: 1.0,
        weights,
    }
}

/// `stage` with its learning rate decayed to a tenth by the last step (half cosine).
fn decayed<W>(stage: StageConfig<W>) -> StageConfig<W> {
    StageConfig {
        lr_final_fraction: 0.1,
        ..stage
    }
}

impl Preset {
    /// The preset's name as written in configs.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Tiny => "tiny",
            Preset::Demo => "demo",
            Preset::Paper => "paper",
        }
    }
}

impl TrainConfig {
    /// The defaults of `preset`. Loss weights are the paper's in every preset (see below for
    /// what the ARAP weight is in this code's units); iterations and batch sizes shrink for
    /// tiny and demo, whose learning rate is raised (1e-3) so the shortened schedules still
    /// move the weights.
    pub fn preset(preset: Preset) -> TrainConfig {
        // ARAP against silhouette, in this code's units. The paper's 1500 : 100 weighs an
        // L1 ARAP residual in millimetres against squared pixel distances at 350² with 40
        // cameras a step; here lengths are metres (ARAP ×1000 for the same shape), and the
        // silhouette sum per unit of 3D error scales with about the cube of the resolution
        // (squared distances × contour length) and with the cameras per step, so the same
        // balance is w_arap ≈ 1500 · 1000 · (r / 350)³ · (C / 40): tiny (64², 6 cameras)
        // 1.4e3, demo (128², 8 cameras) 1.5e4. Measured on the demo capture, seed 1, stage eg
        // alone: ARAP 2e4 against 1500 moved the test-motion gap ratio 0.856 → 0.835 (train
        // cameras) and 0.841 → 0.814 (held-out), and the body's point-to-surface error from
        // 0.61 to 0.22 mm above skinning's (clip capture, raw inputs). Demo uses 2e4 (see its
        // schedule below for the measurement on the continuous-take capture); tiny keeps
        // 1500, its derived value (2e4 there, ten times that, fell below skinning).
        // `paper` keeps the paper's literal values.
        let eg = EgnetWeights {
            silhouette: 100.0,
            arap: 1500.0,
            rigid: 0.0,
        };
        let li = LightingWeights { rgb: 1.0 };
        let de = DeltanetWeights {
            chroma: 0.03775,
            silhouette: 500.0,
            laplacian: 1e5,
            displacement: 0.0,
        };
        let tx = TexnetWeights { photometric: 1.0 };
        let (res, cams, every, lr) = match preset {
            Preset::Tiny => (64, 6, 100, 1e-3),
            Preset::Demo => (128, 8, 400, 1e-3),
            Preset::Paper => (512, 40, 5000, PAPER_LR),
        };
        let (egnet, lighting, deltanet, texnet) = match preset {
            // EGNet: 500 steps of 2 frames × 6 cameras at lr 3e-4, as in demo (measured on
            // the tiny capture: test-motion AMVIoU 0.4–0.75 points above skinning on the
            // training cameras and 0.2–0.65 on the held-out ones over seeds 1–5; at lr 1e-3
            // or with 4 cameras per step it gained less, 800 steps only 0.05–0.1 more, and
            // the earlier 50 steps at lr 1e-3 left it below skinning). Checkpoints every 100
            // steps: five per eg run.
            Preset::Tiny => (
                decayed(stage(500, 2, 3e-4, eg)),
                stage(20, 2, lr, li),
                stage(50, 2, 1e-4, cpu_delta(de.clone())),
                stage(20, 2, lr, tx),
            ),
            // EGNet: 2400 steps of 2 frames × 8 cameras at lr 3e-4 (measured on the demo
            // capture: test-motion AMVIoU 93.9 % against skinning's 93.2 %; at lr 1e-3 or with
            // 4 cameras per step it gains less, and 3000 × 8 frames × 12 cameras would take
            // about an hour on 2 cores), decayed to 3e-5 by a half cosine and ARAP at 2e4
            // (the conversion above). Measured on the continuous-take demo capture, seed 1,
            // stage eg alone with standardised inputs, test-motion gap ratio train / held-out
            // cameras: constant rate 0.783 / 0.770, decayed 0.731 / 0.724; ARAP 2e4 instead
            // of 1500 0.783 / 0.772 with the body's P2S 1.09 → 0.69 mm (skinning 0.43).
            // Lighting: 200 steps reach the loss 500 do (418 vs 428). DeltaNet: 600 steps of
            // 2 frames at lr 1e-4 with the displacement penalty (measured at 300 steps:
            // test-motion AMVIoU 93.97–94.23 % against eg's 93.98–94.22 %, static-texture MSE
            // 1681 against 1700 for a silhouette-only DeltaNet; without the penalty and at
            // lr 1e-3 DeltaNet moved vertices by 5–8 cm and lost 0.5 points).
            Preset::Demo => (
                decayed(stage(2400, 2, 3e-4, EgnetWeights { arap: 2e4, ..eg })),
                stage(200, 4, lr, li),
                stage(600, 2, 1e-4, cpu_delta(de.clone())),
                stage(1000, 4, lr, tx),
            ),
            Preset::Paper => (
                stage(360_000, 40, lr, eg),
                stage(30_000, 4, lr, li),
                stage(360_000, 8, lr, de),
                stage(720_000, 12, lr, tx),
            ),
        };
        TrainConfig {
            preset,
            schedule: Schedule::Default,
            seed: 0,
            data: DataConfig {
                capture: String::new(),
                resolution: res,
                cameras_per_step: cams,
                allow_outside_capture: false,
            },
            inputs: InputConfig {
                translation_frame: ddc_motion::TranslationFrame::Heading,
                standardise: true,
                standardise_delta: false,
            },
            checkpoints: CheckpointConfig { every, keep: 3 },
            egnet,
            lighting,
            deltanet,
            texnet,
        }
    }

    /// The defaults of `preset` on `schedule` ([`Schedule`]).
    pub fn preset_schedule(preset: Preset, schedule: Schedule) -> TrainConfig {
        let mut c = TrainConfig::preset(preset);
        c.schedule = schedule;
        if schedule == Schedule::Long && preset != Preset::Paper {
            c.egnet.iterations *= 5;
            c.egnet.lr_final_fraction = 0.1;
            c.deltanet.iterations *= 4;
            c.deltanet.lr_final_fraction = 0.1;
            c.texnet.iterations *= 4;
            c.texnet.lr_final_fraction = 0.1;
        }
        c
    }

    /// Parses a config: the preset named by its `preset` key (default `demo`) on the schedule
    /// its `schedule` key names (default `default`) with the file's values laid over it, then
    /// [`Self::validate`]d.
    pub fn from_toml_str(text: &str) -> Result<TrainConfig> {
        TrainConfig::from_toml_str_on(text, Schedule::Default)
    }

    /// [`Self::from_toml_str`] on `schedule` where the text has no `schedule` key.
    pub fn from_toml_str_on(text: &str, schedule: Schedule) -> Result<TrainConfig> {
        TrainConfig::from_toml_str_over(text, Preset::Demo, schedule)
    }

    /// The text laid over the defaults of `preset` on `schedule`, where it names no
    /// `preset` / `schedule` key of its own (`ddc train --preset P --config FILE`).
    pub fn from_toml_str_over(
        text: &str,
        preset: Preset,
        schedule: Schedule,
    ) -> Result<TrainConfig> {
        let user: toml::Table =
            toml::from_str(text).map_err(|e| TrainError::Config(e.to_string()))?;
        let preset = match user.get("preset") {
            None => preset,
            Some(v) => v
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| TrainError::Config(e.to_string()))?,
        };
        let schedule = match user.get("schedule") {
            None => schedule,
            Some(v) => v
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| TrainError::Config(e.to_string()))?,
        };
        let mut base = toml::Table::try_from(TrainConfig::preset_schedule(preset, schedule))
            .map_err(|e| TrainError::Config(e.to_string()))?;
        merge(&mut base, user);
        let cfg: TrainConfig = toml::Value::Table(base)
            .try_into()
            .map_err(|e: toml::de::Error| TrainError::Config(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The config as TOML (every key written; parses back to an equal config).
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| TrainError::Config(e.to_string()))
    }

    /// Reads a config file (a regular file of at most [`ddc_core::input::MAX_TEXT_BYTES`])
    /// with [`Self::from_toml_str`]; every error names the file: [`TrainError::Io`] when it
    /// cannot be read (missing, a device, too large, not UTF-8), [`TrainError::Config`]
    /// starting with its path otherwise.
    pub fn read_file(path: &std::path::Path) -> Result<TrainConfig> {
        TrainConfig::read_file_over(path, Preset::Demo, Schedule::Default)
    }

    /// [`Self::read_file`] with the file laid over `preset` on `schedule` where it names no
    /// `preset` / `schedule` key ([`Self::from_toml_str_over`]).
    pub fn read_file_over(
        path: &std::path::Path,
        preset: Preset,
        schedule: Schedule,
    ) -> Result<TrainConfig> {
        let text = ddc_core::input::read_text_bounded(path, ddc_core::input::MAX_TEXT_BYTES)
            .map_err(|e| TrainError::Io {
                path: path.to_path_buf(),
                message: format!("{}: {}", e.kind.as_str(), e.message),
            })?;
        TrainConfig::from_toml_str_over(&text, preset, schedule).map_err(|e| match e {
            TrainError::Config(m) => TrainError::Config(format!("{}: {m}", path.display())),
            other => other,
        })
    }
}

/// Lays `over` onto `base`, recursing into tables (so `[egnet.weights] arap = 1` keeps the
/// preset's silhouette weight).
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The message of the config error `text` gives; panics when it parses.
    #[track_caller]
    fn error_of(text: &str) -> String {
        match TrainConfig::from_toml_str(text) {
            Err(TrainError::Config(m)) => m,
            other => panic!("{text:?} gave {other:?}"),
        }
    }

    #[track_caller]
    fn names(text: &str, key: &str, range: &str) {
        let m = error_of(text);
        println!("{text:?}: {m}");
        assert!(m.contains(&format!("`{key}`")), "{text:?}: {m}");
        assert!(m.contains(range), "{text:?}: {m}");
    }

    #[test]
    fn integer_settings_outside_their_ranges_name_key_and_range() {
        let cases = [
            ("[data]\nresolution = 0", "data.resolution", "8–4096"),
            ("[data]\nresolution = 100000", "data.resolution", "8–4096"),
            (
                "[data]\ncameras_per_step = 0",
                "data.cameras_per_step",
                "1–1024",
            ),
            (
                "[data]\ncameras_per_step = 1000000000",
                "data.cameras_per_step",
                "1–1024",
            ),
            (
                "[checkpoints]\nevery = 0",
                "checkpoints.every",
                "1–1000000000",
            ),
            ("[checkpoints]\nkeep = 0", "checkpoints.keep", "1–1000"),
            (
                "[egnet]\niterations = 0",
                "egnet.iterations",
                "1–1000000000",
            ),
            (
                "[lighting]\niterations = 9000000000000",
                "lighting.iterations",
                "1–1000000000",
            ),
            (
                "[deltanet]\nbatch_size = 0",
                "deltanet.batch_size",
                "1–1024",
            ),
            (
                "[texnet]\nbatch_size = 1000000",
                "texnet.batch_size",
                "1–1024",
            ),
        ];
        for (text, key, range) in cases {
            names(text, key, range);
        }
    }

    #[test]
    fn learning_rates_and_weights_outside_their_ranges() {
        for v in ["0.0", "-1e-4", "nan", "inf", "10.0"] {
            names(&format!("[egnet]\nlr = {v}"), "egnet.lr", "(0, 1]");
        }
        for v in ["-1.0", "inf", "nan", "1e13"] {
            names(
                &format!("[deltanet.weights]\nlaplacian = {v}"),
                "deltanet.weights.laplacian",
                "0–1e12",
            );
        }
    }

    #[test]
    fn wrong_types_and_unknown_keys_name_the_key() {
        for (text, key) in [
            ("[data]\nresolution = -1", "resolution"),
            ("[data]\nresolution = \"big\"", "resolution"),
            ("[egnet]\nitrations = 3", "itrations"),
            ("seed = -4", "seed"),
        ] {
            let m = error_of(text);
            println!("{text:?}: {m}");
            assert!(m.contains(key), "{text:?}: {m}");
        }
    }

    #[test]
    fn every_preset_is_inside_every_range() {
        for p in [Preset::Tiny, Preset::Demo, Preset::Paper] {
            TrainConfig::preset(p).validate().unwrap();
        }
    }

    #[test]
    fn read_file_names_the_file() {
        let dir = std::env::temp_dir().join(format!("ddc-config-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("config.toml");
        std::fs::write(&p, "preset = \"tiny\"\n[egnet]\nbatch_size = 0\n").unwrap();
        let name = p.display().to_string();
        match TrainConfig::read_file(&p) {
            Err(TrainError::Config(m)) => assert!(m.starts_with(&name), "{m}"),
            other => panic!("{other:?}"),
        }
        for path in [dir.join("none.toml"), PathBuf::from("/dev/zero")] {
            let t = std::time::Instant::now();
            match TrainConfig::read_file(&path) {
                Err(e @ TrainError::Io { .. }) => {
                    println!("{e}");
                    assert!(
                        e.to_string().starts_with(&path.display().to_string()),
                        "{e}"
                    );
                }
                other => panic!("{other:?}"),
            }
            assert!(t.elapsed().as_secs_f64() < 1.0);
        }
        std::fs::write(&p, "preset = \"tiny\"\nseed = [\n").unwrap();
        let m = format!("{:?}", TrainConfig::read_file(&p));
        assert!(m.contains(&name) && m.contains("line 2"), "{m}");
        std::fs::write(&p, "preset = \"tiny\"\n").unwrap();
        assert_eq!(
            TrainConfig::read_file(&p).unwrap(),
            TrainConfig::preset(Preset::Tiny)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    use std::path::PathBuf;
}
