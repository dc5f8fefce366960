//! The page and three.js, embedded in the binary (`crates/ddc-serve/assets/`): `index.html`
//! and `app.js` are the viewer; `three.module.min.js`, `three.core.min.js`,
//! `OrbitControls.js` and `three-LICENSE` are copied from the npm package `three` (the version
//! `web/package-lock.json` pins) by `web/vendor.mjs` (`cd crates/ddc-serve/web && npm ci &&
//! npm run vendor`).

use axum::extract::rejection::PathRejection;
use axum::extract::Path;
use axum::http::header;
use axum::response::{IntoResponse, Response};

use crate::api::ApiError;

/// The viewer page.
pub const INDEX_HTML: &str = include_str!("../assets/index.html");
/// The viewer's script (an ES module importing `three`).
pub const APP_JS: &str = include_str!("../assets/app.js");

/// Files under `/assets/`: name, media type, contents.
pub const FILES: [(&str, &str, &[u8]); 4] = [
    (
        "three.module.min.js",
        "text/javascript",
        include_bytes!("../assets/three.module.min.js"),
    ),
    (
        "three.core.min.js",
        "text/javascript",
        include_bytes!("../assets/three.core.min.js"),
    ),
    (
        "OrbitControls.js",
        "text/javascript",
        include_bytes!("../assets/OrbitControls.js"),
    ),
    (
        "three-LICENSE",
        "text/plain; charset=utf-8",
        include_bytes!("../assets/three-LICENSE"),
    ),
];

/// `GET /`.
pub async fn index() -> Response {
    (
        [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
        INDEX_HTML,
    )
        .into_response()
}

/// `GET /app.js`.
pub async fn app_js() -> Response {
    ([(header::CONTENT_TYPE, "text/javascript")], APP_JS).into_response()
}

/// `GET /assets/{file}`.
pub async fn asset(file: Result<Path<String>, PathRejection>) -> Response {
    let Ok(Path(file)) = file else {
        return ApiError::bad_request("unreadable asset name").into_response();
    };
    match FILES.iter().find(|(name, _, _)| *name == file) {
        Some((_, mime, bytes)) => (
            [
                (header::CONTENT_TYPE, *mime),
                (header::CACHE_CONTROL, "max-age=3600"),
            ],
            *bytes,
        )
            .into_response(),
        None => ApiError::not_found(format!("no asset {file:?}")).into_response(),
    }
}
