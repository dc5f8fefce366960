//! Kept for callers outside this crate: the atomic writer is [`ddc_core::atomic`], and this
//! module only re-exports it (write through `ddc_core::atomic` in new code).

pub use ddc_core::atomic::*;
