//! The oracle's two methods inside the evaluation's frame loop.

use super::Oracle;
use crate::error::EvalError;
use crate::eval::Geometries;
use crate::rows::Method;
use ddc_character::Character;
use ddc_core::glam::Vec3;
use ddc_runtime::{GeometryRuntime, NetSource, RuntimeOptions};
use std::sync::Mutex;

/// The oracle's methods in the evaluation: its fits, and its EGNet in one runtime per rayon
/// thread (posed like `eg`: plain weights, batch norm with its running statistics).
pub(crate) struct OracleRuns<'a> {
    oracle: &'a Oracle,
    runtimes: Vec<Mutex<GeometryRuntime>>,
}

impl<'a> OracleRuns<'a> {
    /// Runtimes of the oracle's EGNet for `character`, one per rayon thread, normalising the
    /// motion windows as the run's inputs do (`normalise`: what the oracle was trained on).
    pub(crate) fn new(
        oracle: &'a Oracle,
        character: &Character,
        normalise: ddc_motion::NormaliseConfig,
    ) -> Result<Self, EvalError> {
        let runtimes = (0..rayon::current_num_threads().max(1))
            .map(|_| {
                GeometryRuntime::new(
                    character.clone(),
                    NetSource::Weights(&oracle.egnet),
                    None,
                    RuntimeOptions {
                        normalise,
                        ..RuntimeOptions::default()
                    },
                )
                .map(Mutex::new)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(OracleRuns { oracle, runtimes })
    }

    /// Appends the `graph-fit` geometry `[N]` of frame `frame_id` of motion `name` (where it
    /// has ground truth `truth: [N]`; the oracle's fit, or one made now for a frame it did not
    /// fit) and the `window-oracle` geometry of row `row` of `motion: [T][D]`.
    pub(crate) fn push(
        &self,
        name: &str,
        frame_id: i64,
        truth: Option<&[Vec3]>,
        motion: &[Vec<f32>],
        row: usize,
        out: &mut Geometries,
    ) -> Result<(), EvalError> {
        let dofs = motion.get(row).ok_or_else(|| {
            EvalError::Invalid(format!("{name}: motion row {row} of {}", motion.len()))
        })?;
        if let Some(truth) = truth {
            let fitter = &self.oracle.fitter;
            let posed = match self.oracle.fit(name, frame_id) {
                Some(fit) => fitter.pose(dofs, fit)?,
                None => fitter.pose(dofs, &fitter.fit(dofs, truth)?)?,
            };
            out.push((Method::GraphFit, posed));
        }
        let slot = rayon::current_thread_index().unwrap_or(0) % self.runtimes.len();
        let mut rt = self.runtimes[slot]
            .lock()
            .map_err(|_| EvalError::Invalid("a runtime panicked".into()))?;
        out.push((Method::WindowOracle, rt.frame(motion, row)?.to_vec()));
        Ok(())
    }
}
