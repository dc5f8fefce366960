//! Where a stage's steps spend their time: named phases (drawing the batch, the networks'
//! forward passes, the loss constants, backward, the optimiser) timed on the training thread
//! and summed over a stage. [`crate::pipeline::StageSummary::phases`] reports them, and
//! `ddc train` prints them when a stage ends, so that a change to the step is measured by
//! the phase it moves.
//!
//! The sums live in a thread-local table, so concurrent stages on different threads (tests)
//! do not mix. Timing a phase costs two `Instant::now` calls (tens of nanoseconds).

use std::cell::RefCell;
use std::time::{Duration, Instant};

thread_local! {
    static PHASES: RefCell<Vec<(&'static str, Duration)>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f`, adding its wall time to phase `name` of this thread.
pub fn phase<T>(name: &'static str, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let out = f();
    add(name, t0.elapsed());
    out
}

/// Adds `d` to phase `name` of this thread.
pub fn add(name: &'static str, d: Duration) {
    PHASES.with(|p| {
        let mut p = p.borrow_mut();
        match p.iter_mut().find(|(n, _)| *n == name) {
            Some((_, t)) => *t += d,
            None => p.push((name, d)),
        }
    });
}

/// The phases timed on this thread since the last [`take`], in first-use order (seconds),
/// and clears them.
pub fn take() -> Vec<(&'static str, f64)> {
    PHASES.with(|p| {
        p.borrow_mut()
            .drain(..)
            .map(|(n, d)| (n, d.as_secs_f64()))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_sum_per_name_in_first_use_order_and_take_clears() {
        take();
        add("b", Duration::from_millis(2));
        add("a", Duration::from_millis(1));
        add("b", Duration::from_millis(3));
        let x = phase("a", || 7);
        assert_eq!(x, 7);
        let p = take();
        assert_eq!(p.iter().map(|(n, _)| *n).collect::<Vec<_>>(), ["b", "a"]);
        assert!((p[0].1 - 0.005).abs() < 1e-9, "{p:?}");
        assert!(p[1].1 >= 0.001, "{p:?}");
        assert!(take().is_empty());
    }
}
