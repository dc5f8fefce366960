//! The ground-truth files of a synthetic capture, kept apart from everything training reads:
//! the studio writes them, the evaluation reads them, and no other crate depends on this one,
//! so training code cannot name them.
//!
//! ```text
//! capture/groundTruth/
//!   ground_truth.toml     manifest: cloth parameters, capsules, garment / pinned vertices,
//!                         per-motion files and statistics, per-camera lighting (manifest)
//!   <motion>.gtmesh       per-frame positions of every template vertex (mesh)
//! ```
//!
//! Writers: [`write_mesh`], [`write_manifest`]. Readers: [`read_mesh`], [`read_manifest`] and
//! [`GroundTruth::load`] (the meshes of a capture's motions, by global frame index). Every
//! failure is a [`GroundTruthError`] naming the file and the line or field.

#![warn(missing_docs)]

pub mod error;
pub mod manifest;
pub mod mesh;
pub mod set;

pub use error::{DecodeError, GroundTruthError, Result};
pub use manifest::{
    parse_manifest, read_manifest, write_manifest, CapsuleRecord, ClothRecord, GroundTruthLight,
    GroundTruthManifest, GroundTruthMotion, MANIFEST_FILE, MANIFEST_FORMAT,
};
pub use mesh::{decode, encode, read_mesh, write_mesh, GroundTruthFile, MAGIC, MESH_EXTENSION};
pub use set::GroundTruth;
