//! A pool of reusable workers (runtimes, scratch buffers) for parallel loops.
//!
//! Why not one worker per rayon thread behind a `Mutex`: the workers run rayon loops of their
//! own, and a rayon thread that waits inside one may steal another job of the outer loop —
//! on the same thread, which then locks the mutex it already holds and deadlocks. The pool
//! holds its lock only to pop or push a worker, and builds a new one when none is free, so a
//! nested job gets a worker of its own.

use std::sync::{Mutex, PoisonError};

/// Workers of type `T`, built on demand by a maker that can fail with `E`.
pub struct Pool<'a, T, E> {
    free: Mutex<Vec<T>>,
    make: Box<dyn Fn() -> Result<T, E> + Send + Sync + 'a>,
}

impl<'a, T, E> Pool<'a, T, E> {
    /// An empty pool whose workers `make` builds.
    pub fn new(make: impl Fn() -> Result<T, E> + Send + Sync + 'a) -> Self {
        Pool {
            free: Mutex::new(Vec::new()),
            make: Box::new(make),
        }
    }

    /// Runs `f` on a free worker (built when none is free) and returns the worker to the pool
    /// afterwards. A worker whose `f` panics is dropped.
    pub fn with<R>(&self, f: impl FnOnce(&mut T) -> R) -> Result<R, E> {
        let free = self
            .free
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .pop();
        let mut worker = match free {
            Some(w) => w,
            None => (self.make)()?,
        };
        let out = f(&mut worker);
        self.free
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push(worker);
        Ok(out)
    }

    /// Workers built so far and free now.
    pub fn free_workers(&self) -> usize {
        self.free
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn workers_are_reused_and_a_nested_use_gets_its_own() {
        let made = AtomicUsize::new(0);
        let pool: Pool<'_, usize, ()> = Pool::new(|| Ok(made.fetch_add(1, Ordering::SeqCst)));
        assert_eq!(pool.with(|w| *w), Ok(0));
        assert_eq!(pool.with(|w| *w), Ok(0), "the free worker is reused");
        // The re-entrant case that deadlocks a per-thread mutex: a use inside a use.
        let nested = pool.with(|outer| (*outer, pool.with(|inner| *inner)));
        assert_eq!(nested, Ok((0, Ok(1))));
        assert_eq!(made.load(Ordering::SeqCst), 2);
        assert_eq!(pool.free_workers(), 2);
    }

    #[test]
    fn a_failing_maker_is_the_error_of_with() {
        let pool: Pool<'_, u8, &str> = Pool::new(|| Err("no worker"));
        assert_eq!(pool.with(|_| ()), Err("no worker"));
    }
}
