//! [`TexNetArch`]: the numbers that fix a TexNet's shape, and the layer shapes they imply.
//!
//! Level i (0 ≤ i < D) has c_i = min(base · 2^i, max) channels at side S / 2^(i+1). Down block
//! i maps `[c_{i−1}, S/2^i, S/2^i]` (c_{−1} = `in_channels`) to `[c_i, S/2^(i+1), S/2^(i+1)]`;
//! up block i maps `[c_i (innermost) or 2 c_i, S/2^(i+1), …]` to `[c_{i−1}, S/2^i, …]`
//! (3 channels for the outermost, the head).

use serde::{Deserialize, Serialize};

use crate::TexNetError;

/// Largest texture side accepted (keeps every size product far from overflow).
pub const MAX_SIZE: usize = 8192;
/// Largest channel width accepted.
pub const MAX_WIDTH: usize = 4096;

/// The most activation values ([`TexNetArch::activation_values`]) an architecture may have:
/// 2²⁹ values, 2 GiB of f32 (the `paper` network needs about 0.1 G).
pub const MAX_ACTIVATION_VALUES: u64 = 1 << 29;

/// The shape of a TexNet (serde). See the crate docs for the architecture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TexNetArch {
    /// Input channels C_in: 3(F+1) normal-map channels + 6 camera channels (15 for F = 2).
    pub in_channels: usize,
    /// Texture side S (a power of two): input `[C_in, S, S]`, output `[3, S, S]`.
    pub size: usize,
    /// Channels of the outermost level c_0.
    pub base_width: usize,
    /// Channel cap: c_i = min(base · 2^i, max).
    pub max_width: usize,
    /// Number D of stride-2 down blocks (and of up blocks); S / 2^D ≥ 1.
    pub depth: usize,
    /// Dropout probability of the up blocks that have it (training only).
    pub dropout: f64,
    /// How many of the first up blocks in execution order (the innermost first) use dropout;
    /// at most D − 1 (never the head).
    pub up_dropout_blocks: usize,
}

/// One convolution of a TexNet: `[c_in, side_in, side_in]` → `[c_out, side_out, side_out]`,
/// 4×4 kernel, stride 2, padding 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerShape {
    /// Input channels (for an up block after the innermost: the skip plus the up path).
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
    /// Input side.
    pub side_in: usize,
    /// Output side (half the input for a down block, twice for an up block).
    pub side_out: usize,
    /// Whether an instance norm follows.
    pub norm: bool,
}

impl LayerShape {
    /// Multiply-adds of the convolution: `c_out · c_in · 16 · side_out²` down,
    /// `c_in · c_out · 16 · side_in²` up (each input texel meets 16 taps; each output texel 4
    /// per input channel).
    pub fn multiply_adds(&self) -> u64 {
        let side = self.side_in.min(self.side_out) as u64;
        self.c_out as u64 * self.c_in as u64 * 16 * side * side
    }

    /// Values of the input `[c_in, side_in, side_in]`.
    pub fn input_len(&self) -> usize {
        self.c_in * self.side_in * self.side_in
    }

    /// Values of the output `[c_out, side_out, side_out]`.
    pub fn output_len(&self) -> usize {
        self.c_out * self.side_out * self.side_out
    }

    /// Weights of the convolution: `c_in · c_out · 16`.
    pub fn weight_len(&self) -> usize {
        self.c_in * self.c_out * 16
    }
}

impl TexNetArch {
    /// Input channels for `frames_back` = F earlier frames: 3(F+1) + 6.
    pub const fn input_channels(frames_back: usize) -> usize {
        3 * (frames_back + 1) + 6
    }

    /// The `tiny` preset (64² texture, F = 2).
    pub fn tiny() -> Self {
        Self {
            in_channels: Self::input_channels(2),
            size: 64,
            base_width: 8,
            max_width: 32,
            depth: 6,
            dropout: 0.5,
            up_dropout_blocks: 1,
        }
    }

    /// The `demo` preset (256² texture, F = 2): a narrow UNet chosen by measurement so that one
    /// training step (batch 2) and the plain forward fit a 2-core CPU.
    pub fn demo() -> Self {
        Self {
            in_channels: Self::input_channels(2),
            size: 256,
            base_width: 16,
            max_width: 64,
            depth: 8,
            dropout: 0.5,
            up_dropout_blocks: 2,
        }
    }

    /// The `paper` preset (1024² texture, F = 2): pix2pix's widths (64 → 512) with two more
    /// levels for 1024² (D = 10).
    pub fn paper() -> Self {
        Self {
            in_channels: Self::input_channels(2),
            size: 1024,
            base_width: 64,
            max_width: 512,
            depth: 10,
            dropout: 0.5,
            up_dropout_blocks: 3,
        }
    }

    /// Checks every field (see their docs).
    pub fn validate(&self) -> Result<(), TexNetError> {
        let err = |field: &'static str, message: String| Err(TexNetError::Arch { field, message });
        if self.in_channels == 0 || self.in_channels > MAX_WIDTH {
            return err(
                "in_channels",
                format!("{} is not in 1..={MAX_WIDTH}", self.in_channels),
            );
        }
        if !self.size.is_power_of_two() || !(2..=MAX_SIZE).contains(&self.size) {
            return err(
                "size",
                format!("{} is not a power of two in 2..={MAX_SIZE}", self.size),
            );
        }
        if self.base_width == 0 || self.base_width > MAX_WIDTH {
            return err(
                "base_width",
                format!("{} is not in 1..={MAX_WIDTH}", self.base_width),
            );
        }
        if self.max_width < self.base_width || self.max_width > MAX_WIDTH {
            return err(
                "max_width",
                format!(
                    "{} is not in base_width ({})..={MAX_WIDTH}",
                    self.max_width, self.base_width
                ),
            );
        }
        let levels = self.size.trailing_zeros() as usize;
        if self.depth == 0 || self.depth > levels {
            return err(
                "depth",
                format!(
                    "{} is not in 1..={levels} (size {} halves {levels} times)",
                    self.depth, self.size
                ),
            );
        }
        if !self.dropout.is_finite() || !(0.0..1.0).contains(&self.dropout) {
            return err("dropout", format!("{} is not in [0, 1)", self.dropout));
        }
        if self.up_dropout_blocks >= self.depth {
            return err(
                "up_dropout_blocks",
                format!(
                    "{} is more than depth − 1 = {} (the head has no dropout)",
                    self.up_dropout_blocks,
                    self.depth - 1
                ),
            );
        }
        // The plain network allocates its activations from these numbers alone (a weight
        // file's metadata): bound them, so a small file cannot ask for gigabytes.
        let values = self.activation_values();
        if values > MAX_ACTIVATION_VALUES {
            return err(
                "size",
                format!(
                    "{values} activation values (size {}, widths {}..{}) exceed the budget of \
                     {MAX_ACTIVATION_VALUES}",
                    self.size, self.base_width, self.max_width
                ),
            );
        }
        Ok(())
    }

    /// Values of one forward pass's input, activations and output: what the plain network
    /// allocates (`u64`: no overflow for any field values that pass the other checks).
    pub fn activation_values(&self) -> u64 {
        let layers: u64 = (0..self.depth)
            .map(|i| (self.down(i).output_len() + self.up(i).output_len()) as u64)
            .sum();
        self.input_len() as u64 + layers + self.texture_len() as u64
    }

    /// Channels c_i of level `i`: min(base · 2^i, max).
    pub fn width(&self, level: usize) -> usize {
        let doubled = self
            .base_width
            .checked_shl(level.min(31) as u32)
            .unwrap_or(usize::MAX);
        doubled.min(self.max_width)
    }

    /// Side of level `i`'s activations: S / 2^(i+1).
    pub fn side(&self, level: usize) -> usize {
        self.size >> (level + 1)
    }

    /// Down block `i` (0 ≤ i < D): LeakyReLU (not for i = 0), conv, norm (not for i = 0 nor
    /// the innermost).
    pub fn down(&self, i: usize) -> LayerShape {
        LayerShape {
            c_in: if i == 0 {
                self.in_channels
            } else {
                self.width(i - 1)
            },
            c_out: self.width(i),
            side_in: self.size >> i,
            side_out: self.side(i),
            norm: i > 0 && i + 1 < self.depth,
        }
    }

    /// Up block `i` (0 ≤ i < D, the head is 0): ReLU, transposed conv, norm (not for the head),
    /// dropout when [`Self::has_dropout`].
    pub fn up(&self, i: usize) -> LayerShape {
        let c = self.width(i);
        LayerShape {
            c_in: if i + 1 == self.depth { c } else { 2 * c },
            c_out: if i == 0 { 3 } else { self.width(i - 1) },
            side_in: self.side(i),
            side_out: self.size >> i,
            norm: i > 0,
        }
    }

    /// Whether up block `i` has dropout (training only): the first
    /// [`Self::up_dropout_blocks`] in execution order, i ≥ D − up_dropout_blocks.
    pub fn has_dropout(&self, i: usize) -> bool {
        i > 0 && i + self.up_dropout_blocks >= self.depth
    }

    /// Multiply-adds of one forward pass (one image): the sum over the 2D convolutions. The
    /// instance norms, activations and head add O(activations), not counted.
    pub fn multiply_adds(&self) -> u64 {
        (0..self.depth)
            .map(|i| self.down(i).multiply_adds() + self.up(i).multiply_adds())
            .sum()
    }

    /// Number of trainable parameters (weights, biases, γ and β).
    pub fn parameters(&self) -> usize {
        (0..self.depth)
            .flat_map(|i| [self.down(i), self.up(i)])
            .map(|l| l.weight_len() + l.c_out + if l.norm { 2 * l.c_out } else { 0 })
            .sum()
    }

    /// Values of the input `[C_in, S, S]`.
    pub fn input_len(&self) -> usize {
        self.in_channels * self.size * self.size
    }

    /// Values of a texture `[3, S, S]` (the static texture, the output).
    pub fn texture_len(&self) -> usize {
        3 * self.size * self.size
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_a_weight_file_cannot_ask_for_gigabytes_of_activations() {
        let paper = TexNetArch::paper();
        assert!(paper.activation_values() < MAX_ACTIVATION_VALUES / 4);
        let huge = TexNetArch {
            size: MAX_SIZE,
            base_width: 64,
            max_width: 64,
            depth: 4,
            up_dropout_blocks: 1,
            ..paper
        };
        let e = huge.validate().unwrap_err().to_string();
        assert!(e.contains("size") && e.contains("budget"), "{e}");
    }

    #[test]
    fn presets_validate_and_chain_their_layers() {
        for a in [TexNetArch::tiny(), TexNetArch::demo(), TexNetArch::paper()] {
            a.validate().unwrap();
            assert_eq!(a.in_channels, 15);
            let d = a.depth;
            for i in 0..d {
                let (down, up) = (a.down(i), a.up(i));
                assert_eq!(down.side_out * 2, down.side_in);
                assert_eq!(
                    up.side_out, down.side_in,
                    "up {i} restores down {i}'s input side"
                );
                if i + 1 < d {
                    assert_eq!(a.down(i + 1).c_in, down.c_out);
                    assert_eq!(up.c_in, down.c_out + a.up(i + 1).c_out, "skip + up path");
                }
            }
            assert_eq!(a.up(0).c_out, 3);
            assert_eq!(a.up(0).side_out, a.size);
        }
    }

    #[test]
    fn full_pix2pix_width_is_6_gmac_at_256_or_18_counted_per_output_texel() {
        // pix2pix's UNet-256 (54.4 M parameters) with 15 input channels. Profilers that count a
        // transposed convolution's taps per *output* texel (C_in · C_out · 16 · side_out²)
        // count each up block 4× (stride²): the ~18 GMAC usually quoted.
        let a = TexNetArch {
            base_width: 64,
            max_width: 512,
            ..TexNetArch::demo()
        };
        let g = a.multiply_adds() as f64 / 1e9;
        assert!((6.0..6.5).contains(&g), "{g} GMAC");
        let per_output: u64 = (0..a.depth)
            .map(|i| a.down(i).multiply_adds() + 4 * a.up(i).multiply_adds())
            .sum();
        let g = per_output as f64 / 1e9;
        assert!(
            (17.5..19.0).contains(&g),
            "{g} GMAC counted per output texel"
        );
        let p = a.parameters() as f64 / 1e6;
        assert!((54.0..55.0).contains(&p), "{p} M parameters");
    }

    #[test]
    fn invalid_fields_are_named() {
        let bad = [
            (
                TexNetArch {
                    size: 100,
                    ..TexNetArch::tiny()
                },
                "size",
            ),
            (
                TexNetArch {
                    depth: 7,
                    ..TexNetArch::tiny()
                },
                "depth",
            ),
            (
                TexNetArch {
                    max_width: 4,
                    ..TexNetArch::tiny()
                },
                "max_width",
            ),
            (
                TexNetArch {
                    dropout: 1.0,
                    ..TexNetArch::tiny()
                },
                "dropout",
            ),
            (
                TexNetArch {
                    up_dropout_blocks: 6,
                    ..TexNetArch::tiny()
                },
                "up_dropout_blocks",
            ),
            (
                TexNetArch {
                    in_channels: 0,
                    ..TexNetArch::tiny()
                },
                "in_channels",
            ),
        ];
        for (arch, field) in bad {
            match arch.validate() {
                Err(TexNetError::Arch { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: expected an Arch error, got {other:?}"),
            }
        }
    }
}
