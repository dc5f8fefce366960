//! [`RuntimePool`]: a fixed number of [`GeometryRuntime`]s shared by the requests. A request
//! waits for a free runtime, evaluates on tokio's blocking threads (the runtime itself runs
//! rayon loops) and hands the runtime back, so at most `size` frames are evaluated at once
//! however many connections there are.

use std::sync::{Arc, Mutex};

use ddc_runtime::GeometryRuntime;
use tokio::sync::Semaphore;

use crate::api::ApiError;
use crate::model::Model;
use crate::Result;

/// Runtimes of one [`Model`] (see the module docs).
pub struct RuntimePool {
    model: Arc<Model>,
    idle: Mutex<Vec<GeometryRuntime>>,
    permits: Semaphore,
    size: usize,
}

impl RuntimePool {
    /// `size` (at least 1) runtimes of `model`.
    pub fn new(model: Arc<Model>, size: usize) -> Result<RuntimePool> {
        let size = size.max(1);
        let idle = (0..size)
            .map(|_| model.runtime())
            .collect::<Result<Vec<_>>>()?;
        Ok(RuntimePool {
            model,
            idle: Mutex::new(idle),
            permits: Semaphore::new(size),
            size,
        })
    }

    /// Number of runtimes.
    pub fn size(&self) -> usize {
        self.size
    }

    /// The model.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    fn take(&self) -> Option<GeometryRuntime> {
        self.idle.lock().unwrap_or_else(|e| e.into_inner()).pop()
    }

    fn give(&self, runtime: GeometryRuntime) {
        self.idle
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(runtime);
    }

    /// Runs `f` with a free runtime on a blocking thread. A failure of `f` is its own `Err`;
    /// the outer error is the pool's (a closed pool, a panicking evaluation: 500).
    pub async fn run<T, F>(self: &Arc<Self>, f: F) -> Result<T, ApiError>
    where
        T: Send + 'static,
        F: FnOnce(&Model, &mut GeometryRuntime) -> T + Send + 'static,
    {
        let _permit = self
            .permits
            .acquire()
            .await
            .map_err(|_| ApiError::internal("the runtime pool is closed"))?;
        let mut runtime = match self.take() {
            Some(r) => r,
            None => self
                .model
                .runtime()
                .map_err(|e| ApiError::internal(format!("building a runtime: {e}")))?,
        };
        let pool = Arc::clone(self);
        let joined = tokio::task::spawn_blocking(move || {
            let out = f(&pool.model, &mut runtime);
            pool.give(runtime);
            out
        })
        .await;
        // A panicking evaluation loses its runtime: the next `run` that finds none idle
        // builds a fresh one.
        joined.map_err(|e| ApiError::internal(format!("evaluation failed: {e}")))
    }
}
