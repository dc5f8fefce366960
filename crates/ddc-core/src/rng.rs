//! The project's one small deterministic random generator: SplitMix64 (Steele, Lea and
//! Flood, "Fast splittable pseudorandom number generators", 2014).
//!
//! Written out here rather than taken from a crate so that the same seed gives the same
//! numbers on every platform and in every future build: studio captures are byte-identical
//! for the same preset and seed, and embedded graphs are identical for the same
//! [`GraphParams`](https://docs.rs/ddc-character) seed. Changing any constant or the order of
//! operations below changes every synthetic capture.
//!
//! Generators with larger state (e.g. the training sampler's xoshiro256**) seed themselves
//! from [`SplitMix64::new`]`(seed)` by drawing [`SplitMix64::next_u64`] as often as they have
//! state words, as their authors recommend.

/// Golden-ratio increment of the SplitMix64 state (`⌊2⁶⁴ / φ⌋`, odd).
pub const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// Multiplier that decorrelates the streams of [`SplitMix64::for_stream`].
const STREAM_MUL: u64 = 0xD6E8_FEB8_6659_FD93;

/// The SplitMix64 output function of one state: `splitmix64(s)` is what
/// [`SplitMix64::new`]`(s).`[`next_u64`](SplitMix64::next_u64)`()` returns — a stateless
/// 64-bit hash with full avalanche, e.g. to pick a start vertex from `seed ^ splitmix64(c)`.
pub const fn splitmix64(state: u64) -> u64 {
    let mut z = state.wrapping_add(GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// SplitMix64: 64 bits of state, period 2⁶⁴, every seed valid (zero included).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The generator whose state is `seed` (the first output is [`splitmix64`]`(seed)`).
    pub const fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// One of many independent generators for `seed`: state `seed ^ stream · 0xD6E8…FD93`,
    /// with the first output discarded. Parts of a program that draw from different streams
    /// (texture, motions, cameras) do not shift when one of them draws more numbers.
    pub fn for_stream(seed: u64, stream: u64) -> Self {
        let mut r = SplitMix64::new(seed ^ stream.wrapping_mul(STREAM_MUL));
        r.next_u64();
        r
    }

    /// The current state: [`SplitMix64::new`] of it continues this generator exactly.
    pub const fn state(&self) -> u64 {
        self.state
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let out = splitmix64(self.state);
        self.state = self.state.wrapping_add(GAMMA);
        out
    }

    /// Uniform in `[0, 1)` from the top 24 bits (every value exactly representable).
    pub fn unit_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[0, 1)` from the top 53 bits (every value exactly representable).
    pub fn unit_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// `lo + (hi − lo) · u` with `u` from [`SplitMix64::unit_f32`]: uniform in `[lo, hi)`.
    pub fn range_f32(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit_f32()
    }

    /// `lo + (hi − lo) · u` with `u` from [`SplitMix64::unit_f64`]: uniform in `[lo, hi)`.
    pub fn range_f64(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit_f64()
    }

    /// Uniform in `[0, n)` by Lemire's multiply-shift (`0` for `n = 0`).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first outputs for seed 1234567, the standard test vector of the reference C
    /// implementation (`splitmix64.c`); the studio's and the graph sampler's former copies
    /// produced the same numbers.
    #[test]
    fn matches_the_reference_sequence() {
        let mut r = SplitMix64::new(1234567);
        let want = [
            6457827717110365317u64,
            3203168211198807973,
            9817491932198370423,
            4593380528125082431,
            16408922859458223821,
        ];
        for (i, &w) in want.iter().enumerate() {
            let got = r.next_u64();
            assert_eq!(got, w, "output {i}: got {got}, want {w}");
        }
    }

    #[test]
    fn splitmix64_is_the_first_output_of_new() {
        for seed in [0u64, 1, 42, u64::MAX, GAMMA] {
            assert_eq!(
                splitmix64(seed),
                SplitMix64::new(seed).next_u64(),
                "seed {seed}"
            );
        }
    }

    #[test]
    fn state_continues_the_generator() {
        let mut a = SplitMix64::for_stream(9, 7);
        a.next_u64();
        let mut b = SplitMix64::new(a.state());
        for i in 0..8 {
            assert_eq!(a.next_u64(), b.next_u64(), "draw {i}");
        }
    }

    #[test]
    fn floats_stay_in_their_half_open_ranges() {
        let mut r = SplitMix64::new(3);
        for i in 0..10_000 {
            let (f, d) = (r.unit_f32(), r.unit_f64());
            assert!((0.0..1.0).contains(&f), "draw {i}: unit_f32 {f}");
            assert!((0.0..1.0).contains(&d), "draw {i}: unit_f64 {d}");
            let x = r.range_f32(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&x), "draw {i}: range_f32 {x}");
            let n = r.below(7);
            assert!(n < 7, "draw {i}: below(7) = {n}");
        }
        assert_eq!(r.below(0), 0);
    }
}
