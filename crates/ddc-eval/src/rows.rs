//! The evaluation table: [`Method`] × [`EvalSplit`] → [`EvalRow`], and the gap ratio that
//! relates each row's AMVIoU to the `truth` ceiling and the `skinning` floor of its split.

use crate::geometry_error::GeometryError;
use ddc_train::capture::{MotionSplit, Split};

/// Which geometry (and shading) is evaluated.
///
/// A method with its own geometry is added by a variant, its entry in [`Method::ALL`] and
/// [`Method::name`], its shadings in [`Method::shadings`] and the code that poses it (the
/// evaluation's `SplitContext::geometry`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// The ground-truth meshes (synthetic captures' `groundTruth/`): the ceiling at the
    /// capture's resolution. Its geometry errors are 0 by definition and reported as `None`.
    Truth,
    /// The template posed by DQS alone.
    Skinning,
    /// EGNet's embedded deformation, then DQS (stage `eg`).
    Eg,
    /// EGNet and DeltaNet's per-vertex displacements (stage `delta`).
    EgDelta,
    /// The static texture with identity lighting on the run's finest learned geometry
    /// (`eg+delta`, or `eg` without a delta stage); texture metrics only.
    Static,
    /// The static texture under the fitted lighting on the same geometry as `static` (the
    /// texture numbers of `eg+delta`, or of `eg` without a delta stage).
    StaticLight,
    /// TexNet's dynamic texture, unlit as it was trained (stage `tex`), on the `eg+delta`
    /// geometry; texture metrics only.
    Dynamic,
    /// The embedded graph fitted by least squares to each ground-truth mesh, then DQS: the
    /// best the coarse character can represent (`ddc eval --oracle`, [`crate::graph_fit`]).
    GraphFit,
    /// EGNet trained supervised on the training motions' graph fits: the best a window model
    /// of EGNet's size predicts (`ddc eval --oracle`, [`crate::oracle`]).
    WindowOracle,
}

/// The lighting a method's geometry is shaded with for the texture metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lighting {
    /// The fitted table of stage `light` (rows without it get no texture metrics).
    Fitted,
    /// Identity lighting (no shading).
    Identity,
    /// TexNet's texture of the frame and camera, identity lighting (rows without a `tex`
    /// stage get no texture metrics).
    Dynamic,
}

impl Method {
    /// All methods, in table order.
    pub const ALL: [Method; 9] = [
        Method::Truth,
        Method::Skinning,
        Method::Eg,
        Method::EgDelta,
        Method::Static,
        Method::StaticLight,
        Method::Dynamic,
        Method::GraphFit,
        Method::WindowOracle,
    ];

    /// The method's name in the table: `truth`, `skinning`, `eg`, `eg+delta`, `static`,
    /// `static+light`, `dynamic`, `graph-fit`, `window-oracle`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Truth => "truth",
            Method::Skinning => "skinning",
            Method::Eg => "eg",
            Method::EgDelta => "eg+delta",
            Method::Static => "static",
            Method::StaticLight => "static+light",
            Method::Dynamic => "dynamic",
            Method::GraphFit => "graph-fit",
            Method::WindowOracle => "window-oracle",
        }
    }

    /// Position in [`Method::ALL`].
    pub fn index(self) -> usize {
        Method::ALL
            .iter()
            .position(|&m| m == self)
            .unwrap_or_default()
    }

    /// The rows this method's geometry is shaded for, and how. `finest`: the geometry is the
    /// run's finest learned one (`eg+delta`, or `eg` without a delta stage), which also gives
    /// the texture rows `static` (identity lighting), `static+light` (fitted lighting) and
    /// `dynamic` (TexNet); `skinning` has no texture rows; the texture rows are no geometry
    /// of their own.
    pub fn shadings(self, finest: bool) -> &'static [(Method, Lighting)] {
        const TEXTURES: [(Method, Lighting); 3] = [
            (Method::Static, Lighting::Identity),
            (Method::StaticLight, Lighting::Fitted),
            (Method::Dynamic, Lighting::Dynamic),
        ];
        const EG_FINEST: [(Method, Lighting); 4] = [
            (Method::Eg, Lighting::Fitted),
            TEXTURES[0],
            TEXTURES[1],
            TEXTURES[2],
        ];
        const EG_DELTA_FINEST: [(Method, Lighting); 4] = [
            (Method::EgDelta, Lighting::Fitted),
            TEXTURES[0],
            TEXTURES[1],
            TEXTURES[2],
        ];
        match (self, finest) {
            (Method::Truth, _) => &[(Method::Truth, Lighting::Fitted)],
            (Method::Skinning | Method::Static | Method::StaticLight | Method::Dynamic, _) => &[],
            (Method::Eg, true) => &EG_FINEST,
            (Method::Eg, false) => &[(Method::Eg, Lighting::Fitted)],
            (Method::EgDelta, true) => &EG_DELTA_FINEST,
            (Method::EgDelta, false) => &[(Method::EgDelta, Lighting::Fitted)],
            (Method::GraphFit, _) => &[(Method::GraphFit, Lighting::Fitted)],
            (Method::WindowOracle, _) => &[(Method::WindowOracle, Lighting::Fitted)],
        }
    }

    /// Whether the row is a texture row on another method's geometry (no AMVIoU or geometry
    /// errors of its own).
    pub fn is_texture_row(self) -> bool {
        matches!(self, Method::Static | Method::StaticLight | Method::Dynamic)
    }

    /// Whether the method's geometry is measured against the ground truth (vertex, P2S and
    /// acceleration errors): every posed method, not the truth itself.
    pub fn has_geometry_errors(self) -> bool {
        !(self == Method::Truth || self.is_texture_row())
    }
}

/// One cell of the split table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalSplit {
    /// Training, test or unseen-kind motions.
    pub motions: MotionSplit,
    /// Training or held-out cameras.
    pub cameras: Split,
}

impl EvalSplit {
    /// All six cells, train/train first; the two `unseen-kind` cells (motion kinds training
    /// never shows) last, reported apart from the headline test cells.
    pub const ALL: [EvalSplit; 6] = [
        EvalSplit::new(MotionSplit::Train, Split::Train),
        EvalSplit::new(MotionSplit::Train, Split::Test),
        EvalSplit::new(MotionSplit::Test, Split::Train),
        EvalSplit::new(MotionSplit::Test, Split::Test),
        EvalSplit::new(MotionSplit::UnseenKind, Split::Train),
        EvalSplit::new(MotionSplit::UnseenKind, Split::Test),
    ];

    /// The cell of `motions` × `cameras`.
    pub const fn new(motions: MotionSplit, cameras: Split) -> EvalSplit {
        EvalSplit { motions, cameras }
    }

    /// `train-motion/test-camera`, `test-motion/train-camera`, `unseen-kind/test-camera`, ….
    pub fn name(&self) -> String {
        let motions = match self.motions {
            MotionSplit::Train => "train-motion",
            MotionSplit::Test => "test-motion",
            MotionSplit::UnseenKind => "unseen-kind",
        };
        let cameras = if self.cameras == Split::Train {
            "train"
        } else {
            "test"
        };
        format!("{motions}/{cameras}-camera")
    }
}

/// One row of the evaluation table; `None` where a value does not apply.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalRow {
    /// The method evaluated.
    pub method: Method,
    /// The split it was evaluated on.
    pub split: EvalSplit,
    /// AMVIoU in percent.
    pub amviou: Option<f64>,
    /// (truth − method) / (truth − skinning) of the split's AMVIoU: 0 at the ground truth,
    /// 1 at skinning ([`gap_ratio`]).
    pub gap_ratio: Option<f64>,
    /// Texture MSE (0–255 scale) over the union of the rendered and the image silhouette.
    pub mse: Option<f64>,
    /// Texture MSE (0–255 scale) over the intersection of the two silhouettes: the texture
    /// alone, without the outline's error.
    pub mse_inner: Option<f64>,
    /// Texture SSIM (outside the union black in both images).
    pub ssim: Option<f64>,
    /// Mean over views of the PSNR (dB) of the union MSE: `10 log10(255² / mse)`.
    pub psnr: Option<f64>,
    /// Per-vertex distance to the ground truth, mm ([`crate::vertex_error`]). This and the
    /// next two are `None` without ground truth and on the `truth` and `static` rows.
    pub vertex_err_mm: Option<GeometryError>,
    /// Symmetric point-to-surface distance to the ground truth, mm ([`crate::p2s`]).
    pub p2s_mm: Option<GeometryError>,
    /// Per-vertex acceleration error, mm per frame² ([`crate::accel`]); also `None` when no
    /// evaluated frame has both neighbours in its motion.
    pub accel_err_mm: Option<GeometryError>,
    /// Frames × cameras evaluated.
    pub views: usize,
}

/// (truth − method) / (truth − skinning); `None` when one of the three is missing or
/// truth == skinning.
pub fn gap_ratio(truth: Option<f64>, skinning: Option<f64>, method: Option<f64>) -> Option<f64> {
    let (t, s, m) = (truth?, skinning?, method?);
    (t != s).then(|| (t - m) / (t - s))
}

/// Fills [`EvalRow::gap_ratio`] of every row from the `truth` and `skinning` rows of its
/// split.
pub fn fill_gap_ratios(rows: &mut [EvalRow]) {
    let amviou = |rows: &[EvalRow], method: Method, split: EvalSplit| {
        rows.iter()
            .find(|r| r.method == method && r.split == split)
            .and_then(|r| r.amviou)
    };
    for i in 0..rows.len() {
        let split = rows[i].split;
        let truth = amviou(rows, Method::Truth, split);
        let skinning = amviou(rows, Method::Skinning, split);
        rows[i].gap_ratio = gap_ratio(truth, skinning, rows[i].amviou);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gap_ratio_is_zero_at_truth_one_at_skinning() {
        assert_eq!(gap_ratio(Some(98.0), Some(94.0), Some(98.0)), Some(0.0));
        assert_eq!(gap_ratio(Some(98.0), Some(94.0), Some(94.0)), Some(1.0));
        assert_eq!(gap_ratio(Some(98.0), Some(94.0), Some(97.0)), Some(0.25));
        assert_eq!(gap_ratio(Some(98.0), Some(98.0), Some(97.0)), None);
        assert_eq!(gap_ratio(None, Some(94.0), Some(97.0)), None);
        assert_eq!(gap_ratio(Some(98.0), None, Some(97.0)), None);
        assert_eq!(gap_ratio(Some(98.0), Some(94.0), None), None);
    }

    #[test]
    fn method_names_and_indices() {
        for (i, m) in Method::ALL.into_iter().enumerate() {
            assert_eq!(m.index(), i, "{m:?}");
        }
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        assert_eq!(
            names,
            [
                "truth",
                "skinning",
                "eg",
                "eg+delta",
                "static",
                "static+light",
                "dynamic",
                "graph-fit",
                "window-oracle"
            ]
        );
        // Every row is shaded by at most one geometry, whichever is the finest (eg+delta in a
        // run with a delta stage, eg without one), and the texture rows by the finest.
        for finest in [Method::Eg, Method::EgDelta] {
            for m in Method::ALL {
                let from: Vec<Method> = Method::ALL
                    .into_iter()
                    .filter(|g| g.shadings(*g == finest).iter().any(|(r, _)| *r == m))
                    .collect();
                assert!(from.len() <= 1, "{m:?} shaded by {from:?}");
                if m.is_texture_row() {
                    assert_eq!(from, [finest], "{m:?}");
                }
            }
        }
    }
}
