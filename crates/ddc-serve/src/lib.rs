//! `ddc serve`: a local web viewer of a trained character. An axum server poses the character
//! through the burn-free geometry runtime (`ddc-runtime`) and serves a three.js page, embedded
//! in the binary with three.js itself so that it works offline, with a slider per DOF, the
//! capture's motions, play/pause, an orbit camera and a frames-per-second readout.
//!
//! ```text
//! Model (character, EGNet/DeltaNet weights, options, motions)
//!   ─► RuntimePool (a few GeometryRuntimes, evaluated on blocking threads)
//!   ─► Router: GET  /                     the page (index.html, app.js, /assets/three…)
//!              GET  /api/character        DOFs (name, min, max, rest value), motions, sizes
//!              GET  /api/mesh             topology: faces [F, 3], uvs [U, 2], face_uvs [F, 3]
//!              GET  /api/texture.png      the static texture (404 without one)
//!              POST /api/pose             {"dofs": [D]} or {"motion": NAME, "frame": N}
//!                                         → posed, deformed vertices [N, 3]
//!              GET  /api/stream?motion=…  WebSocket: one binary message per frame
//! ```
//!
//! Wire formats (documented in [`api`] and [`stream`]): `POST /api/pose` answers JSON
//! `{"vertices": N, "frame": t, "positions": [x0, y0, z0, x1, …]}` by default, or the
//! positions alone as little-endian `f32` `[N, 3]` when the request's `Accept` header names
//! `application/octet-stream` (what the page uses). Each WebSocket frame is a `u32` frame
//! index followed by the positions, all little-endian. Every error is a 4xx (or 5xx for a
//! failure of the server itself) with a JSON body `{"error": "…"}`.
//!
//! | module | contents |
//! | --- | --- |
//! | [`model`] | [`Model`]: what is served, from a trained run ([`Model::from_run`]) or from weights in memory ([`Model::new`]); request validation ([`PoseInput`]) |
//! | [`pool`] | [`RuntimePool`]: runtimes shared by the requests |
//! | [`api`] | the HTTP handlers and [`ApiError`] |
//! | [`stream`] | the WebSocket playback |
//! | [`assets`] | the embedded page and three.js |
//! | [`server`] | [`ServeOptions`], [`serve`], [`spawn`] (a server on its own thread, for tests and benchmarks) |
//! | [`client`] | a small blocking HTTP/1.1 and WebSocket client for the tests and `ddc bench serve` |

#![warn(missing_docs)]

pub mod api;
pub mod assets;
pub mod client;
pub mod model;
pub mod pool;
pub mod server;
pub mod stream;

pub use api::ApiError;
pub use model::{DofInfo, Model, MotionClip, PoseInput};
pub use pool::RuntimePool;
pub use server::{serve, spawn, ServeOptions, ServerHandle};

/// Errors of building or running a server.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The runtime could not be built or evaluated.
    #[error(transparent)]
    Runtime(#[from] ddc_runtime::RuntimeError),
    /// The run or its capture could not be read.
    #[error(transparent)]
    Pipeline(#[from] ddc_train::pipeline::PipelineError),
    /// The capture could not be read.
    #[error(transparent)]
    Capture(#[from] ddc_train::capture::CaptureError),
    /// The run folder could not be opened.
    #[error(transparent)]
    Run(#[from] ddc_train::run::TrainError),
    /// A bundle could not be read.
    #[error(transparent)]
    Bundle(#[from] ddc_runtime::BundleError),
    /// Something the model or the options hold is unusable.
    #[error("{0}")]
    Invalid(String),
    /// A socket or file operation failed.
    #[error("{what}: {source}")]
    Io {
        /// What was being done (`binding 127.0.0.1:8000`, …).
        what: String,
        /// The error.
        source: std::io::Error,
    },
}

/// Result alias of the crate.
pub type Result<T, E = ServeError> = std::result::Result<T, E>;
