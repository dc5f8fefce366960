//! Deterministic test inputs on [`ddc_core::rng::SplitMix64`].

use ddc_core::rng::SplitMix64;
use glam::Vec3;

/// `n` values uniform in `[-1, 1)` from [`TestRng`] seeded with `seed`: the test inputs of the
/// kernel and network tests.
pub fn signed_values(n: usize, seed: u64) -> Vec<f32> {
    TestRng::new(seed).vec_f32(n, -1.0, 1.0)
}

/// A seeded generator of test inputs: the same seed gives the same inputs on every machine.
#[derive(Debug, Clone)]
pub struct TestRng(SplitMix64);

impl TestRng {
    /// The generator for `seed`.
    pub fn new(seed: u64) -> Self {
        TestRng(SplitMix64::new(seed))
    }

    /// The underlying SplitMix64.
    pub fn inner(&mut self) -> &mut SplitMix64 {
        &mut self.0
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in `[0, 1)`, 53 bits.
    pub fn unit(&mut self) -> f64 {
        self.0.unit_f64()
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.range_f64(lo, hi)
    }

    /// Uniform in `[lo, hi)` as `f32` (drawn in `f64`, then rounded).
    pub fn range_f32(&mut self, lo: f32, hi: f32) -> f32 {
        self.range(f64::from(lo), f64::from(hi)) as f32
    }

    /// Uniform in `[0, n)` (`0` for `n = 0`).
    pub fn below(&mut self, n: usize) -> usize {
        self.0.below(n)
    }

    /// `n` values uniform in `[lo, hi)`.
    pub fn vec_f32(&mut self, n: usize, lo: f32, hi: f32) -> Vec<f32> {
        (0..n).map(|_| self.range_f32(lo, hi)).collect()
    }

    /// `n` values uniform in `[lo, hi)`.
    pub fn vec_f64(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.range(lo, hi)).collect()
    }

    /// A point uniform in the box `[lo, hi)³` (x, then y, then z drawn).
    pub fn vec3(&mut self, lo: f32, hi: f32) -> Vec3 {
        let x = self.range_f32(lo, hi);
        let y = self.range_f32(lo, hi);
        let z = self.range_f32(lo, hi);
        Vec3::new(x, y, z)
    }

    /// A unit vector uniform on the sphere (rejection sampling in the unit ball).
    pub fn unit_vec3(&mut self) -> Vec3 {
        loop {
            let v = self.vec3(-1.0, 1.0);
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_inputs_and_ranges_hold() {
        let (mut a, mut b) = (TestRng::new(5), TestRng::new(5));
        assert_eq!(a.vec_f32(16, -1.0, 1.0), b.vec_f32(16, -1.0, 1.0));
        for i in 0..1000 {
            let x = a.range_f32(2.0, 3.0);
            assert!((2.0..3.0).contains(&x), "draw {i}: {x}");
            let u = a.unit_vec3();
            assert!(
                (u.length() - 1.0).abs() < 1e-6,
                "draw {i}: |u| = {}",
                u.length()
            );
        }
    }
}
