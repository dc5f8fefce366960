//! Progress bars with ETA for long work (indicatif), fed by library progress callbacks.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar `label [####    ] done/total  eta`.
pub fn bar(label: &str, total: u64) -> ProgressBar {
    let pb = ProgressBar::new(total);
    pb.set_style(
        ProgressStyle::with_template("{prefix:>10} [{bar:40}] {pos}/{len} {msg} eta {eta}")
            .expect("static template")
            .progress_chars("#>-"),
    );
    pb.set_prefix(label.to_string());
    pb
}
