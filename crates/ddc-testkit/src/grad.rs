//! Central finite differences of a scalar function, checked against an analytic gradient.

use crate::close::{Real, Tol};

/// `∂f/∂p_i ≈ (f(p + h e_i) − f(p − h e_i)) / (p_i⁺ − p_i⁻)` for every `i`, where `p_i^±`
/// are the perturbed parameters as actually stored (so rounding an `f32` step is accounted
/// for). `f` sees the whole parameter slice with one entry perturbed.
pub fn central_differences<T: Real>(params: &[T], h: f64, f: impl FnMut(&[T]) -> f64) -> Vec<f64> {
    let all: Vec<usize> = (0..params.len()).collect();
    central_differences_at(params, &all, h, f)
}

/// [`central_differences`] for the entries `indices` only (in that order).
pub fn central_differences_at<T: Real>(
    params: &[T],
    indices: &[usize],
    h: f64,
    mut f: impl FnMut(&[T]) -> f64,
) -> Vec<f64> {
    let mut p = params.to_vec();
    indices
        .iter()
        .map(|&i| {
            let x = p[i];
            let (plus, minus) = (T::from_f64(x.to_f64() + h), T::from_f64(x.to_f64() - h));
            assert!(
                plus.to_f64() > minus.to_f64(),
                "central differences: step {h:e} vanishes at parameter {i} = {x:?}"
            );
            p[i] = plus;
            let fp = f(&p);
            p[i] = minus;
            let fm = f(&p);
            p[i] = x;
            (fp - fm) / (plus.to_f64() - minus.to_f64())
        })
        .collect()
}

/// The outcome of a gradient check.
#[derive(Debug, Clone, PartialEq)]
pub struct GradReport {
    /// Parameter indices checked.
    pub indices: Vec<usize>,
    /// Finite-difference estimates, one per checked index.
    pub numeric: Vec<f64>,
    /// The analytic gradient at the checked indices.
    pub analytic: Vec<f64>,
    /// The checked index with the largest `|analytic − numeric| / allowed`, with both values,
    /// their difference and the allowed difference: `(index, analytic, numeric, diff, allowed)`.
    pub worst: Option<(usize, f64, f64, f64, f64)>,
    /// How many checked entries are outside tolerance.
    pub failures: usize,
    /// `max |numeric|`: a check whose finite differences are all ~0 proves little.
    pub max_numeric: f64,
}

/// Checks `analytic[i]` (the full gradient, one entry per parameter) against central
/// differences of `f` at `indices`, with the tolerance taken relative to the numeric value.
pub fn check_gradient_at<T: Real, G: Real>(
    params: &[T],
    analytic: &[G],
    indices: &[usize],
    h: f64,
    tol: Tol,
    f: impl FnMut(&[T]) -> f64,
) -> GradReport {
    assert_eq!(
        params.len(),
        analytic.len(),
        "gradient check: {} parameters but {} gradient entries",
        params.len(),
        analytic.len()
    );
    let numeric = central_differences_at(params, indices, h, f);
    let analytic: Vec<f64> = indices.iter().map(|&i| analytic[i].to_f64()).collect();
    let mut worst: Option<(usize, f64, f64, f64, f64)> = None;
    let (mut worst_ratio, mut failures) = (-1.0f64, 0usize);
    for ((&i, &a), &n) in indices.iter().zip(&analytic).zip(&numeric) {
        let diff = (a - n).abs();
        let allowed = tol.allowed(n);
        if !tol.allows_diff(diff, n) {
            failures += 1;
        }
        let ratio = diff / allowed.max(f64::MIN_POSITIVE);
        let ratio = if ratio.is_nan() { f64::INFINITY } else { ratio };
        if ratio > worst_ratio {
            worst_ratio = ratio;
            worst = Some((i, a, n, diff, allowed));
        }
    }
    let max_numeric = numeric.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    GradReport {
        indices: indices.to_vec(),
        numeric,
        analytic,
        worst,
        failures,
        max_numeric,
    }
}

/// Asserts the analytic gradient of `f` at `params` matches central differences with step
/// `h` at every index: `|analytic_i − numeric_i| ≤ tol.abs + tol.rel · |numeric_i|`. Also
/// fails when every finite difference is within `tol.abs` of zero (the check could not fail
/// on a wrong-but-zero gradient); check such a function with [`check_gradient_at`].
#[track_caller]
pub fn assert_gradient<T: Real, G: Real>(
    what: &str,
    params: &[T],
    analytic: &[G],
    h: f64,
    tol: Tol,
    f: impl FnMut(&[T]) -> f64,
) {
    let all: Vec<usize> = (0..params.len()).collect();
    assert_gradient_at(what, params, analytic, &all, h, tol, f);
}

/// [`assert_gradient`] at the parameter entries `indices` only.
#[track_caller]
pub fn assert_gradient_at<T: Real, G: Real>(
    what: &str,
    params: &[T],
    analytic: &[G],
    indices: &[usize],
    h: f64,
    tol: Tol,
    f: impl FnMut(&[T]) -> f64,
) {
    let r = check_gradient_at(params, analytic, indices, h, tol, f);
    if r.failures > 0 {
        let (i, a, n, d, allowed) = r.worst.expect("a failure has a worst entry");
        panic!(
            "{what}: {} of {} gradient entries differ from central differences (h {h:e}); \
             worst at parameter {i}: analytic {a:e}, numeric {n:e}, diff {d:e} (allowed {allowed:e})",
            r.failures,
            r.indices.len(),
        );
    }
    assert!(
        r.max_numeric > tol.abs,
        "{what}: every finite difference is within {:e} of zero (max {:e}): the check is vacuous",
        tol.abs,
        r.max_numeric
    );
}

/// Asserts precomputed finite differences `numeric[k]` (at parameter `indices[k]`) against the
/// analytic gradient `analytic` (one entry per parameter) with a tolerance relative to the
/// check's own scale: `|analytic_i − numeric_k| ≤ rel · max(|numeric_k|, 0.1 · max_j
/// |numeric_j|, floor)`, so entries near zero are judged against the gradient's size rather
/// than their own. Fails when every finite difference is within `floor` of zero (a vacuous
/// check), naming the entry, both values and the allowed difference otherwise.
#[track_caller]
pub fn assert_gradient_scaled<G: Real>(
    what: &str,
    analytic: &[G],
    numeric: &[f64],
    indices: &[usize],
    rel: f64,
    floor: f64,
) {
    assert_eq!(
        numeric.len(),
        indices.len(),
        "{what}: {} finite differences for {} indices",
        numeric.len(),
        indices.len()
    );
    let big = numeric.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        big > floor,
        "{what}: every checked gradient is ~0 ({big:.3e}), the check is vacuous"
    );
    for (&i, &n) in indices.iter().zip(numeric) {
        let a = analytic[i].to_f64();
        let allowed = rel * n.abs().max(0.1 * big).max(floor);
        let diff = (a - n).abs();
        assert!(
            diff <= allowed,
            "{what}: entry {i}: analytic {a:.6e} vs finite differences {n:.6e} (diff {diff:.3e}, \
             allowed {allowed:.3e})"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cubic(p: &[f64]) -> f64 {
        p.iter()
            .enumerate()
            .map(|(i, x)| (i as f64 + 1.0) * x * x * x)
            .sum()
    }

    #[test]
    fn central_differences_of_a_cubic_are_second_order_accurate() {
        let p = [0.5, -1.0, 2.0];
        let fd = central_differences(&p, 1e-4, cubic);
        for (i, (x, d)) in p.iter().zip(&fd).enumerate() {
            let want = 3.0 * (i as f64 + 1.0) * x * x;
            // Error of a central difference of x³ is h² · k exactly.
            assert!((d - want).abs() < 1e-6, "entry {i}: {d} vs {want}");
        }
    }

    #[test]
    fn f32_parameters_use_the_stored_step() {
        // At 1000 the f32 spacing is 6.1e-5: p ± 1e-3 is not 1000 ± 1e-3 exactly, and
        // dividing by 2h instead of the stored step would be off by ~1e-2.
        let p = [1000.0f32];
        let fd = central_differences(&p, 1e-3, |q| f64::from(q[0]) * 2.0);
        assert!((fd[0] - 2.0).abs() < 1e-9, "{fd:?}");
        let e = std::panic::catch_unwind(|| central_differences(&p, 1e-6, |q| f64::from(q[0])))
            .expect_err("a step below the f32 spacing must be refused");
        let msg = e.downcast_ref::<String>().cloned().unwrap_or_default();
        assert!(msg.contains("vanishes at parameter 0"), "{msg}");
    }

    #[test]
    fn wrong_gradient_is_reported_at_its_worst_index() {
        let p = [0.5, -1.0, 2.0];
        let mut g: Vec<f64> = p
            .iter()
            .enumerate()
            .map(|(i, x)| 3.0 * (i as f64 + 1.0) * x * x)
            .collect();
        assert_gradient("cubic", &p, &g, 1e-4, Tol::new(1e-6, 1e-6), cubic);
        g[2] += 0.5;
        let e = std::panic::catch_unwind(|| {
            assert_gradient("cubic", &p, &g, 1e-4, Tol::new(1e-6, 1e-6), cubic)
        })
        .expect_err("must fail");
        let msg = e.downcast_ref::<String>().cloned().unwrap_or_default();
        assert!(
            msg.contains("1 of 3") && msg.contains("worst at parameter 2"),
            "{msg}"
        );
    }

    #[test]
    fn all_zero_gradient_check_is_vacuous() {
        let e = std::panic::catch_unwind(|| {
            assert_gradient(
                "flat",
                &[1.0f64, 2.0],
                &[0.0f64, 0.0],
                1e-3,
                Tol::abs(1e-9),
                |_| 3.0,
            )
        })
        .expect_err("must fail");
        let msg = e.downcast_ref::<String>().cloned().unwrap_or_default();
        assert!(msg.contains("vacuous"), "{msg}");
        let r = check_gradient_at(&[1.0f64], &[0.0f64], &[0], 1e-3, Tol::abs(1e-9), |_| 3.0);
        assert_eq!((r.failures, r.max_numeric), (0, 0.0));
    }

    #[test]
    fn scaled_gradient_check_judges_small_entries_by_the_gradients_size() {
        let analytic = [1.0f32, 0.0005, -2.0];
        // Entry 1 is off by 5e-4, small against 0.1 · max |numeric| = 0.2: it passes.
        assert_gradient_scaled("ok", &analytic, &[1.0, 0.0, -2.0], &[0, 1, 2], 1e-2, 1e-3);
        let wrong = std::panic::catch_unwind(|| {
            assert_gradient_scaled("bad", &analytic, &[1.1, 0.0, -2.0], &[0, 1, 2], 1e-2, 1e-3)
        })
        .expect_err("entry 0 is off by 10 %");
        let msg = wrong.downcast_ref::<String>().cloned().unwrap_or_default();
        assert!(msg.contains("entry 0"), "{msg}");
        let vacuous = std::panic::catch_unwind(|| {
            assert_gradient_scaled("zero", &[0.0f32; 2], &[0.0, 1e-6], &[0, 1], 1e-2, 1e-3)
        });
        assert!(vacuous.is_err(), "an all-zero check must fail");
    }
}
