//! The capture layout: the files a capture folder consists of, written by ddc-studio and read
//! by the training loader from this one definition.
//!
//! - [`manifest`]: `capture.toml` (format `ddc-capture-1`), the schema both sides use;
//! - [`layout`]: where the files are, from the manifest or DynaCap-style discovery (one
//!   `.calibration`, one `.character`, `.motion` files, `images/<c>/image_c_<c>_f_<f>.<png|jpg>`
//!   and `foregroundSegmentation/<c>/…`), and the view file names;
//! - [`guard`]: the [`PathGuard`] every file the loader opens passes through, which refuses
//!   anything under `groundTruth/` ([`GROUND_TRUTH_DIR`]) with
//!   [`CaptureLayoutError::GroundTruth`], and refuses paths that the capture's files name
//!   outside the capture ([`CaptureLayoutError::OutsideCapture`]) unless told otherwise;
//! - [`references`]: every file a character (Skeletool or glTF), mesh, material, glTF buffer
//!   or texture names, checked by the guard before any reader opens it.
//!
//! ```text
//! capture/
//!   capture.toml                      optional manifest (DynaCap-style folders have none)
//!   cameras.calibration               Skeletool calibration
//!   character/actor.character         Skeletool character and the files it names
//!   motions/<name>.motion             DOFs per frame, frame ids = global frame indices
//!   images/<c>/image_c_<c>_f_<f>.png  RGB
//!   foregroundSegmentation/<c>/image_c_<c>_f_<f>.png   masks
//!   groundTruth/                      evaluation only: never opened through the guard
//! ```

#![warn(missing_docs)]

pub mod error;
pub mod guard;
pub mod layout;
pub mod manifest;
pub mod references;

pub use error::{CaptureLayoutError, Result};
pub use guard::{PathGuard, GROUND_TRUTH_DIR, LOG_LIMIT};
pub use layout::{
    view_extension, view_file_name, view_path, Layout, CACHE_DIR, IMAGES_DIR, MASKS_DIR,
    VIEW_EXTENSIONS,
};
pub use manifest::{
    parse_manifest, read_manifest, write_manifest, CaptureManifest, ManifestMotion, MotionSplit,
    MANIFEST_FILE, MANIFEST_FORMAT,
};
pub use references::guard_character;
