//! [`MotionInputs`]: window → normalisation → network inputs for one character, the whole of
//! paper Sec. 3.2 / 3.3.1 / 3.5.1 behind one type, for training data and the real-time loop.
//!
//! Offline (a recorded motion): [`MotionInputs::geometry_into`] with `frames` and `t`.
//! Streaming (one new pose per frame): [`InputWorkspace::push`] then
//! [`MotionInputs::geometry_from_workspace_into`]; the first pushed pose pads the window.

use crate::error::Result;
use crate::fc::FcLayout;
use crate::features::{
    delta_len, eg_len, geometry_features_into, pose_window_into, FeatureConfig, FeatureWorkspace,
};
use crate::normalise::{NormaliseConfig, Normaliser, Target};
use crate::posed::{self, PosedFrame};
use crate::root::RootDofs;
use crate::window::Window;
use ddc_character::Character;
use glam::Vec3;

/// The paper's window length: F = 2 frames before the current one.
pub const DEFAULT_FRAMES_BEFORE: usize = 2;

/// Builds the network inputs of one character (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct MotionInputs {
    frames_before: usize,
    features: FeatureConfig,
    normaliser: Normaliser,
    fc: FcLayout,
    dof_count: usize,
    /// The joint below which the geometry normalisation is one rigid transform
    /// (`posed::root_joint`), where posed frames can be re-used across windows.
    root_joint: Option<usize>,
}

/// Scratch of [`MotionInputs`]: the raw and the two normalised windows plus the feature
/// buffers. Reuse it across frames (nothing is allocated per frame).
#[derive(Debug, Clone)]
pub struct InputWorkspace {
    /// The raw window M_t `[(F+1), D]`.
    pub raw: Window,
    /// M̂_t, geometry-normalised.
    pub geometry: Window,
    /// M̃_t, texture-normalised.
    pub texture: Window,
    /// Posing scratch.
    pub features: FeatureWorkspace,
}

impl InputWorkspace {
    /// Streaming: appends the current pose `dofs: [≤ D]` to the raw window.
    pub fn push(&mut self, dofs: &[f32]) -> Result<()> {
        self.raw.push(dofs)
    }
}

impl MotionInputs {
    /// With root DOFs detected from the skeleton ([`RootDofs::detect`]) and the FC layout
    /// without the global DOFs.
    pub fn new(
        character: &Character,
        frames_before: usize,
        features: FeatureConfig,
        normalise: NormaliseConfig,
    ) -> Result<MotionInputs> {
        let root = RootDofs::detect(&character.skeleton)?;
        Self::with_root(character, frames_before, features, normalise, root)
    }

    /// With explicit root DOFs.
    pub fn with_root(
        character: &Character,
        frames_before: usize,
        features: FeatureConfig,
        normalise: NormaliseConfig,
        root: RootDofs,
    ) -> Result<MotionInputs> {
        let d = character.dof_count();
        let fc = FcLayout::without_global(d, &root);
        let root_joint = posed::root_joint(character, &root);
        let normaliser = Normaliser::new(&character.skeleton, root, normalise)?;
        Ok(MotionInputs {
            frames_before,
            features,
            normaliser,
            fc,
            dof_count: d,
            root_joint,
        })
    }

    /// Replaces the FC-baseline layout (e.g. [`FcLayout::all`]).
    pub fn with_fc_layout(mut self, fc: FcLayout) -> Result<MotionInputs> {
        crate::error::check_len("fc layout dofs (D)", self.dof_count, fc.dof_count())?;
        self.fc = fc;
        Ok(self)
    }

    /// F.
    pub fn frames_before(&self) -> usize {
        self.frames_before
    }

    /// The normaliser (and through it the root DOFs).
    pub fn normaliser(&self) -> &Normaliser {
        &self.normaliser
    }

    /// The feature options.
    pub fn feature_config(&self) -> &FeatureConfig {
        &self.features
    }

    /// The FC-baseline layout.
    pub fn fc_layout(&self) -> &FcLayout {
        &self.fc
    }

    /// A workspace sized for `character` and this F.
    pub fn workspace(&self, character: &Character) -> InputWorkspace {
        let w = Window::new(self.frames_before, self.dof_count);
        InputWorkspace {
            raw: w.clone(),
            geometry: w.clone(),
            texture: w,
            features: FeatureWorkspace::new(character),
        }
    }

    /// K · 6(F+1).
    pub fn eg_len(&self, character: &Character) -> usize {
        eg_len(character, self.frames_before)
    }

    /// N · 3(F+1).
    pub fn delta_len(&self, character: &Character) -> usize {
        delta_len(character, self.frames_before)
    }

    /// (F+1) · D'.
    pub fn fc_len(&self) -> usize {
        self.fc.input_len(self.frames_before)
    }

    /// Whether windows can be built from frames posed once ([`Self::pose_frame_into`],
    /// [`Self::geometry_from_posed_into`]): the root DOFs drive one chain of joints above every
    /// skinned bone (`ddc_motion::posed`).
    pub fn reuses_posed_frames(&self) -> bool {
        self.root_joint.is_some()
    }

    fn root_joint(&self) -> Result<usize> {
        self.root_joint.ok_or_else(|| {
            crate::MotionError::Root(
                "the root DOFs do not drive one chain above every skinned bone: windows \
                 cannot re-use posed frames"
                    .into(),
            )
        })
    }

    /// Poses the raw frame `dofs: [≤ D]` once, for every window that contains it. No
    /// allocation. Errors where [`Self::reuses_posed_frames`] does not hold.
    pub fn pose_frame_into(
        &self,
        character: &Character,
        dofs: &[f32],
        out: &mut PosedFrame,
    ) -> Result<()> {
        posed::pose_frame_into(character, &self.features, self.root_joint()?, dofs, out)
    }

    /// M_eg and M_delta of the raw window in `ws.raw` whose rows are the frames `posed`
    /// (oldest first, each from [`Self::pose_frame_into`] of the same DOFs): one FK pass and a
    /// rigid transform per frame instead of skinning. Equals
    /// [`Self::geometry_from_workspace_into`] up to float rounding. No allocation.
    pub fn geometry_from_posed_into(
        &self,
        character: &Character,
        ws: &mut InputWorkspace,
        posed: &[&PosedFrame],
        eg: &mut [f32],
        delta: &mut [f32],
    ) -> Result<()> {
        let root_joint = self.root_joint()?;
        self.normaliser
            .normalise_into(&ws.raw, Target::Geometry, &mut ws.geometry)?;
        posed::features_from_posed_into(
            character,
            &self.features,
            root_joint,
            &ws.geometry,
            posed,
            &mut ws.features,
            eg,
            delta,
        )
    }

    /// M_eg `[K, 6(F+1)]` and M_delta `[N, 3(F+1)]` of frame `t` of `frames: [T][≤ D]`.
    pub fn geometry_into(
        &self,
        character: &Character,
        frames: &[Vec<f32>],
        t: usize,
        ws: &mut InputWorkspace,
        eg: &mut [f32],
        delta: &mut [f32],
    ) -> Result<()> {
        ws.raw.fill(frames, t)?;
        self.geometry_from_workspace_into(character, ws, eg, delta)
    }

    /// M_eg and M_delta of the raw window already in `ws.raw` (streaming path).
    pub fn geometry_from_workspace_into(
        &self,
        character: &Character,
        ws: &mut InputWorkspace,
        eg: &mut [f32],
        delta: &mut [f32],
    ) -> Result<()> {
        self.normaliser
            .normalise_into(&ws.raw, Target::Geometry, &mut ws.geometry)?;
        geometry_features_into(
            character,
            &ws.geometry,
            &self.features,
            &mut ws.features,
            eg,
            delta,
        )
    }

    /// (M_eg, M_delta) of frame `t`, allocating.
    pub fn geometry(
        &self,
        character: &Character,
        frames: &[Vec<f32>],
        t: usize,
    ) -> Result<(Vec<f32>, Vec<f32>)> {
        let mut ws = self.workspace(character);
        let mut eg = vec![0.0; self.eg_len(character)];
        let mut delta = vec![0.0; self.delta_len(character)];
        self.geometry_into(character, frames, t, &mut ws, &mut eg, &mut delta)?;
        Ok((eg, delta))
    }

    /// The template posed by the texture-normalised window M̃_t of frame `t`:
    /// `out: [(F+1)·N]`, frame-major (TexNet's normal maps are rendered from these).
    pub fn texture_poses_into(
        &self,
        character: &Character,
        frames: &[Vec<f32>],
        t: usize,
        ws: &mut InputWorkspace,
        out: &mut [Vec3],
    ) -> Result<()> {
        ws.raw.fill(frames, t)?;
        self.normaliser
            .normalise_into(&ws.raw, Target::Texture, &mut ws.texture)?;
        pose_window_into(
            character,
            &ws.texture,
            self.features.skinning,
            &mut ws.features,
            out,
        )
    }

    /// The FC-baseline input `[(F+1)·D']` of frame `t` (geometry-normalised DOFs).
    pub fn fc_into(
        &self,
        frames: &[Vec<f32>],
        t: usize,
        ws: &mut InputWorkspace,
        out: &mut [f32],
    ) -> Result<()> {
        ws.raw.fill(frames, t)?;
        self.normaliser
            .normalise_into(&ws.raw, Target::Geometry, &mut ws.geometry)?;
        self.fc.features_into(&ws.geometry, out)
    }
}
