//! WebSocket playback: `GET /api/stream?motion=NAME[&start=t][&rate=FPS][&frames=K][&loop=B]`
//! upgrades to a WebSocket on which the server sends one binary message per frame of the
//! motion — `u32` frame index t, then the posed vertices as `f32` `[N, 3]`, all
//! little-endian — each frame evaluated with its real motion window.
//!
//! - `start`: first frame (default 0, `< T`).
//! - `rate`: frames per second (default: the motion's). The clock is the wall clock: when
//!   evaluation or the client falls behind, frames are skipped to stay in time. `rate=0`
//!   sends every frame as fast as the server evaluates them (what `ddc bench serve` times).
//! - `frames`: stop after this many frames and close (default: never).
//! - `loop`: start again at frame 0 after the last (default true; false closes there).
//!
//! The stream ends when the client closes, sends anything that is not a ping or pong, or the
//! server shuts down. A bad query is a JSON 4xx before the upgrade (unknown motion 404,
//! start out of range 422, unreadable query or a request that is not a WebSocket 400).

use std::time::{Duration, Instant};

use axum::extract::rejection::QueryRejection;
use axum::extract::ws::{rejection::WebSocketUpgradeRejection, Message, WebSocket};
use axum::extract::{Query, State, WebSocketUpgrade};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use crate::api::{positions_le, ApiError, AppState};
use crate::model::PoseInput;

/// Largest message a client may send (it only sends close frames and pings).
const MAX_CLIENT_MESSAGE: usize = 64 << 10;

/// The query of `GET /api/stream` (see the module docs).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamQuery {
    /// Motion name.
    pub motion: String,
    /// First frame.
    pub start: Option<i64>,
    /// Frames per second; 0 for as fast as possible.
    pub rate: Option<f64>,
    /// Frames to send before closing.
    pub frames: Option<u64>,
    /// Start again after the last frame.
    #[serde(rename = "loop")]
    pub repeat: Option<bool>,
}

/// A validated stream request.
#[derive(Clone, Copy, Debug)]
struct Plan {
    motion: usize,
    start: usize,
    /// Seconds per frame; `None`: unthrottled.
    period: Option<f64>,
    frames: Option<u64>,
    repeat: bool,
}

fn plan(s: &AppState, q: StreamQuery) -> Result<Plan, ApiError> {
    let model = s.model();
    let motion = model
        .motion_index(&q.motion)
        .ok_or_else(|| ApiError::not_found(format!("no motion named {:?}", q.motion)))?;
    let start = model.check_frame(motion, q.start.unwrap_or(0))?;
    let rate = q.rate.unwrap_or(model.motions()[motion].fps as f64);
    if !(rate.is_finite() && (0.0..=10_000.0).contains(&rate)) {
        return Err(ApiError::unprocessable(format!(
            "rate {rate} is not in 0..=10000 frames per second"
        )));
    }
    Ok(Plan {
        motion,
        start,
        period: (rate > 0.0).then(|| 1.0 / rate),
        frames: q.frames,
        repeat: q.repeat.unwrap_or(true),
    })
}

/// `GET /api/stream`: validates the query, then upgrades.
pub async fn handler(
    State(s): State<AppState>,
    query: Result<Query<StreamQuery>, QueryRejection>,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Response {
    let query = match query {
        Ok(Query(q)) => q,
        Err(e) => return ApiError::bad_request(format!("bad stream query: {e}")).into_response(),
    };
    let plan = match plan(&s, query) {
        Ok(p) => p,
        Err(e) => return e.into_response(),
    };
    let ws = match ws {
        Ok(ws) => ws,
        Err(e) => {
            return ApiError::bad_request(format!("not a WebSocket request: {e}")).into_response()
        }
    };
    // Counted from here, so that a shutdown waits for the stream to send its close frame.
    let open = s.streams.enter();
    ws.max_message_size(MAX_CLIENT_MESSAGE)
        .max_frame_size(MAX_CLIENT_MESSAGE)
        .on_upgrade(move |socket| async move {
            play(s, plan, socket).await;
            drop(open);
        })
}

/// What the client did while a frame was being prepared.
enum Incoming {
    Nothing,
    Stop,
}

fn incoming(msg: Option<Result<Message, axum::Error>>) -> Incoming {
    match msg {
        Some(Ok(Message::Ping(_) | Message::Pong(_))) => Incoming::Nothing,
        _ => Incoming::Stop,
    }
}

async fn play(s: AppState, plan: Plan, mut socket: WebSocket) {
    let mut shutdown = s.shutdown.clone();
    let frames = s.model().motions()[plan.motion].frames.len();
    let began = Instant::now();
    // `slot`: the frame's time slot (throttled playback); `sent`: messages sent.
    let (mut t, mut slot, mut sent) = (plan.start, 0u64, 0u64);
    loop {
        if *shutdown.borrow() || plan.frames.is_some_and(|k| sent >= k) {
            break;
        }
        // Wait for the frame's time (throttled) while watching the client and the server.
        let wait = match plan.period {
            Some(p) => {
                let due = began + Duration::from_secs_f64(p * slot as f64);
                due.saturating_duration_since(Instant::now())
            }
            None => Duration::ZERO,
        };
        let stop = tokio::select! {
            biased;
            _ = shutdown.changed() => true,
            m = socket.recv() => matches!(incoming(m), Incoming::Stop),
            _ = tokio::time::sleep(wait) => false,
        };
        if stop {
            break;
        }
        // Skip frames that are already late (throttled playback keeps wall-clock time).
        if let Some(p) = plan.period {
            let due = ((began.elapsed().as_secs_f64() / p) as u64).max(slot);
            let skip = due - slot;
            if skip > 0 {
                slot = due;
                let step = (skip % frames as u64) as usize;
                t += step;
                if t >= frames {
                    if !plan.repeat {
                        break;
                    }
                    t %= frames;
                }
            }
        }
        let input = PoseInput::Motion {
            motion: plan.motion,
            frame: t,
        };
        let frame = t as u32;
        let bytes = s
            .pool
            .run(move |model, rt| {
                model.pose(rt, &input).map(|v| {
                    let mut out = Vec::with_capacity(4 + v.len() * 12);
                    out.extend_from_slice(&frame.to_le_bytes());
                    positions_le(v, &mut out);
                    out
                })
            })
            .await;
        let bytes = match bytes {
            Ok(Ok(b)) => b,
            Ok(Err(e)) => {
                let _ = socket.send(close(1011, &format!("posing: {e}"))).await;
                return;
            }
            Err(e) => {
                let _ = socket.send(close(1011, &e.message)).await;
                return;
            }
        };
        if socket.send(Message::Binary(bytes.into())).await.is_err() {
            return;
        }
        sent += 1;
        slot += 1;
        t += 1;
        if t >= frames {
            if !plan.repeat {
                break;
            }
            t = 0;
        }
    }
    let _ = socket.send(close(1000, "end of stream")).await;
}

fn close(code: u16, reason: &str) -> Message {
    // A close reason is at most 123 bytes.
    let mut reason = reason.to_string();
    while reason.len() > 120 {
        reason.pop();
    }
    Message::Close(Some(axum::extract::ws::CloseFrame {
        code,
        reason: reason.into(),
    }))
}

/// The streams still playing: a WebSocket outlives the request that upgraded it, so the
/// server's graceful shutdown does not wait for it; [`Streams::wait_idle`] does, so that each
/// stream ends with its close frame rather than a reset connection.
#[derive(Default)]
pub struct Streams {
    open: std::sync::atomic::AtomicUsize,
    idle: tokio::sync::Notify,
}

/// One open stream of [`Streams`] (counted until dropped).
pub struct OpenStream(std::sync::Arc<Streams>);

impl Streams {
    /// Counts one more open stream.
    pub fn enter(self: &std::sync::Arc<Self>) -> OpenStream {
        self.open.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        OpenStream(std::sync::Arc::clone(self))
    }

    /// Waits until no stream is open, or `limit`.
    pub async fn wait_idle(&self, limit: Duration) {
        let idle = async {
            loop {
                let notified = self.idle.notified();
                tokio::pin!(notified);
                notified.as_mut().enable();
                if self.open.load(std::sync::atomic::Ordering::SeqCst) == 0 {
                    return;
                }
                notified.await;
            }
        };
        let _ = tokio::time::timeout(limit, idle).await;
    }
}

impl Drop for OpenStream {
    fn drop(&mut self) {
        if self
            .0
            .open
            .fetch_sub(1, std::sync::atomic::Ordering::SeqCst)
            == 1
        {
            self.0.idle.notify_waiters();
        }
    }
}
