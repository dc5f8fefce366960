//! Approximate equality with an absolute plus relative tolerance, reported by index.

use glam::{Mat3, Mat4, Vec3};

/// A number the helpers compare: converted to `f64` for every difference.
pub trait Real: Copy + std::fmt::Debug {
    /// The value as `f64` (exact for `f32`).
    fn to_f64(self) -> f64;
    /// The nearest value of this type to `x`.
    fn from_f64(x: f64) -> Self;
}

impl Real for f32 {
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    fn from_f64(x: f64) -> Self {
        x as f32
    }
}

impl Real for f64 {
    fn to_f64(self) -> f64 {
        self
    }
    fn from_f64(x: f64) -> Self {
        x
    }
}

/// Tolerance: `got` is close to `want` when `|got − want| ≤ abs + rel · |want|`.
///
/// A NaN on either side is never close; equal infinities are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tol {
    /// Absolute part, in the compared quantity's unit.
    pub abs: f64,
    /// Relative part, a fraction of `|want|`.
    pub rel: f64,
}

impl Tol {
    /// Bit-for-bit equality (`-0.0 == 0.0` still).
    pub const EXACT: Tol = Tol { abs: 0.0, rel: 0.0 };

    /// Both parts.
    pub const fn new(abs: f64, rel: f64) -> Tol {
        Tol { abs, rel }
    }

    /// Absolute tolerance only.
    pub const fn abs(abs: f64) -> Tol {
        Tol { abs, rel: 0.0 }
    }

    /// Relative tolerance only.
    pub const fn rel(rel: f64) -> Tol {
        Tol { abs: 0.0, rel }
    }

    /// The allowed difference from `want`: `abs + rel · |want|`.
    pub fn allowed(&self, want: f64) -> f64 {
        self.abs + self.rel * want.abs()
    }

    /// Whether a difference `diff` from `want` is within tolerance.
    pub fn allows_diff(&self, diff: f64, want: f64) -> bool {
        diff <= self.allowed(want)
    }

    /// Whether `got` is close to `want`.
    pub fn allows(&self, got: f64, want: f64) -> bool {
        if got == want {
            return true; // equal infinities included
        }
        self.allows_diff((got - want).abs(), want)
    }
}

/// One entry outside tolerance.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    /// Index of the entry.
    pub index: usize,
    /// The value computed.
    pub got: f64,
    /// The value expected.
    pub want: f64,
    /// `|got − want|` (NaN when either is NaN).
    pub diff: f64,
    /// The allowed difference at this entry.
    pub allowed: f64,
}

/// The outcome of comparing two equally long sequences.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Number of entries compared.
    pub len: usize,
    /// The first entry outside tolerance, if any.
    pub first_failure: Option<Mismatch>,
    /// How many entries are outside tolerance.
    pub failures: usize,
    /// The largest `|got − want|` (infinite when an entry is NaN), and its index.
    pub max_diff: (f64, usize),
}

impl Comparison {
    /// Whether every entry is within tolerance.
    pub fn passed(&self) -> bool {
        self.failures == 0
    }
}

/// Compares `got[i]` with `want[i]` for every `i` (the lengths must agree).
pub fn compare<T: Real>(got: &[T], want: &[T], tol: Tol) -> Comparison {
    assert_eq!(got.len(), want.len(), "compare: lengths differ");
    compare_pairs(
        got.iter().zip(want).map(|(g, w)| (g.to_f64(), w.to_f64())),
        tol,
    )
}

fn compare_pairs(pairs: impl Iterator<Item = (f64, f64)>, tol: Tol) -> Comparison {
    let mut c = Comparison {
        len: 0,
        first_failure: None,
        failures: 0,
        max_diff: (0.0, 0),
    };
    for (i, (g, w)) in pairs.enumerate() {
        c.len += 1;
        let diff = if g == w { 0.0 } else { (g - w).abs() };
        let ranked = if diff.is_nan() { f64::INFINITY } else { diff };
        if ranked > c.max_diff.0 {
            c.max_diff = (ranked, i);
        }
        if !tol.allows(g, w) {
            c.failures += 1;
            if c.first_failure.is_none() {
                c.first_failure = Some(Mismatch {
                    index: i,
                    got: g,
                    want: w,
                    diff,
                    allowed: tol.allowed(w),
                });
            }
        }
    }
    c
}

/// The largest `|a[i] − b[i]|` and its index (NaN counts as infinite); `(0, 0)` when empty.
pub fn max_abs_diff<T: Real>(a: &[T], b: &[T]) -> (f64, usize) {
    compare(a, b, Tol::EXACT).max_diff
}

#[track_caller]
fn report(what: &str, c: &Comparison, tol: Tol, name: impl Fn(usize) -> String) {
    if let Some(m) = &c.first_failure {
        panic!(
            "{what}: {} of {} entries outside tolerance (abs {:e} + rel {:e}); first at {}: \
             got {:?}, want {:?}, diff {:e} (allowed {:e}); max diff {:e} at {}",
            c.failures,
            c.len,
            tol.abs,
            tol.rel,
            name(m.index),
            m.got,
            m.want,
            m.diff,
            m.allowed,
            c.max_diff.0,
            name(c.max_diff.1),
        );
    }
}

/// Asserts `got` is close to `want`.
#[track_caller]
pub fn assert_close<T: Real>(what: &str, got: T, want: T, tol: Tol) {
    let (g, w) = (got.to_f64(), want.to_f64());
    if !tol.allows(g, w) {
        panic!(
            "{what}: got {g:?}, want {w:?}, diff {:e} (allowed {:e})",
            (g - w).abs(),
            tol.allowed(w)
        );
    }
}

/// Asserts equal lengths and `got[i]` close to `want[i]` for every index.
#[track_caller]
pub fn assert_slices_close<T: Real>(what: &str, got: &[T], want: &[T], tol: Tol) {
    assert_eq!(
        got.len(),
        want.len(),
        "{what}: lengths differ (got {}, want {})",
        got.len(),
        want.len()
    );
    report(what, &compare(got, want, tol), tol, |i| {
        format!("index {i}")
    });
}

/// Asserts the distance `|got − want|` is within `tol.abs + tol.rel · |want|`.
#[track_caller]
pub fn assert_vec3_close(what: &str, got: Vec3, want: Vec3, tol: Tol) {
    let d = f64::from(got.distance(want));
    let allowed = tol.allowed(f64::from(want.length()));
    if !(d <= allowed || got == want) {
        panic!("{what}: got {got:?}, want {want:?}, distance {d:e} (allowed {allowed:e})");
    }
}

/// Asserts equal lengths and, per point, the distance `|got[i] − want[i]|` within
/// `tol.abs + tol.rel · |want[i]|`. The failure names the first failing point and the worst.
#[track_caller]
pub fn assert_vec3s_close(what: &str, got: &[Vec3], want: &[Vec3], tol: Tol) {
    assert_eq!(
        got.len(),
        want.len(),
        "{what}: lengths differ (got {}, want {})",
        got.len(),
        want.len()
    );
    let mut first: Option<(usize, f64, f64)> = None;
    let (mut failures, mut worst) = (0usize, (0.0f64, 0usize));
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let d = f64::from(g.distance(*w));
        let ranked = if d.is_nan() { f64::INFINITY } else { d };
        if ranked > worst.0 {
            worst = (ranked, i);
        }
        let allowed = tol.allowed(f64::from(w.length()));
        if !(d <= allowed || g == w) {
            failures += 1;
            first.get_or_insert((i, d, allowed));
        }
    }
    if let Some((i, d, allowed)) = first {
        panic!(
            "{what}: {failures} of {} points outside tolerance (abs {:e} + rel {:e}); first \
             point {i}: got {:?}, want {:?}, distance {d:e} (allowed {allowed:e}); max \
             distance {:e} at point {}",
            got.len(),
            tol.abs,
            tol.rel,
            got[i],
            want[i],
            worst.0,
            worst.1,
        );
    }
}

/// Asserts two row-major `rows × cols` matrices (flat, `cols` per row) agree entry by
/// entry; the failure names `(row, col)`.
#[track_caller]
pub fn assert_matrix_close<T: Real>(what: &str, got: &[T], want: &[T], cols: usize, tol: Tol) {
    assert!(cols > 0, "{what}: zero columns");
    assert_eq!(
        got.len(),
        want.len(),
        "{what}: sizes differ (got {}, want {})",
        got.len(),
        want.len()
    );
    assert_eq!(
        got.len() % cols,
        0,
        "{what}: {} entries are not rows of {cols}",
        got.len()
    );
    report(what, &compare(got, want, tol), tol, |i| {
        format!("(row {}, col {})", i / cols, i % cols)
    });
}

/// Asserts two [`Mat3`]s agree entry by entry; the failure names `(row, col)`.
#[track_caller]
pub fn assert_mat3_close(what: &str, got: Mat3, want: Mat3, tol: Tol) {
    let rows = |m: Mat3| m.transpose().to_cols_array();
    assert_matrix_close(what, &rows(got), &rows(want), 3, tol);
}

/// Asserts two [`Mat4`]s agree entry by entry; the failure names `(row, col)`.
#[track_caller]
pub fn assert_mat4_close(what: &str, got: Mat4, want: Mat4, tol: Tol) {
    let rows = |m: Mat4| m.transpose().to_cols_array();
    assert_matrix_close(what, &rows(got), &rows(want), 4, tol);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panic_text(f: impl FnOnce() + std::panic::UnwindSafe) -> String {
        let e = std::panic::catch_unwind(f).expect_err("the assert should have failed");
        e.downcast_ref::<String>().cloned().unwrap_or_default()
    }

    #[test]
    fn tolerance_is_absolute_plus_relative() {
        let t = Tol::new(0.1, 0.01);
        assert!(t.allows(10.2, 10.0)); // 0.2 ≤ 0.1 + 0.1
        assert!(!t.allows(10.25, 10.0));
        assert!(!t.allows(f64::NAN, f64::NAN));
        assert!(t.allows(f64::INFINITY, f64::INFINITY));
        assert!(!Tol::EXACT.allows(1.0, 1.0 + 1e-16 * 4.0));
    }

    #[test]
    fn slice_failure_names_first_index_values_difference_and_max() {
        let got = [1.0f32, 2.5, 3.0, 10.0];
        let want = [1.0f32, 2.0, 3.0, 4.0];
        let msg = panic_text(|| assert_slices_close("x", &got, &want, Tol::abs(0.1)));
        for part in [
            "x: 2 of 4",
            "first at index 1",
            "got 2.5",
            "want 2.0",
            "diff 5e-1",
            "max diff 6e0 at index 3",
        ] {
            assert!(msg.contains(part), "{part:?} missing from {msg:?}");
        }
    }

    #[test]
    fn nan_fails_and_ranks_as_the_largest_difference() {
        let msg =
            panic_text(|| assert_slices_close("n", &[0.0, f64::NAN], &[0.5, 0.0], Tol::abs(1.0)));
        assert!(
            msg.contains("first at index 1") && msg.contains("max diff inf at index 1"),
            "{msg}"
        );
        assert_eq!(max_abs_diff(&[1.0f32, 4.0], &[1.5, 2.0]), (2.0, 1));
    }

    #[test]
    fn matrix_failure_names_row_and_column() {
        let got = Mat3::from_cols_array(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 7.0, 1.0]);
        // Column 2, row 1 is 7.
        let msg = panic_text(|| assert_mat3_close("m", got, Mat3::IDENTITY, Tol::abs(1e-6)));
        assert!(msg.contains("(row 1, col 2)"), "{msg}");
        assert_mat4_close("same", Mat4::IDENTITY, Mat4::IDENTITY, Tol::EXACT);
    }

    #[test]
    fn vec3s_failure_names_the_point_and_distance() {
        let got = [Vec3::ZERO, Vec3::new(0.0, 3.0, 4.0)];
        let want = [Vec3::ZERO, Vec3::ZERO];
        let msg = panic_text(|| assert_vec3s_close("p", &got, &want, Tol::abs(1.0)));
        assert!(
            msg.contains("first point 1") && msg.contains("distance 5e0"),
            "{msg}"
        );
        assert_vec3_close("v", Vec3::X, Vec3::new(1.0, 1e-7, 0.0), Tol::abs(1e-6));
    }

    #[test]
    fn lengths_must_agree() {
        let msg = panic_text(|| assert_slices_close("l", &[1.0f32], &[1.0, 2.0], Tol::EXACT));
        assert!(msg.contains("lengths differ"), "{msg}");
    }
}
