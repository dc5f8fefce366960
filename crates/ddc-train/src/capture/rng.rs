//! A small seeded generator whose whole state is four `u64`s, so a checkpoint can store it
//! and a resumed run draws exactly the numbers the uninterrupted run would have drawn.

use serde::{Deserialize, Serialize};

/// xoshiro256** seeded through the project's one SplitMix64 ([`ddc_core::rng::SplitMix64`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rng {
    /// The generator state (never all zero).
    pub state: [u64; 4],
}

impl Rng {
    /// The generator for `seed`.
    pub fn new(seed: u64) -> Rng {
        let mut seeder = ddc_core::rng::SplitMix64::new(seed);
        Rng {
            state: std::array::from_fn(|_| seeder.next_u64()),
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.state;
        let out = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// Uniform in `[0, n)` (Lemire's multiply-shift; `0` for `n = 0`).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }

    /// Uniform in `[0, 1)` with 24 random bits.
    pub fn unit_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// `k` distinct indices of `0..n` in random order (all of them, shuffled, when `k ≥ n`):
    /// a partial Fisher–Yates shuffle.
    pub fn choose(&mut self, n: usize, k: usize) -> Vec<usize> {
        let mut v: Vec<usize> = (0..n).collect();
        let k = k.min(n);
        for i in 0..k {
            let j = i + self.below(n - i);
            v.swap(i, j);
        }
        v.truncate(k);
        v
    }
}
