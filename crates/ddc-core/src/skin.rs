//! Skinning weights.

use glam::Mat4;

/// Per-vertex skinning weights over a list of bones.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Skin {
    /// Bone names as the file lists them.
    pub bones: Vec<String>,
    /// The joint each bone follows, when the source binds bones to joints directly (glTF, BVH,
    /// synthetic characters). Empty for Skeletool `.skin` files, whose bone names are resolved
    /// against the skeleton by `ddc_character` (the last joint whose name before `_` matches).
    pub bone_joints: Vec<usize>,
    /// Per vertex, `(bone index, weight)` pairs in file order: `[N][≤ 6]`. The first pair is the
    /// sign reference for dual-quaternion blending.
    pub influences: Vec<Vec<(u16, f32)>>,
    /// Inverse bind matrices per bone (world → bone at bind time), when the source gives them
    /// (glTF). Empty: bind transforms come from the rest pose.
    pub inverse_bind: Vec<Mat4>,
}
