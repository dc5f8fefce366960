//! Reading a capture for training: the Skeletool character, calibration and motions, the
//! per-camera images and foreground masks, and the masks' distance images (paper Sec. 3.2:
//! masks → distance transforms `D_c`), all at the training resolution.
//!
//! Layouts (`ddc_formats::capture`, the one definition ddc-studio writes): a folder with
//! `capture.toml`, or a DynaCap-style folder with one `.calibration`, one `.character`,
//! `.motion` files and the `images/<c>/image_c_<c>_f_<f>.<png|jpg>` and
//! `foregroundSegmentation/<c>/…` folders, where every frame and camera is training data.
//!
//! Training never reads `groundTruth/`: every file access goes through [`PathGuard`], which
//! refuses paths under it with `CaptureLayoutError::GroundTruth` (wrapped in
//! [`CaptureError::Layout`]); this crate does not depend on
//! the ground-truth format at all. Held-out frames and cameras are loaded only when
//! [`LoadOptions`] asks for [`MotionSplit::Test`] / [`MotionSplit::UnseenKind`] motions or
//! [`Split::Test`] cameras (evaluation code).
//!
//! [`check_capture`] checks a capture whole (every split, camera, motion and view) before a
//! run or an evaluation starts.
//!
//! ```no_run
//! use ddc_train::capture::{Capture, LoadOptions, Rng};
//! # fn main() -> Result<(), ddc_train::capture::CaptureError> {
//! let cap = Capture::open("capture".as_ref(), &LoadOptions { resolution: Some(64), ..Default::default() })?;
//! let mut rng = Rng::new(0);
//! let step = cap.sample(&mut rng, 4, 40)?;              // 4 frames, up to 40 cameras
//! let window = cap.window(step.frames[0])?;              // S_{t-2}, S_{t-1}, S_t
//! let view = cap.view(step.cameras[0], step.frames[0])?; // image, mask, D_c
//! # Ok(()) }
//! ```

pub mod check;
pub mod distance;
pub mod error;
pub mod fingerprint;
pub mod loader;
pub mod resample;
pub mod rng;

pub use check::{check_capture, CheckOptions, CheckReport};
pub use ddc_formats::capture::{
    CaptureManifest, Layout, ManifestMotion, MotionSplit, PathGuard, GROUND_TRUTH_DIR,
    MANIFEST_FILE,
};
pub use distance::CacheStats;
pub use error::{CaptureError, Result};
pub use fingerprint::capture_fingerprint;
pub use loader::{
    Capture, CaptureCamera, CaptureMotion, FrameRef, LoadOptions, MotionWindow, Split, StepSample,
    View,
};
pub use rng::Rng;
