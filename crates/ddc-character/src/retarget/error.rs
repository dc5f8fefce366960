//! [`RetargetError`].

use ddc_core::InputError;

/// What can go wrong retargeting; every variant names the file, joint or bone at fault.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RetargetError {
    /// Reading a map or clip failed.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The source clip is unusable.
    #[error("{file}: {message}")]
    Source {
        /// The clip file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A TOML joint map does not parse.
    #[error("joint map {file}: {message}")]
    MapFile {
        /// The map file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// The map sends a source joint to a bone the target does not have.
    #[error("joint map {map}: source joint `{joint}` → bone `{bone}`, which the target skeleton does not have (its bones: {known})")]
    UnknownTargetBone {
        /// The map's origin.
        map: String,
        /// The source joint.
        joint: String,
        /// The missing target bone.
        bone: String,
        /// The target's bones, comma separated.
        known: String,
    },
    /// A map file names a source joint the clip does not have.
    #[error("joint map {map}: joint `{joint}` is not in {file}")]
    UnknownSourceJoint {
        /// The map's origin.
        map: String,
        /// The joint.
        joint: String,
        /// The clip file.
        file: String,
    },
    /// No joint of the clip drives any bone of the target.
    #[error("{file}: no joint drives a bone of the target through the map ({map}); the clip's joints: {joints}")]
    NothingMapped {
        /// The clip file.
        file: String,
        /// The map's origin.
        map: String,
        /// The clip's joint names, comma separated.
        joints: String,
    },
    /// No built-in rig names the clip's joints and no map was given.
    #[error("{file}: no built-in joint map (studio, cmu, mixamo, bandai-namco) fits the {side} joints ({joints}); give a TOML map")]
    NoRig {
        /// The file (or `target skeleton`).
        file: String,
        /// `source` or `target`.
        side: &'static str,
        /// Its joint names, comma separated.
        joints: String,
    },
    /// Leg length cannot be measured (the root at or below its lowest driven joint, and for the
    /// target also at or below the floor y = 0).
    #[error(
        "{file}: {side} leg length is {length} (the root must stand above its lowest driven joint{})",
        if *side == "target" { " or the floor y = 0" } else { "" }
    )]
    Legs {
        /// The clip file.
        file: String,
        /// `source` or `target`.
        side: &'static str,
        /// The measured length.
        length: f32,
    },
    /// A bad option value.
    #[error("retarget option {option}: {message}")]
    Option {
        /// The option.
        option: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The target skeleton is unusable.
    #[error("target skeleton: {0}")]
    Skeleton(String),
}
