//! Readers and writers for every file format ddc touches. Units are converted to SI (metres,
//! radians) here, at the boundary, and nowhere else. Every reader returns
//! [`ddc_core::InputError`] naming the file, the line (or glTF accessor) and the field; no
//! reader panics on bad input and no writer leaves a half-written file (every writer goes
//! through [`ddc_core::atomic`]).
#![warn(missing_docs)]

pub mod bvh;
pub mod capture;
pub mod gltf_import;
pub mod gltf_morph;
pub mod obj;
pub mod ply;
pub mod skeletool;
pub mod text;

pub use ddc_core::{ErrorKind, InputError, Location};
