//! [`TexNetWeights`]: every number of a TexNet as plain `f32`, the exchange format between
//! training (ddc-learn's `TexNet::plain_weights`) and inference ([`crate::PlainTexNet`]),
//! saved and loaded as `.safetensors` ([`TexNetWeights::save`], [`TexNetWeights::load`]).
//!
//! Tensors, named after the burn module's fields (block i of D, shapes from
//! [`TexNetArch::down`] / [`TexNetArch::up`]):
//!
//! | name | shape |
//! | --- | --- |
//! | `down.{i}.conv.weight` | `[C_out, C_in, 4, 4]` (burn `Conv2d`) |
//! | `down.{i}.conv.bias` | `[C_out]` |
//! | `down.{i}.norm.gamma`, `down.{i}.norm.beta` | `[C_out]`, for 0 < i < D − 1 |
//! | `up.{i}.conv.weight` | `[C_in, C_out, 4, 4]` (burn `ConvTranspose2d`) |
//! | `up.{i}.conv.bias` | `[C_out]` |
//! | `up.{i}.norm.gamma`, `up.{i}.norm.beta` | `[C_out]`, for i > 0 |

mod file;

use ddc_core::rng::SplitMix64;

use crate::arch::{LayerShape, TexNetArch};
use crate::TexNetError;

/// One convolution: `weight` `[C_out, C_in, 4, 4]` (down) or `[C_in, C_out, 4, 4]` (up, the
/// transposed convolution), `bias` `[C_out]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvWeights {
    /// The kernel, in the layout of its block (see the type docs).
    pub weight: Vec<f32>,
    /// The bias, `[C_out]`.
    pub bias: Vec<f32>,
}

/// An instance norm's affine parameters, `[C]` each.
#[derive(Clone, Debug, PartialEq)]
pub struct NormWeights {
    /// Scale γ.
    pub gamma: Vec<f32>,
    /// Shift β.
    pub beta: Vec<f32>,
}

/// One block: its convolution and, where the architecture has one, its norm.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockWeights {
    /// The convolution.
    pub conv: ConvWeights,
    /// The norm (present exactly where [`LayerShape::norm`]).
    pub norm: Option<NormWeights>,
}

/// Every tensor of a TexNet of architecture `arch` (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct TexNetWeights {
    /// The architecture.
    pub arch: TexNetArch,
    /// Down blocks 0..D (outermost first).
    pub down: Vec<BlockWeights>,
    /// Up blocks 0..D (index i mirrors down block i; 0 is the head).
    pub up: Vec<BlockWeights>,
}

impl TexNetWeights {
    /// Random weights for tests and benchmarks: convolution weights uniform in ±√(3 / fan_in)
    /// (unit variance of the outputs for unit inputs, so every level is non-trivial), biases
    /// in ±0.1, γ in 1 ± 0.2, β in ±0.1; the head's weights too (not the zero initialisation
    /// of training). Deterministic in `seed`.
    pub fn random(arch: &TexNetArch, seed: u64) -> Result<TexNetWeights, TexNetError> {
        arch.validate()?;
        let mut rng = SplitMix64::new(seed);
        let mut uniform = |n: usize, centre: f32, half: f32| -> Vec<f32> {
            (0..n)
                .map(|_| rng.range_f32(centre - half, centre + half))
                .collect()
        };
        let mut block = |s: LayerShape, fan_in: usize| BlockWeights {
            conv: ConvWeights {
                weight: uniform(s.weight_len(), 0.0, (3.0 / fan_in as f32).sqrt()),
                bias: uniform(s.c_out, 0.0, 0.1),
            },
            norm: s.norm.then(|| NormWeights {
                gamma: uniform(s.c_out, 1.0, 0.2),
                beta: uniform(s.c_out, 0.0, 0.1),
            }),
        };
        let mut down = Vec::with_capacity(arch.depth);
        for i in 0..arch.depth {
            let s = arch.down(i);
            down.push(block(s, s.c_in * 16));
        }
        let mut up = Vec::with_capacity(arch.depth);
        for i in 0..arch.depth {
            // Each output of a transposed convolution sums 4 taps per input channel.
            let s = arch.up(i);
            up.push(block(s, s.c_in * 4));
        }
        Ok(TexNetWeights {
            arch: arch.clone(),
            down,
            up,
        })
    }

    /// Every tensor with its name and the shape the architecture implies, in file order:
    /// down blocks, then up blocks, each conv weight, conv bias, [norm γ, norm β].
    pub fn tensors(&self) -> Vec<(String, Vec<usize>, &[f32])> {
        let mut v = Vec::new();
        let blocks = [("down", &self.down), ("up", &self.up)];
        for (stage, blocks) in blocks {
            for (i, b) in blocks.iter().enumerate() {
                let s = stage_shape(&self.arch, stage, i);
                let kernel = kernel_shape(stage, s);
                v.push((
                    format!("{stage}.{i}.conv.weight"),
                    kernel,
                    &b.conv.weight[..],
                ));
                v.push((
                    format!("{stage}.{i}.conv.bias"),
                    vec![s.c_out],
                    &b.conv.bias[..],
                ));
                if let Some(n) = &b.norm {
                    v.push((
                        format!("{stage}.{i}.norm.gamma"),
                        vec![s.c_out],
                        &n.gamma[..],
                    ));
                    v.push((format!("{stage}.{i}.norm.beta"), vec![s.c_out], &n.beta[..]));
                }
            }
        }
        v
    }

    /// Checks the architecture and that every array has the length its shape implies and every
    /// norm is present exactly where the architecture has one.
    pub fn validate(&self) -> Result<(), TexNetError> {
        self.arch.validate()?;
        let d = self.arch.depth;
        for (stage, blocks) in [("down", &self.down), ("up", &self.up)] {
            if blocks.len() != d {
                return Err(TexNetError::Inconsistent {
                    tensor: format!("{stage} blocks"),
                    expected: vec![d],
                    got: vec![blocks.len()],
                });
            }
            for (i, b) in blocks.iter().enumerate() {
                let s = stage_shape(&self.arch, stage, i);
                let name = |t: &str| format!("{stage}.{i}.{t}");
                let len = |t: &str, v: &[f32], want: usize| {
                    if v.len() == want {
                        Ok(())
                    } else {
                        Err(TexNetError::Inconsistent {
                            tensor: name(t),
                            expected: vec![want],
                            got: vec![v.len()],
                        })
                    }
                };
                len("conv.weight", &b.conv.weight, s.weight_len())?;
                len("conv.bias", &b.conv.bias, s.c_out)?;
                match (&b.norm, s.norm) {
                    (Some(n), true) => {
                        len("norm.gamma", &n.gamma, s.c_out)?;
                        len("norm.beta", &n.beta, s.c_out)?;
                    }
                    (None, false) => {}
                    (n, _) => {
                        return Err(TexNetError::Inconsistent {
                            tensor: name("norm"),
                            expected: vec![usize::from(s.norm)],
                            got: vec![usize::from(n.is_some())],
                        })
                    }
                }
            }
        }
        Ok(())
    }
}

/// The shape of block `i` of `stage` ("down" or "up").
fn stage_shape(arch: &TexNetArch, stage: &str, i: usize) -> LayerShape {
    if stage == "down" {
        arch.down(i)
    } else {
        arch.up(i)
    }
}

/// The kernel tensor's shape: `[C_out, C_in, 4, 4]` down, `[C_in, C_out, 4, 4]` up.
fn kernel_shape(stage: &str, s: LayerShape) -> Vec<usize> {
    if stage == "down" {
        vec![s.c_out, s.c_in, 4, 4]
    } else {
        vec![s.c_in, s.c_out, 4, 4]
    }
}
