//! What the stages share about input standardisation (`ddc_sagc::InputStandardisation`): a
//! network trained on standardised inputs exports plain weights for raw inputs (the
//! standardisation folded into its first layer), and its checkpoint keeps μ and σ as JSON so
//! a resumed stage trains on the same inputs.

use std::path::Path;

use ddc_learn::nets::Sagcn;
use ddc_sagc::{InputStandardisation, SagcnWeights};

use super::{io, StageError};

/// `standardisation` if it fits an input of `nodes` · `features` values (`what` names the
/// input in the error).
pub(crate) fn checked(
    standardisation: Option<InputStandardisation>,
    nodes: usize,
    features: usize,
    what: &str,
) -> Result<Option<InputStandardisation>, StageError> {
    if let Some(s) = &standardisation {
        let len = nodes * features;
        if s.features != features || s.mean.len() != len || s.scale.len() != len {
            return Err(StageError::Config(format!(
                "input standardisation of {} · {} values for {what} of {nodes} · {features}",
                s.nodes(),
                s.features
            )));
        }
    }
    Ok(standardisation)
}

/// `x: [B, N·H]` standardised in place, where there is a standardisation.
pub(crate) fn apply(standardisation: Option<&InputStandardisation>, x: &mut [f32]) {
    if let Some(s) = standardisation {
        s.apply(x);
    }
}

/// The plain weights of `net` for raw inputs (exporting syncs batch norm's running
/// statistics).
pub(crate) fn plain_weights(
    net: &Sagcn,
    standardisation: Option<&InputStandardisation>,
) -> Result<SagcnWeights, StageError> {
    let weights = net.plain_weights()?;
    match standardisation {
        None => Ok(weights),
        Some(s) => s
            .fold(&weights, net.input.topology())
            .map_err(|e| StageError::Config(format!("folding the standardisation: {e}"))),
    }
}

/// Writes `standardisation` (if any) to `path`, atomically.
pub(crate) fn save(
    standardisation: Option<&InputStandardisation>,
    path: &Path,
) -> Result<(), StageError> {
    if let Some(s) = standardisation {
        let text = serde_json::to_vec(s).map_err(|e| io::error(path, &e))?;
        ddc_core::atomic::write_atomic_bytes(path, &text).map_err(|e| io::error(path, &e))?;
    }
    Ok(())
}

/// What [`save`] wrote to `path`; `None` when there is no such file (a network trained on raw
/// inputs).
pub(crate) fn load(path: &Path) -> Result<Option<InputStandardisation>, StageError> {
    match std::fs::read(path) {
        Ok(bytes) => Ok(Some(
            serde_json::from_slice(&bytes).map_err(|e| io::error(path, &e))?,
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io::error(path, &e)),
    }
}
