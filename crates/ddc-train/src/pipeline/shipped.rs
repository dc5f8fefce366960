//! What a run ships: the character it was trained on and the plain weights of its newest `eg`
//! and `delta` checkpoints, as the runtime (`ddc-runtime`) evaluates them. The evaluation and
//! `ddc pose --run` read the networks only through here, so the path that is measured is the
//! path that ships.

use super::stage_loop::latest_checkpoint;
use super::train_delta::load_stage_delta;
use super::train_eg::load_stage_eg;
use super::train_light::latest_lighting;
use super::PipelineError;
use crate::capture::Capture;
use crate::run::RunDir;
use crate::stages::{DELTANET_WEIGHTS_FILE, EGNET_WEIGHTS_FILE};
use ddc_character::Character;
use ddc_sagc::{InputStandardisation, SagcnWeights};
use std::path::Path;

/// The trained networks of a run as plain weights, with the character they were trained on.
#[derive(Debug, Clone)]
pub struct TrainedWeights {
    /// The capture's character (template, skeleton, embedded graph).
    pub character: Character,
    /// EGNet of the newest `eg` checkpoint.
    pub egnet: SagcnWeights,
    /// DeltaNet of the newest `delta` checkpoint, when the run has one.
    pub deltanet: Option<SagcnWeights>,
}

/// Reads `dir/file`, the plain weights a checkpoint wrote; `None` when the checkpoint
/// predates plain weights.
fn read_plain(dir: &Path, file: &str) -> Result<Option<SagcnWeights>, PipelineError> {
    let path = dir.join(file);
    if !path.is_file() {
        return Ok(None);
    }
    SagcnWeights::load(&path)
        .map(Some)
        .map_err(|e| PipelineError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
}

/// The run's trained networks, `None` without an `eg` checkpoint. Each checkpoint's plain
/// weights file is read; a checkpoint written before checkpoints carried plain weights is
/// restored into its burn module and exported (running batch-norm statistics), in memory —
/// nothing is written into the run.
pub fn trained_weights(
    capture: &Capture,
    run: &RunDir,
) -> Result<Option<TrainedWeights>, PipelineError> {
    let Some((_, eg_dir)) = latest_checkpoint(&run.checkpoint_dir("eg"))? else {
        return Ok(None);
    };
    let character = capture.load_character(&ddc_character::load::LoadOptions::default())?;
    let egnet = match read_plain(&eg_dir, EGNET_WEIGHTS_FILE)? {
        Some(w) => w,
        None => load_stage_eg(capture, run)?.plain_weights()?,
    };
    let deltanet = match latest_checkpoint(&run.checkpoint_dir("delta"))? {
        None => None,
        Some((_, dir)) => match read_plain(&dir, DELTANET_WEIGHTS_FILE)? {
            Some(w) => Some(w),
            None => {
                let lighting = latest_lighting(run)?.ok_or_else(|| {
                    PipelineError::Invalid(format!(
                        "{}: a delta checkpoint without plain weights needs the light stage",
                        dir.display()
                    ))
                })?;
                Some(load_stage_delta(capture, run, &lighting)?.plain_weights()?)
            }
        },
    };
    Ok(Some(TrainedWeights {
        character,
        egnet,
        deltanet,
    }))
}

/// The input standardisations (μ, σ) EGNet and DeltaNet of the newest `eg` and `delta`
/// checkpoints were trained with, where they were (`[inputs] standardise`,
/// `standardise_delta`). They are folded into the plain weights already: this is the record
/// of them (e.g. for a bundle), not something to apply again.
pub fn trained_standardisation(
    run: &RunDir,
) -> Result<(Option<InputStandardisation>, Option<InputStandardisation>), PipelineError> {
    let read = |stage: &str, file: &str| -> Result<Option<InputStandardisation>, PipelineError> {
        match latest_checkpoint(&run.checkpoint_dir(stage))? {
            None => Ok(None),
            Some((_, dir)) => Ok(crate::stages::standardised::load(&dir.join(file))?),
        }
    };
    Ok((
        read("eg", crate::stages::eg::STANDARDISATION_FILE)?,
        read("delta", crate::stages::delta::STANDARDISATION_FILE)?,
    ))
}
