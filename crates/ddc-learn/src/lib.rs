//! Everything that needs autodiff, on burn tensors:
//!
//! - [`model`]: the character of Eq. 1–3 (`eq:character`, `eq:vnr`, `eq:vi`) on tensors,
//!   differentiable in the graph's rotations and translations and the vertex displacements;
//! - [`shading`]: differentiable shading (Eq. 10–12, `eq:renderingfunction`);
//! - [`losses`]: the loss terms (silhouette, ARAP, lighting, chroma, photometric, Laplacian);
//! - [`sagc`]: the SAGC layer as a burn module with its fused custom op;
//! - [`nets`]: the SAGCN networks EGNet and DeltaNet and the texture network TexNet as burn
//!   modules;
//! - [`baselines`]: the ablation baselines (fully connected, Chebyshev);
//! - [`rows`]: `select` / `select_add` along any dimension through burn-flex's fast 2-D paths.
//!
//! Training (capture loading, stages, runs) is `ddc-train`'s; evaluation is `ddc-eval`'s.

#![warn(missing_docs)]

pub mod baselines;
pub mod losses;
pub mod model;
pub mod nets;
pub mod rows;
pub mod sagc;
pub mod shading;
