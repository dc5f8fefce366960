//! Structure Aware Graph Convolution (SAGC), Sec. 3.3.2, Eq. 5–6 of the paper
//! (both unlabelled):
//!
//! f'_k = b_k + Σ_{l ∈ N_R(k)} a_kl K_l f_l,   a_kl = r_kl / Σ_{l ∈ N_R(k)} r_kl,
//!
//! with a kernel K_l ∈ ℝ^{H'×H} per *source* node l, a bias b_k per node, and r_kl the inverse
//! ring value. The dense block (Sec. 3.3.3) sets every a_kl = 1 over all nodes; it is computed
//! in O(N) because Σ_l K_l f_l is the same for every k.
//!
//! The graph, the kernels and the inference network are framework-free in `ddc_sagc` (re-exported
//! here). This module holds the burn side, sharing its layout (`x: [B, N, H]`, kernels
//! `[N, H, H']` holding K_lᵀ, bias `[N, H']`): the layer [`Sagc`], the training kernels of
//! [`ddc_sagc::kernel`] as a burn custom autodiff op on the Flex CPU backend ([`op`]), and a
//! tensor-composed version ([`composed`]) for every other backend and as the test reference.

pub mod composed;
pub mod op;

use std::sync::Arc;

use burn::backend::{Dispatch, DispatchDevice};
use burn::module::{Module, Param};
use burn::tensor::{DType, Device, Distribution, Tensor};
use serde::{Deserialize, Serialize};

pub use ddc_sagc::mesh::{self, ring_graph};
pub use ddc_sagc::{kernel, SagcDims, SagcError, SagcGrads, SagcGradsMut, SagcGraph, SagcTopology};
use op::SagcBackend;

/// Which implementation a [`Sagc`] layer runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SagcImpl {
    /// The fused custom op on Flex with `f32` tensors, the composed version elsewhere.
    #[default]
    Auto,
    /// Always the tensor-composed version.
    Composed,
}

/// Configuration of one SAGC layer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SagcConfig {
    /// Input features per node H.
    pub fin: usize,
    /// Output features per node H'.
    pub fout: usize,
    /// Gain of the Glorot-uniform initialisation.
    pub gain: f32,
}

impl SagcConfig {
    /// `fin → fout` features with gain 1.
    pub fn new(fin: usize, fout: usize) -> Self {
        Self {
            fin,
            fout,
            gain: 1.0,
        }
    }
}

/// One SAGC layer (Eq. 5, unlabelled). Parameters: `kernels: [N, H, H']` (row l is K_lᵀ)
/// and `bias: [N, H']`.
///
/// Initialisation: each K_l is Glorot-uniform with fan-in H and fan-out H' (bound
/// gain·√(6/(H+H'))), independently per node; for the dense block the bound is further divided
/// by √N, because its output sums N independent terms and would otherwise grow in variance
/// with the mesh size. Biases start at zero.
#[derive(Module, Debug)]
pub struct Sagc {
    /// Per-node kernels K_lᵀ, `[N, H, H']`.
    pub kernels: Param<Tensor<3>>,
    /// Per-node biases b_k, `[N, H']`.
    pub bias: Param<Tensor<2>>,
    #[module(skip)]
    topology: Arc<SagcTopology>,
    #[module(skip)]
    implementation: SagcImpl,
}

impl Sagc {
    /// A freshly initialised layer over `topology` (sparse rings or the dense block).
    pub fn new(config: &SagcConfig, topology: Arc<SagcTopology>, device: &Device) -> Self {
        let n = topology.num_nodes();
        let (fi, fo) = (config.fin, config.fout);
        let mut bound = config.gain as f64 * (6.0 / (fi + fo).max(1) as f64).sqrt();
        if topology.is_dense() {
            bound /= (n.max(1) as f64).sqrt();
        }
        let kernels = Tensor::random([n, fi, fo], Distribution::Uniform(-bound, bound), device);
        Self {
            kernels: Param::from_tensor(kernels),
            bias: Param::from_tensor(Tensor::zeros([n, fo], device)),
            topology,
            implementation: SagcImpl::Auto,
        }
    }

    /// Chooses the implementation (the default is [`SagcImpl::Auto`]).
    pub fn with_impl(mut self, implementation: SagcImpl) -> Self {
        self.implementation = implementation;
        self
    }

    /// The neighbourhood operator.
    pub fn topology(&self) -> &Arc<SagcTopology> {
        &self.topology
    }

    /// `[H, H']` of this layer.
    pub fn features(&self) -> (usize, usize) {
        let [_, fi, fo] = self.kernels.dims();
        (fi, fo)
    }

    /// Whether [`Self::forward`] on `x` runs the fused custom op (rather than the composed one).
    pub fn runs_fused(&self, x: &Tensor<3>) -> bool {
        self.implementation == SagcImpl::Auto
            && kernel_applies(x, &self.kernels.val(), &self.bias.val())
    }

    /// Applies Eq. 5 (unlabelled): `x: [B, N, H]` → `[B, N, H']`.
    pub fn forward(&self, x: Tensor<3>) -> Result<Tensor<3>, SagcError> {
        let [_, n, fi] = x.dims();
        let [kn, kfi, _] = self.kernels.dims();
        if n != kn || fi != kfi {
            return Err(SagcError::Shape {
                what: "SAGC input",
                expected: format!("[B, {kn}, {kfi}]"),
                got: format!("{:?}", x.dims()),
            });
        }
        let w = self.kernels.val();
        let b = self.bias.val();
        if self.implementation == SagcImpl::Auto && kernel_applies(&x, &w, &b) {
            let out = <Dispatch as SagcBackend>::sagc(
                x.into_dispatch(),
                w.into_dispatch(),
                b.into_dispatch(),
                self.topology.clone(),
            );
            return Ok(Tensor::from_dispatch(out));
        }
        Ok(composed::sagc_composed(&self.topology, x, w, b))
    }
}

/// The fused op exists for `f32` tensors on the Flex backend (with or without autodiff).
fn kernel_applies(x: &Tensor<3>, w: &Tensor<3>, b: &Tensor<2>) -> bool {
    let f32s = [x.dtype(), w.dtype(), b.dtype()]
        .iter()
        .all(|d| *d == DType::F32);
    let device = x.device().without_autodiff();
    f32s && matches!(device.as_dispatch(), DispatchDevice::Flex(_))
}
