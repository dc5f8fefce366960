//! Test helpers shared by the tests of every ddc crate (a dev-dependency only, never
//! published):
//!
//! - [`close`]: approximate-equality asserts over scalars, slices, [`Vec3`](glam::Vec3)s and
//!   matrices with an absolute plus relative tolerance ([`Tol`]). A failure names the first
//!   failing index, both values, their difference and the allowed difference, and the largest
//!   difference with its index.
//! - [`grad`]: central finite differences of a scalar function over a parameter slice,
//!   checked against an analytic gradient, reporting the worst index.
//! - [`rand`]: [`TestRng`], deterministic test inputs built on
//!   [`ddc_core::rng::SplitMix64`].
//!
//! Every assert is `#[track_caller]`, so a failure points at the test line, and takes a
//! `what` naming the quantity compared.
#![warn(missing_docs)]

pub mod close;
pub mod files;
pub mod grad;
pub mod rand;

pub use close::{
    assert_close, assert_mat3_close, assert_mat4_close, assert_matrix_close, assert_slices_close,
    assert_vec3_close, assert_vec3s_close, compare, max_abs_diff, Comparison, Mismatch, Real, Tol,
};
pub use grad::{
    assert_gradient, assert_gradient_at, assert_gradient_scaled, central_differences,
    central_differences_at, check_gradient_at, GradReport,
};
pub use rand::{signed_values, TestRng};
