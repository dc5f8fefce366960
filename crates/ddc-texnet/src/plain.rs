//! [`PlainTexNet`]: TexNet evaluated for inference on plain slices (no dropout, the norms as
//! in training: instance norms have no running statistics, so inference is training's eval
//! mode exactly).
//!
//! Every activation buffer and the convolutions' padded planes are allocated once by
//! [`PlainTexNet::new`]; [`PlainTexNet::forward`] allocates nothing. The convolutions run in
//! parallel on the current rayon pool (2 threads for the runtime's budget), the norms over
//! channels.

use crate::arch::TexNetArch;
use crate::isa::Isa;
use crate::kernels::{head, instance_norm, Act, ConvKind, ConvLayer};
use crate::weights::{NormWeights, TexNetWeights};
use crate::{check_len, TexNetError, LEAKY_SLOPE, NORM_EPSILON};

/// One block ready to run: its convolution and its norm.
#[derive(Clone, Debug)]
struct Block {
    conv: ConvLayer,
    norm: Option<NormWeights>,
}

impl Block {
    fn run(
        &mut self,
        isa: Isa,
        sources: &[&[f32]],
        act: Act,
        out: &mut [f32],
    ) -> Result<(), TexNetError> {
        self.conv.run(isa, sources, act, out)?;
        if let Some(n) = &self.norm {
            instance_norm(out, &n.gamma, &n.beta, NORM_EPSILON)?;
        }
        Ok(())
    }
}

/// TexNet for inference (see the module docs).
#[derive(Clone, Debug)]
pub struct PlainTexNet {
    arch: TexNetArch,
    isa: Isa,
    down: Vec<Block>,
    up: Vec<Block>,
    /// Outputs d_i of the down blocks, `[c_i, S/2^(i+1), S/2^(i+1)]`.
    d: Vec<Vec<f32>>,
    /// Outputs u_i of the up blocks, `[c_{i−1}, S/2^i, S/2^i]`; u_0 is the head h `[3, S, S]`.
    u: Vec<Vec<f32>>,
}

impl PlainTexNet {
    /// The network of `weights`, on the best instruction set of this CPU.
    pub fn new(weights: TexNetWeights) -> Result<PlainTexNet, TexNetError> {
        Self::with_isa(weights, Isa::detect())
    }

    /// The network of `weights` on `isa` (tests compare the levels).
    pub fn with_isa(weights: TexNetWeights, isa: Isa) -> Result<PlainTexNet, TexNetError> {
        weights.validate()?;
        let arch = weights.arch.clone();
        let block = |kind, shape, b: crate::weights::BlockWeights| -> Result<Block, TexNetError> {
            Ok(Block {
                conv: ConvLayer::new(kind, shape, &b.conv.weight, &b.conv.bias)?,
                norm: b.norm,
            })
        };
        let mut down = Vec::with_capacity(arch.depth);
        let mut up = Vec::with_capacity(arch.depth);
        for (i, (d, u)) in weights.down.into_iter().zip(weights.up).enumerate() {
            down.push(block(ConvKind::Down, arch.down(i), d)?);
            up.push(block(ConvKind::Up, arch.up(i), u)?);
        }
        let d = (0..arch.depth)
            .map(|i| vec![0.0; arch.down(i).output_len()])
            .collect();
        let u = (0..arch.depth)
            .map(|i| vec![0.0; arch.up(i).output_len()])
            .collect();
        Ok(PlainTexNet {
            arch,
            isa,
            down,
            up,
            d,
            u,
        })
    }

    /// The architecture.
    pub fn arch(&self) -> &TexNetArch {
        &self.arch
    }

    /// The instruction set the convolutions run on.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Multiply-adds of one forward pass ([`TexNetArch::multiply_adds`]).
    pub fn multiply_adds(&self) -> u64 {
        self.arch.multiply_adds()
    }

    /// `out: [3, S, S] = T_dyn` in (0, 1) for `input: [C_in, S, S]` (channel-major: the
    /// normal maps of the window's frames oldest first, then the camera map) and `static_texture: [3, S, S]`
    /// in [0, 1]. Allocates nothing.
    pub fn forward(
        &mut self,
        input: &[f32],
        static_texture: &[f32],
        out: &mut [f32],
    ) -> Result<(), TexNetError> {
        check_len("input", input.len(), self.arch.input_len())?;
        check_len(
            "static texture",
            static_texture.len(),
            self.arch.texture_len(),
        )?;
        check_len("output", out.len(), self.arch.texture_len())?;
        let (isa, depth) = (self.isa, self.arch.depth);
        let lrelu = Act::LeakyRelu(LEAKY_SLOPE);
        self.down[0].run(isa, &[input], Act::Identity, &mut self.d[0])?;
        for i in 1..depth {
            let (done, rest) = self.d.split_at_mut(i);
            self.down[i].run(isa, &[&done[i - 1]], lrelu, &mut rest[0])?;
        }
        let inner = depth - 1;
        self.up[inner].run(isa, &[&self.d[inner]], Act::Relu, &mut self.u[inner])?;
        for i in (0..inner).rev() {
            let (lower, higher) = self.u.split_at_mut(i + 1);
            let sources: [&[f32]; 2] = [&self.d[i], &higher[0]];
            self.up[i].run(isa, &sources, Act::Relu, &mut lower[i])?;
        }
        head(static_texture, &self.u[0], out)
    }

    /// The head h `[3, S, S]` of the last [`Self::forward`] (the residual on the static
    /// texture's logit).
    pub fn last_head(&self) -> &[f32] {
        &self.u[0]
    }
}
