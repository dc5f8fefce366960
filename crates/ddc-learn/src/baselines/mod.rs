//! Ablation baselines of the deformation networks (paper Sec. 4, "Deformation Modules"),
//! with the same interface as the SAGCN nets ([`crate::nets`]): a config struct with serde,
//! `forward` to per-node outputs `[B, K, out]`, burnpack save / load.
//!
//! - [`FcNet`]: 19 fully connected layers with ELU on the normalised joint angles
//!   `[B, (F+1)·D']` → `[B, K, 6]` (EGNet replacement) or `[B, N, 3]` (DeltaNet replacement).
//! - [`ChebNet`]: the SAGCN block structure with each SAGC replaced by a Chebyshev graph
//!   convolution whose weights are shared across nodes (Defferrard et al. 2016).

pub mod cheb;
pub mod chebnet;
pub mod fc;

use std::path::Path;

use burn::module::Module;

pub use cheb::{ChebConv, ChebGraph};
pub use chebnet::{ChebBlock, ChebNet, ChebNetConfig, GlobalBlock};
pub use fc::{FcNet, FcNetConfig};

use crate::nets::NetError;

fn checkpoint_error(path: &Path, e: impl std::fmt::Display) -> NetError {
    NetError::Checkpoint {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn save<M: Module>(module: M, path: &Path) -> Result<(), NetError> {
    module
        .save_file(path)
        .map_err(|e| checkpoint_error(path, e))
}

fn load<M: Module>(module: M, path: &Path) -> Result<M, NetError> {
    module
        .try_load_file(path)
        .map_err(|e| checkpoint_error(path, e))
}
