//! The HTTP API ([`router`]) and its errors ([`ApiError`]).
//!
//! | request | answer |
//! | --- | --- |
//! | `GET /api/character` | JSON: `vertices` N, `faces` F, `nodes` K, `frames_before` F, `deltanet`, `texture` (bools), `dofs` `[{name, min, max, value, translation}]`, `motions` `[{name, split, fps, frames}]` |
//! | `GET /api/mesh` | JSON: `vertices` N, `faces` `[F·3]` (vertex indices), `uvs` `[U·2]`, `face_uvs` `[F·3]` (uv indices; both uv arrays empty without uvs) |
//! | `GET /api/texture.png` | the static texture, `image/png` (404 without one) |
//! | `GET /api/motion?name=NAME` | JSON: `name`, `split`, `fps`, `frames` `[T][D]` — the motion's DOF values, in the order of `/api/character`'s `dofs` (the page sets its sliders from them while it plays) |
//! | `POST /api/pose` | body `{"dofs": [D numbers]}` (a still pose) or `{"motion": NAME, "frame": t}` (frame t with its motion window; `frame` defaults to 0). Answer: JSON `{"vertices": N, "frame": t or null, "positions": [N·3]}`, or with `Accept: application/octet-stream` the positions alone as little-endian `f32` `[N, 3]` (header `x-ddc-vertices: N`) |
//! | `GET /api/stream?motion=NAME…` | WebSocket playback ([`crate::stream`]) |
//!
//! Errors answer `{"error": "…"}` with 400 (malformed JSON, bad query), 404 (unknown path or
//! motion), 405 (wrong method), 413 (body over the limit), 422 (neither or both of `dofs` and
//! `motion`, a DOF count other than D, a non-finite value, a frame out of range), 500 (the
//! server's own failure).

use std::sync::Arc;

use axum::body::Bytes;
use axum::extract::rejection::{BytesRejection, QueryRejection};
use axum::extract::{DefaultBodyLimit, Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use glam::Vec3;
use serde_json::json;
use tokio::sync::watch;

use crate::assets;
use crate::model::{Model, PoseInput};
use crate::pool::RuntimePool;

/// The media type of binary positions (`Accept` to ask for them).
pub const BINARY: &str = "application/octet-stream";

/// An error answer: a status and a message, sent as `{"error": message}`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ApiError {
    /// HTTP status.
    pub status: StatusCode,
    /// What was wrong.
    pub message: String,
}

impl ApiError {
    /// An error with `status`.
    pub fn new(status: StatusCode, message: impl Into<String>) -> ApiError {
        ApiError {
            status,
            message: message.into(),
        }
    }

    /// 400: the request cannot be read.
    pub fn bad_request(message: impl Into<String>) -> ApiError {
        Self::new(StatusCode::BAD_REQUEST, message)
    }

    /// 404: no such path or motion.
    pub fn not_found(message: impl Into<String>) -> ApiError {
        Self::new(StatusCode::NOT_FOUND, message)
    }

    /// 422: the request is well-formed but does not fit the character.
    pub fn unprocessable(message: impl Into<String>) -> ApiError {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, message)
    }

    /// 500: the server itself failed.
    pub fn internal(message: impl Into<String>) -> ApiError {
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, message)
    }
}

impl std::fmt::Display for ApiError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.status.as_u16(), self.message)
    }
}

impl std::error::Error for ApiError {}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = json!({ "error": self.message }).to_string();
        json_response(self.status, body.into_bytes())
    }
}

fn json_response(status: StatusCode, body: impl Into<Bytes>) -> Response {
    let mut r = (status, body.into()).into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    r
}

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    /// The runtimes (and the model).
    pub pool: Arc<RuntimePool>,
    /// `GET /api/character`, serialised once.
    pub character_json: Bytes,
    /// `GET /api/mesh`, serialised once.
    pub mesh_json: Bytes,
    /// Turns true when the server shuts down (ends the streams).
    pub shutdown: watch::Receiver<bool>,
    /// The streams still playing (a shutdown waits for their close frames).
    pub streams: Arc<crate::stream::Streams>,
}

impl AppState {
    /// The state of a server of `pool`'s model.
    pub fn new(pool: Arc<RuntimePool>, shutdown: watch::Receiver<bool>) -> AppState {
        let model = pool.model();
        AppState {
            character_json: character_json(model, pool.size()).into(),
            mesh_json: mesh_json(model).into(),
            pool,
            shutdown,
            streams: Arc::default(),
        }
    }

    /// The model.
    pub fn model(&self) -> &Arc<Model> {
        self.pool.model()
    }
}

fn character_json(model: &Model, workers: usize) -> Vec<u8> {
    let c = model.character();
    let motions: Vec<_> = model
        .motions()
        .iter()
        .map(|m| json!({"name": m.name, "split": m.split, "fps": m.fps, "frames": m.frames.len()}))
        .collect();
    json!({
        "vertices": c.vertex_count(),
        "faces": c.mesh.faces.len(),
        "nodes": c.graph.node_count(),
        "frames_before": model.options().frames_before,
        "deltanet": model.has_deltanet(),
        "texture": model.texture_png().is_some(),
        "workers": workers,
        "dofs": model.dofs(),
        "motions": motions,
    })
    .to_string()
    .into_bytes()
}

fn mesh_json(model: &Model) -> Vec<u8> {
    let mesh = &model.character().mesh;
    let faces: Vec<u32> = mesh.faces.iter().flatten().copied().collect();
    let with_uvs = mesh.has_uvs() && mesh.face_uvs.len() == mesh.faces.len();
    let (uvs, face_uvs): (Vec<f32>, Vec<u32>) = if with_uvs {
        (
            mesh.uvs.iter().flat_map(|uv| [uv.x, uv.y]).collect(),
            mesh.face_uvs.iter().flatten().copied().collect(),
        )
    } else {
        (Vec::new(), Vec::new())
    };
    json!({
        "vertices": mesh.vertex_count(),
        "faces": faces,
        "uvs": uvs,
        "face_uvs": face_uvs,
    })
    .to_string()
    .into_bytes()
}

/// The router of a server with `state`, refusing bodies over `body_limit` bytes.
pub fn router(state: AppState, body_limit: usize) -> Router {
    Router::new()
        .route("/", get(assets::index))
        .route("/app.js", get(assets::app_js))
        .route("/assets/{file}", get(assets::asset))
        .route("/api/character", get(character))
        .route("/api/mesh", get(mesh))
        .route("/api/texture.png", get(texture))
        .route("/api/motion", get(motion))
        .route("/api/pose", post(pose))
        .route("/api/stream", get(crate::stream::handler))
        .fallback(unknown_path)
        .method_not_allowed_fallback(wrong_method)
        .layer(DefaultBodyLimit::max(body_limit))
        .with_state(state)
}

async fn unknown_path() -> ApiError {
    ApiError::not_found("no such path")
}

async fn wrong_method() -> ApiError {
    ApiError::new(StatusCode::METHOD_NOT_ALLOWED, "method not allowed here")
}

async fn character(State(s): State<AppState>) -> Response {
    json_response(StatusCode::OK, s.character_json.clone())
}

async fn mesh(State(s): State<AppState>) -> Response {
    json_response(StatusCode::OK, s.mesh_json.clone())
}

/// The query of `GET /api/motion`.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionQuery {
    /// Motion name.
    pub name: String,
}

async fn motion(
    State(s): State<AppState>,
    query: Result<Query<MotionQuery>, QueryRejection>,
) -> Response {
    let name = match query {
        Ok(Query(q)) => q.name,
        Err(e) => return ApiError::bad_request(format!("bad motion query: {e}")).into_response(),
    };
    let model = s.model();
    let Some(i) = model.motion_index(&name) else {
        return ApiError::not_found(format!("no motion named {name:?}")).into_response();
    };
    let m = &model.motions()[i];
    let body = json!({"name": m.name, "split": m.split, "fps": m.fps, "frames": m.frames});
    json_response(StatusCode::OK, body.to_string().into_bytes())
}

async fn texture(State(s): State<AppState>) -> Response {
    match s.model().texture_png() {
        Some(png) => (
            [(header::CONTENT_TYPE, "image/png")],
            Bytes::copy_from_slice(png),
        )
            .into_response(),
        None => ApiError::not_found("the character has no texture").into_response(),
    }
}

/// `positions: [N]` as little-endian `f32` `[N, 3]`.
pub fn positions_le(positions: &[Vec3], out: &mut Vec<u8>) {
    out.reserve(positions.len() * 12);
    for p in positions {
        for c in p.to_array() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
}

/// Maps a body rejection to a JSON error: 413 over the limit, 400 otherwise.
pub fn body_error(rejection: BytesRejection) -> ApiError {
    let status = rejection.status();
    let message = if status == StatusCode::PAYLOAD_TOO_LARGE {
        "request body over the size limit".to_string()
    } else {
        format!("unreadable request body: {rejection}")
    };
    let status = if status.is_client_error() {
        status
    } else {
        StatusCode::BAD_REQUEST
    };
    ApiError::new(status, message)
}

fn wants_binary(headers: &HeaderMap) -> bool {
    headers
        .get_all(header::ACCEPT)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .any(|v| v.split(',').any(|t| t.trim().starts_with(BINARY)))
}

async fn pose(
    State(s): State<AppState>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let body = body.map_err(body_error)?;
    let input = s.model().parse_pose(&body)?;
    let binary = wants_binary(&headers);
    let frame = match &input {
        PoseInput::Motion { frame, .. } => Some(*frame),
        PoseInput::Dofs(_) => None,
    };
    let (n, bytes) = s
        .pool
        .run(move |model, rt| -> Result<(usize, Vec<u8>), ApiError> {
            let v = model
                .pose(rt, &input)
                .map_err(|e| ApiError::internal(format!("posing: {e}")))?;
            let bytes = if binary {
                let mut out = Vec::new();
                positions_le(v, &mut out);
                out
            } else {
                let flat: Vec<f32> = v.iter().flat_map(|p| p.to_array()).collect();
                json!({"vertices": v.len(), "frame": frame, "positions": flat})
                    .to_string()
                    .into_bytes()
            };
            Ok((v.len(), bytes))
        })
        .await??;
    if binary {
        let mut r = (StatusCode::OK, Bytes::from(bytes)).into_response();
        let h = r.headers_mut();
        h.insert(header::CONTENT_TYPE, HeaderValue::from_static(BINARY));
        h.insert("x-ddc-vertices", HeaderValue::from(n));
        Ok(r)
    } else {
        Ok(json_response(StatusCode::OK, bytes))
    }
}
