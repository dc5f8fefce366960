//! Running a server: [`serve`] on a bound listener until a shutdown future resolves,
//! [`run_until_ctrl_c`] for `ddc serve`, and [`spawn`], a server on a thread of its own (tests,
//! benchmarks) that stops when its [`ServerHandle`] is shut down or dropped.

use std::future::Future;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::Arc;

use tokio::net::TcpListener;
use tokio::sync::watch;

use crate::api::{router, AppState};
use crate::model::Model;
use crate::pool::RuntimePool;
use crate::{Result, ServeError};

/// Default address: loopback only.
pub const DEFAULT_ADDR: SocketAddr = SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), 8000);

/// Default request body limit, bytes.
pub const DEFAULT_BODY_LIMIT: usize = 1 << 20;

/// How a server runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ServeOptions {
    /// Where to listen ([`DEFAULT_ADDR`]; port 0 picks a free port).
    pub addr: SocketAddr,
    /// Runtimes evaluating requests at once (at least 1).
    pub workers: usize,
    /// Largest request body, bytes (413 above).
    pub body_limit: usize,
    /// Threads of the server's tokio runtime ([`spawn`], [`run_until_ctrl_c`]).
    pub threads: usize,
}

impl Default for ServeOptions {
    fn default() -> Self {
        ServeOptions {
            addr: DEFAULT_ADDR,
            workers: 2,
            body_limit: DEFAULT_BODY_LIMIT,
            threads: 2,
        }
    }
}

/// Whether `addr` is reachable from this machine only.
pub fn is_loopback(addr: &SocketAddr) -> bool {
    addr.ip().is_loopback()
}

async fn bind(addr: SocketAddr) -> Result<TcpListener> {
    TcpListener::bind(addr)
        .await
        .map_err(|source| ServeError::Io {
            what: format!("binding {addr}"),
            source,
        })
}

/// Serves the model of `pool` on `listener` until `shutdown` resolves, then lets the open
/// requests finish; each open stream ends at once with its close frame (waited for up to 5 s).
pub async fn serve(
    pool: Arc<RuntimePool>,
    listener: TcpListener,
    options: &ServeOptions,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<()> {
    let (stop_tx, stop_rx) = watch::channel(false);
    let state = AppState::new(pool, stop_rx.clone());
    let streams = Arc::clone(&state.streams);
    let app = router(state, options.body_limit);
    let mut stopped = stop_rx;
    let signal = async move {
        tokio::select! {
            _ = shutdown => {}
            _ = stopped.changed() => {}
        }
        let _ = stop_tx.send(true);
    };
    let served = axum::serve(listener, app)
        .with_graceful_shutdown(signal)
        .await
        .map_err(|source| ServeError::Io {
            what: "serving".into(),
            source,
        });
    // The upgraded WebSockets are not the graceful shutdown's to wait for: each sees the
    // stop signal and sends its close frame.
    streams.wait_idle(std::time::Duration::from_secs(5)).await;
    served
}

fn tokio_runtime(threads: usize) -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(threads.max(1))
        .enable_all()
        .build()
        .map_err(|source| ServeError::Io {
            what: "starting the async runtime".into(),
            source,
        })
}

/// `ddc serve`: binds `options.addr`, calls `on_bound` with the bound address, serves until
/// Ctrl-C (or SIGTERM), then shuts down gracefully.
pub fn run_until_ctrl_c(
    model: Arc<Model>,
    options: &ServeOptions,
    on_bound: impl FnOnce(SocketAddr),
) -> Result<()> {
    let pool = Arc::new(RuntimePool::new(model, options.workers)?);
    let rt = tokio_runtime(options.threads)?;
    rt.block_on(async {
        let listener = bind(options.addr).await?;
        let local = listener.local_addr().map_err(|source| ServeError::Io {
            what: "reading the bound address".into(),
            source,
        })?;
        on_bound(local);
        serve(pool, listener, options, stop_signal()).await
    })
}

/// Ctrl-C, or SIGTERM on Unix.
async fn stop_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}

/// A server running on its own thread ([`spawn`]).
pub struct ServerHandle {
    addr: SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<Result<()>>>,
}

impl ServerHandle {
    /// The bound address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `http://ADDR`.
    pub fn url(&self) -> String {
        format!("http://{}", self.addr)
    }

    /// Stops the server and waits for its thread; the server's error, if it failed.
    pub fn shutdown(mut self) -> Result<()> {
        self.stop_and_join()
    }

    fn stop_and_join(&mut self) -> Result<()> {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        match self.thread.take().map(|t| t.join()) {
            None => Ok(()),
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(ServeError::Invalid("the server thread panicked".into())),
        }
    }
}

impl Drop for ServerHandle {
    fn drop(&mut self) {
        let _ = self.stop_and_join();
    }
}

/// Starts a server of `model` with `options` on a new thread and returns once it listens.
pub fn spawn(model: Arc<Model>, options: ServeOptions) -> Result<ServerHandle> {
    let pool = Arc::new(RuntimePool::new(model, options.workers)?);
    let (bound_tx, bound_rx) = std::sync::mpsc::channel::<Result<SocketAddr>>();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let thread = std::thread::Builder::new()
        .name("ddc-serve".into())
        .spawn(move || -> Result<()> {
            let rt = match tokio_runtime(options.threads) {
                Ok(rt) => rt,
                Err(e) => {
                    let _ = bound_tx.send(Err(ServeError::Invalid(e.to_string())));
                    return Err(e);
                }
            };
            rt.block_on(async move {
                let listener = match bind(options.addr).await {
                    Ok(l) => l,
                    Err(e) => {
                        let _ = bound_tx.send(Err(ServeError::Invalid(e.to_string())));
                        return Err(e);
                    }
                };
                let local = listener.local_addr().map_err(|source| ServeError::Io {
                    what: "reading the bound address".into(),
                    source,
                });
                let _ = bound_tx.send(
                    local
                        .as_ref()
                        .map(|a| *a)
                        .map_err(|e| ServeError::Invalid(e.to_string())),
                );
                local?;
                serve(pool, listener, &options, async move {
                    let _ = stop_rx.await;
                })
                .await
            })
        })
        .map_err(|source| ServeError::Io {
            what: "starting the server thread".into(),
            source,
        })?;
    let mut handle = ServerHandle {
        addr: options.addr,
        stop: Some(stop_tx),
        thread: Some(thread),
    };
    match bound_rx.recv() {
        Ok(Ok(addr)) => {
            handle.addr = addr;
            Ok(handle)
        }
        Ok(Err(e)) => {
            let _ = handle.stop_and_join();
            Err(e)
        }
        Err(_) => match handle.stop_and_join() {
            Err(e) => Err(e),
            Ok(()) => Err(ServeError::Invalid("the server thread ended early".into())),
        },
    }
}
