//! Training runs of the geometry stages: the config ([`config`], presets tiny / demo /
//! paper), the run folder ([`run`]: `config.toml`, `metrics.jsonl`, checkpoints, plots),
//! atomic resumable checkpoints ([`checkpoint`]: model, optimiser and RNG state), the generic
//! stage loop ([`stage::run_stage`]) and loss plots ([`plot`]). The stage maths (EGNet,
//! lighting, DeltaNet step functions) plug into `run_stage` as closures.

pub mod checkpoint;
pub mod config;
pub mod error;
pub mod plot;
pub mod run;
pub mod stage;

pub use checkpoint::{list_checkpoints, load_checkpoint, save_checkpoint, CheckpointState};
pub use config::{
    CheckpointConfig, DataConfig, DeltanetWeights, EgnetWeights, LightingWeights, Preset,
    StageConfig, TexnetWeights, TrainConfig, PAPER_LR,
};
pub use error::{Result, TrainError};
pub use plot::{plot_stage, write_loss_plot};
pub use run::{RunDir, StepRecord};
pub use stage::{
    params_finite, run_stage, Control, NoProgress, Progress, StageOutcome, StageSpec, StepContext,
    StepLoss, StepReport,
};
