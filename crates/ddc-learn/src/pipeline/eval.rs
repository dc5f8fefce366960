//! Silhouette evaluation of the geometry on the four splits (train/test motion × train/test
//! camera): AMVIoU in percent, the mean over frames and cameras of the IoU of the rendered
//! model mask and the capture's foreground mask (paper Sec. 4.4.1).

use super::train_eg::{latest_checkpoint, load_stage_eg};
use super::{motion_inputs, PipelineError};
use crate::capture::{Capture, LoadOptions, Split};
use crate::stages::EgSample;
use crate::train::RunDir;
use ddc_character::Skinning;
use ddc_core::glam::Vec3;
use ddc_render::metrics::iou;
use ddc_render::{rasterize, RasterOptions};
use std::path::Path;

/// Which geometry is rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The template posed by DQS alone.
    Skinning,
    /// EGNet's embedded deformation, then DQS (stage `eg`).
    Eg,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Skinning => "skinning",
            Method::Eg => "eg",
        }
    }
}

/// One cell of the split table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalSplit {
    pub motions: Split,
    pub cameras: Split,
}

impl EvalSplit {
    /// All four cells, train/train first.
    pub const ALL: [EvalSplit; 4] = [
        EvalSplit {
            motions: Split::Train,
            cameras: Split::Train,
        },
        EvalSplit {
            motions: Split::Train,
            cameras: Split::Test,
        },
        EvalSplit {
            motions: Split::Test,
            cameras: Split::Train,
        },
        EvalSplit {
            motions: Split::Test,
            cameras: Split::Test,
        },
    ];

    /// `train-motion/test-camera` etc.
    pub fn name(&self) -> String {
        let s = |x: Split| if x == Split::Train { "train" } else { "test" };
        format!("{}-motion/{}-camera", s(self.motions), s(self.cameras))
    }
}

/// One row of the evaluation table.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalRow {
    pub method: Method,
    pub split: EvalSplit,
    /// AMVIoU in percent.
    pub amviou: f64,
    /// Frames × cameras evaluated.
    pub views: usize,
}

/// AMVIoU of skinning and (when `run` has a stage-`eg` checkpoint) of `eg` on every split
/// the capture has, every `stride`-th frame, all cameras of the split.
pub fn evaluate_silhouettes(
    data: &Path,
    run: &RunDir,
    stride: usize,
) -> Result<Vec<EvalRow>, PipelineError> {
    let stride = stride.max(1);
    let train = super::train_eg::open_training_capture(data, run)?;
    let stage = match latest_checkpoint(&run.checkpoint_dir("eg"))? {
        Some(_) => Some(load_stage_eg(&train, run)?),
        None => None,
    };
    // The stage owns the character it was trained on; load it only without a stage.
    let loaded;
    let character = match &stage {
        Some(stage) => stage.character(),
        None => {
            loaded = train.load_character(&ddc_character::load::LoadOptions::default())?;
            &loaded
        }
    };
    let inputs = motion_inputs(character)?;
    let mut rows = Vec::new();
    for split in EvalSplit::ALL {
        let options = LoadOptions {
            frames: split.motions,
            cameras: split.cameras,
            resolution: Some(run.config().data.resolution),
            cache_dir: Some(run.cache_dir()),
            ..LoadOptions::default()
        };
        // A capture without held-out motions or cameras has no such cell.
        let Ok(capture) = Capture::open(data, &options) else {
            continue;
        };
        if capture.frames().is_empty() || capture.cameras().is_empty() {
            continue;
        }
        let mut sums = [(0.0f64, 0usize); 2];
        for f in (0..capture.frames().len()).step_by(stride) {
            let window = capture.window(f)?;
            let dofs = &window.dofs[2];
            let skinned = character.pose(dofs, Skinning::Dqs)?;
            let eg = match &stage {
                Some(stage) => {
                    let frames = window.dofs.to_vec();
                    let (features, _) = inputs.geometry(character, &frames, frames.len() - 1)?;
                    let sample = EgSample {
                        features,
                        dofs: dofs.clone(),
                        z: Vec3::ZERO,
                    };
                    let v = stage.coarse_vertices(&[sample])?;
                    let flat: Vec<f32> = v
                        .into_data()
                        .try_into_vec::<f32>()
                        .map_err(|e| PipelineError::Invalid(format!("{e:?}")))?;
                    Some(
                        flat.chunks(3)
                            .map(|c| Vec3::new(c[0], c[1], c[2]))
                            .collect::<Vec<_>>(),
                    )
                }
                None => None,
            };
            for c in 0..capture.cameras().len() {
                let view = capture.view(c, f)?;
                let camera = &capture.cameras()[c].camera;
                for (m, verts) in [Some(&skinned), eg.as_ref()].into_iter().enumerate() {
                    let Some(verts) = verts else { continue };
                    let raster = rasterize(
                        camera,
                        verts,
                        &character.mesh.faces,
                        &RasterOptions::default(),
                    );
                    let value = iou(&raster.mask(), &view.mask)
                        .map_err(|e| PipelineError::Invalid(e.to_string()))?;
                    sums[m].0 += value;
                    sums[m].1 += 1;
                }
            }
        }
        for (m, method) in [Method::Skinning, Method::Eg].into_iter().enumerate() {
            let (sum, n) = sums[m];
            if n > 0 {
                rows.push(EvalRow {
                    method,
                    split,
                    amviou: 100.0 * sum / n as f64,
                    views: n,
                });
            }
        }
    }
    Ok(rows)
}
