//! TexNet (Sec. 3.6, "Dynamic Texture Regression") as a burn module, the training twin of
//! `ddc_texnet::PlainTexNet`: the same pix2pix UNet (architecture in the `ddc_texnet` crate
//! docs) from burn's `Conv2d`, `ConvTranspose2d`, `InstanceNorm` and `Dropout`, with the same
//! weight layout, so [`TexNet::plain_weights`] is a copy.
//!
//! The convolutions run ddc-texnet's kernels as a custom autodiff op on the Flex backend
//! ([`op`], a training step ~2.5× faster than with burn-flex's at 256²), burn's
//! `Conv2d` / `ConvTranspose2d` elsewhere or when asked ([`ConvImpl`]); the parameters are
//! burn's modules either way.
//!
//! Initialisation follows pix2pix: convolution weights N(0, 0.02), biases 0, norms γ = 1,
//! β = 0; the head's transposed convolution is all zeros, so an untrained network outputs the
//! (clamped) static texture: `sigmoid(static_logit + 0)`.

pub mod op;

use burn::backend::{Dispatch, DispatchDevice};
use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig};
use burn::nn::PaddingConfig2d;
use burn::nn::{Dropout, DropoutConfig, Initializer, InstanceNorm, InstanceNormConfig};
use burn::tensor::activation::{leaky_relu, relu, sigmoid};
use burn::tensor::{DType, Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

pub use ddc_texnet::{static_logit, TexNetArch, TexNetWeights};
use ddc_texnet::{BlockWeights, ConvWeights, NormWeights, LEAKY_SLOPE, NORM_EPSILON};

/// Errors of the burn TexNet.
#[derive(Debug, thiserror::Error)]
pub enum TexNetError {
    /// The architecture or plain weights are unusable (ddc-texnet's error).
    #[error(transparent)]
    Plain(#[from] ddc_texnet::TexNetError),
    /// An input tensor has the wrong shape.
    #[error("TexNet input `{what}`: expected shape {expected}, got {got:?}")]
    Shape {
        /// The argument.
        what: &'static str,
        /// The shape it must have.
        expected: String,
        /// The shape given.
        got: Vec<usize>,
    },
    /// A parameter's values could not be read as f32.
    #[error("TexNet parameter `{tensor}`: {message}")]
    Values {
        /// The parameter (its name in the weight file).
        tensor: String,
        /// What went wrong.
        message: String,
    },
}

/// Which convolutions a [`TexNet`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ConvImpl {
    /// ddc-texnet's kernels ([`op`]) on Flex with `f32` tensors, burn's elsewhere.
    #[default]
    Auto,
    /// Always burn's `Conv2d` / `ConvTranspose2d`.
    Burn,
}

/// Down block i: [LeakyReLU] → Conv 4×4/2 → [InstanceNorm].
#[derive(Module, Debug)]
pub struct DownBlock {
    /// `weight: [C_out, C_in, 4, 4]`, `bias: [C_out]`.
    pub conv: Conv2d,
    /// For 0 < i < D − 1.
    pub norm: Option<InstanceNorm>,
}

/// Up block i: ReLU → ConvTranspose 4×4/2 → [InstanceNorm] → [Dropout].
#[derive(Module, Debug)]
pub struct UpBlock {
    /// `weight: [C_in, C_out, 4, 4]`, `bias: [C_out]`.
    pub conv: ConvTranspose2d,
    /// For i > 0.
    pub norm: Option<InstanceNorm>,
    /// For the first `up_dropout_blocks` in execution order ([`TexNetArch::has_dropout`]).
    pub dropout: Option<Dropout>,
}

/// TexNet on burn tensors (see the module docs).
#[derive(Module, Debug)]
pub struct TexNet {
    /// Down blocks 0..D, outermost first.
    pub down: Vec<DownBlock>,
    /// Up blocks 0..D (block i mirrors down block i; 0 is the head).
    pub up: Vec<UpBlock>,
    #[module(skip)]
    arch: TexNetArch,
    #[module(skip)]
    conv: ConvImpl,
}

impl TexNet {
    /// A freshly initialised TexNet of `arch` on `device` (see the module docs).
    pub fn new(arch: &TexNetArch, device: &Device) -> Result<TexNet, TexNetError> {
        arch.validate()?;
        let weights = Initializer::Normal {
            mean: 0.0,
            std: 0.02,
        };
        // `zeros_like` makes an untracked tensor: keep the bias trained where it was (burn
        // refuses `set_require_grad(true)` off autodiff, where nothing is tracked anyway).
        let zero_bias = |b: Option<Param<Tensor<1>>>| {
            b.map(|p| {
                p.map(|t| {
                    let tracked = t.is_require_grad();
                    t.zeros_like().set_require_grad(tracked)
                })
            })
        };
        let norm = |on: bool, c: usize| {
            on.then(|| {
                InstanceNormConfig::new(c)
                    .with_epsilon(f64::from(NORM_EPSILON))
                    .init(device)
            })
        };
        let down = (0..arch.depth)
            .map(|i| {
                let s = arch.down(i);
                let mut conv = Conv2dConfig::new([s.c_in, s.c_out], [4, 4])
                    .with_stride([2, 2])
                    .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                    .with_initializer(weights.clone())
                    .init(device);
                conv.bias = zero_bias(conv.bias);
                DownBlock {
                    conv,
                    norm: norm(s.norm, s.c_out),
                }
            })
            .collect();
        let up = (0..arch.depth)
            .map(|i| {
                let s = arch.up(i);
                let init = if i == 0 {
                    Initializer::Zeros
                } else {
                    weights.clone()
                };
                let mut conv = ConvTranspose2dConfig::new([s.c_in, s.c_out], [4, 4])
                    .with_stride([2, 2])
                    .with_padding([1, 1])
                    .with_initializer(init)
                    .init(device);
                conv.bias = zero_bias(conv.bias);
                UpBlock {
                    conv,
                    norm: norm(s.norm, s.c_out),
                    dropout: arch
                        .has_dropout(i)
                        .then(|| DropoutConfig::new(arch.dropout).init()),
                }
            })
            .collect();
        Ok(TexNet {
            down,
            up,
            arch: arch.clone(),
            conv: ConvImpl::Auto,
        })
    }

    /// The architecture.
    pub fn arch(&self) -> &TexNetArch {
        &self.arch
    }

    /// Chooses the convolutions' implementation (the parameters stay).
    pub fn with_conv_impl(mut self, conv: ConvImpl) -> Self {
        self.conv = conv;
        self
    }

    /// The convolutions' implementation.
    pub fn conv_impl(&self) -> ConvImpl {
        self.conv
    }

    /// `T_dyn: [B, 3, S, S]` in (0, 1) for `input: [B, C_in, S, S]` (normal maps then camera
    /// maps) and `static_logit: [1 or B, 3, S, S]` (the logit of the clamped static texture,
    /// [`static_logit`] / [`static_logit_tensor`]). Dropout only when `train` (and, as burn's
    /// `Dropout` does, only on an autodiff device); with `train = false` this equals
    /// `ddc_texnet::PlainTexNet::forward` on [`Self::plain_weights`].
    pub fn forward(
        &self,
        input: Tensor<4>,
        static_logit: Tensor<4>,
        train: bool,
    ) -> Result<Tensor<4>, TexNetError> {
        let a = &self.arch;
        let (c, s) = (a.in_channels, a.size);
        let [b, ci, h, w] = input.dims();
        if b == 0 || (ci, h, w) != (c, s, s) {
            return Err(TexNetError::Shape {
                what: "input",
                expected: format!("[B ≥ 1, {c}, {s}, {s}]"),
                got: vec![b, ci, h, w],
            });
        }
        let [lb, lc, lh, lw] = static_logit.dims();
        if !(lb == 1 || lb == b) || (lc, lh, lw) != (3, s, s) {
            return Err(TexNetError::Shape {
                what: "static_logit",
                expected: format!("[1 or {b}, 3, {s}, {s}]"),
                got: vec![lb, lc, lh, lw],
            });
        }
        let mut skips: Vec<Tensor<4>> = Vec::with_capacity(a.depth);
        let mut x = input;
        for (i, block) in self.down.iter().enumerate() {
            if i > 0 {
                x = leaky_relu(x, f64::from(LEAKY_SLOPE));
            }
            x = match (&block.conv.bias, self.conv) {
                (Some(b), ConvImpl::Auto) if op_applies(&x) => {
                    tex_conv(x, block.conv.weight.val(), b.val(), false)?
                }
                _ => block.conv.forward(x),
            };
            if let Some(n) = &block.norm {
                x = n.forward(x);
            }
            skips.push(x.clone());
        }
        let mut x = skips.pop().expect("depth ≥ 1 (validated)");
        for (i, block) in self.up.iter().enumerate().rev() {
            if i < skips.len() {
                x = Tensor::cat(vec![skips[i].clone(), x], 1);
            }
            let x_in = relu(x);
            x = match (&block.conv.bias, self.conv) {
                (Some(b), ConvImpl::Auto) if op_applies(&x_in) => {
                    tex_conv(x_in, block.conv.weight.val(), b.val(), true)?
                }
                _ => block.conv.forward(x_in),
            };
            if let Some(n) = &block.norm {
                x = n.forward(x);
            }
            if let (true, Some(d)) = (train, &block.dropout) {
                x = d.forward(x);
            }
        }
        let logit = if lb == b {
            static_logit
        } else {
            static_logit.expand([b, 3, s, s])
        };
        Ok(sigmoid(logit + x))
    }

    /// Every parameter as plain `f32` in ddc-texnet's layout (a copy: both use burn's shapes).
    pub fn plain_weights(&self) -> Result<TexNetWeights, TexNetError> {
        let conv = |name: String, w: Tensor<4>, b: &Option<Param<Tensor<1>>>| {
            let bias = match b {
                Some(b) => values(format!("{name}.bias"), b.val())?,
                None => vec![0.0; w.dims()[if name.starts_with("up") { 1 } else { 0 }]],
            };
            Ok::<_, TexNetError>(ConvWeights {
                weight: values(format!("{name}.weight"), w)?,
                bias,
            })
        };
        let norm = |name: String, n: &Option<InstanceNorm>| -> Result<_, TexNetError> {
            let Some(n) = n else { return Ok(None) };
            let (Some(g), Some(b)) = (&n.gamma, &n.beta) else {
                return Err(TexNetError::Values {
                    tensor: name,
                    message: "instance norm without affine parameters".into(),
                });
            };
            Ok(Some(NormWeights {
                gamma: values(format!("{name}.gamma"), g.val())?,
                beta: values(format!("{name}.beta"), b.val())?,
            }))
        };
        let mut down = Vec::with_capacity(self.down.len());
        for (i, d) in self.down.iter().enumerate() {
            down.push(BlockWeights {
                conv: conv(format!("down.{i}.conv"), d.conv.weight.val(), &d.conv.bias)?,
                norm: norm(format!("down.{i}.norm"), &d.norm)?,
            });
        }
        let mut up = Vec::with_capacity(self.up.len());
        for (i, u) in self.up.iter().enumerate() {
            up.push(BlockWeights {
                conv: conv(format!("up.{i}.conv"), u.conv.weight.val(), &u.conv.bias)?,
                norm: norm(format!("up.{i}.norm"), &u.norm)?,
            });
        }
        let w = TexNetWeights {
            arch: self.arch.clone(),
            down,
            up,
        };
        w.validate()?;
        Ok(w)
    }

    /// A TexNet on `device` holding `weights` (the inverse of [`Self::plain_weights`]).
    pub fn from_plain(weights: &TexNetWeights, device: &Device) -> Result<TexNet, TexNetError> {
        weights.validate()?;
        let a = &weights.arch;
        let mut net = TexNet::new(a, device)?;
        // The new values keep the parameter's id and whether it is trained.
        let set4 = |p: Param<Tensor<4>>, v: &[f32], shape: [usize; 4]| {
            p.map(|old| {
                let grad = old.is_require_grad();
                Tensor::from_data(TensorData::new(v.to_vec(), shape), device).set_require_grad(grad)
            })
        };
        let set1 = |p: Param<Tensor<1>>, v: &[f32]| {
            p.map(|old| {
                let grad = old.is_require_grad();
                Tensor::from_data(TensorData::new(v.to_vec(), [v.len()]), device)
                    .set_require_grad(grad)
            })
        };
        let set_norm = |n: &mut Option<InstanceNorm>, w: &Option<NormWeights>| {
            if let (Some(n), Some(w)) = (n.as_mut(), w) {
                n.gamma = n.gamma.take().map(|g| set1(g, &w.gamma));
                n.beta = n.beta.take().map(|b| set1(b, &w.beta));
            }
        };
        for (i, (d, w)) in net.down.iter_mut().zip(&weights.down).enumerate() {
            let s = a.down(i);
            d.conv.weight = set4(
                d.conv.weight.clone(),
                &w.conv.weight,
                [s.c_out, s.c_in, 4, 4],
            );
            d.conv.bias = d.conv.bias.take().map(|b| set1(b, &w.conv.bias));
            set_norm(&mut d.norm, &w.norm);
        }
        for (i, (u, w)) in net.up.iter_mut().zip(&weights.up).enumerate() {
            let s = a.up(i);
            u.conv.weight = set4(
                u.conv.weight.clone(),
                &w.conv.weight,
                [s.c_in, s.c_out, 4, 4],
            );
            u.conv.bias = u.conv.bias.take().map(|b| set1(b, &w.conv.bias));
            set_norm(&mut u.norm, &w.norm);
        }
        Ok(net)
    }
}

/// Whether the custom convolution runs on `x`: `f32` on the Flex backend (with or without
/// autodiff; burn keeps parameters in the input's float type).
fn op_applies(x: &Tensor<4>) -> bool {
    let device = x.device().without_autodiff();
    x.dtype() == DType::F32 && matches!(device.as_dispatch(), DispatchDevice::Flex(_))
}

/// TexNet's 4×4 stride-2 convolution through the custom op ([`op`]): `transposed = false`:
/// `x: [B, C_in, 2H, 2H]`, `weight: [C_out, C_in, 4, 4]` → `[B, C_out, H, H]`; `true`:
/// `x: [B, C_in, H, H]`, `weight: [C_in, C_out, 4, 4]` → `[B, C_out, 2H, 2H]`; `bias: [C_out]`.
/// `f32` tensors on Flex (with or without autodiff) only. What [`TexNet::forward`] runs; public
/// for the tests against burn's convolutions.
pub fn tex_conv(
    x: Tensor<4>,
    weight: Tensor<4>,
    bias: Tensor<1>,
    transposed: bool,
) -> Result<Tensor<4>, TexNetError> {
    let [b, ci, h, w] = x.dims();
    let [w0, w1, kh, kw] = weight.dims();
    let (wi, wo) = if transposed { (w0, w1) } else { (w1, w0) };
    let f32s = [weight.dtype(), bias.dtype()]
        .iter()
        .all(|d| *d == DType::F32);
    let fits = b > 0 && ci == wi && h == w && h >= 1 && (transposed || (h >= 2 && h % 2 == 0));
    if !(fits && (kh, kw) == (4, 4) && bias.dims() == [wo] && f32s && op_applies(&x)) {
        return Err(TexNetError::Shape {
            what: "custom convolution (f32 on Flex, x [B, C_in, H, H], weight 4×4, bias [C_out])",
            expected: format!("x [B, {wi}, H, H], bias [{wo}]"),
            got: vec![b, ci, h, w, w0, w1, kh, kw],
        });
    }
    let out = <Dispatch as op::TexConvBackend>::tex_conv(
        x.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
        transposed,
    );
    Ok(Tensor::from_dispatch(out))
}

/// `static_logit(texture)` as a `[1, 3, S, S]` tensor for `texture: [3, S, S]` in [0, 1].
pub fn static_logit_tensor(
    texture: &[f32],
    size: usize,
    device: &Device,
) -> Result<Tensor<4>, TexNetError> {
    if texture.len() != 3 * size * size {
        return Err(TexNetError::Shape {
            what: "static texture",
            expected: format!("[3, {size}, {size}]"),
            got: vec![texture.len()],
        });
    }
    let data = TensorData::new(static_logit(texture), [1, 3, size, size]);
    Ok(Tensor::from_data(data, device))
}

/// The values of `t` as f32.
fn values<const D: usize>(tensor: String, t: Tensor<D>) -> Result<Vec<f32>, TexNetError> {
    t.into_data()
        .try_into_vec_as::<f32>()
        .map_err(|e| TexNetError::Values {
            tensor,
            message: format!("not convertible to f32: {e:?}"),
        })
}
