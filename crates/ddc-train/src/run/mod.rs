//! Training runs of the geometry stages: the config ([`config`], presets tiny / demo /
//! paper), the run folder ([`folder`]: `config.toml`, `metrics.jsonl`, checkpoints, plots),
//! the checkpoint folder layout ([`checkpoint`]) and loss plots ([`plot`]). The stage loop
//! that fills a run is [`crate::pipeline::stage_loop`].

pub mod checkpoint;
pub mod config;
pub mod error;
pub mod folder;
pub mod limits;
pub mod plot;

pub use checkpoint::{
    checkpoint_path, list_checkpoints, newest_intact_checkpoint, seal_checkpoint,
    verify_checkpoint, SEAL_FILE,
};
pub use config::{
    CheckpointConfig, DataConfig, DeltanetWeights, EgnetWeights, InputConfig, LightingWeights,
    Preset, Schedule, StageConfig, TexnetWeights, TrainConfig, PAPER_LR,
};
pub use error::{Result, TrainError};
pub use folder::{RunDir, StepRecord, FINGERPRINT_FILE};
pub use plot::{plot_stage, write_loss_plot};
