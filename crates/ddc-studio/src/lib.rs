//! The synthetic capture studio: a procedural character with a loose skirt, a motion library,
//! cloth-simulated 3D ground truth, a calibrated camera dome with per-camera lighting, and a
//! dataset writer producing a DynaCap-style capture (Skeletool files, images, masks) plus a
//! separate `groundTruth/` folder that only evaluation reads.

pub mod body;
pub mod cameras;
pub mod character;
pub mod cloth;
pub mod dataset;
pub mod dynamics;
pub mod error;
pub mod gt;
pub mod manifest;
pub mod motions;
pub mod preset;
pub mod render;
pub mod rig;
pub mod rng;
pub mod texture;
pub mod tube;
pub mod weights;

pub use character::{procedural_character, Character};
pub use dataset::{synth, synth_character, FilmOptions, NamedMotion, Progress, Stage, SynthReport};
pub use error::{Result, StudioError};
pub use preset::{Preset, PresetParams};
