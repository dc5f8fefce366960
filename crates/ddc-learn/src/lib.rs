//! Everything differentiable, on burn tensors: differentiable shading and image losses, the
//! SAGC layer and networks, and (later) the training stages.

pub mod baselines;
pub mod capture;
pub mod losses;
pub mod model;
pub mod nets;
pub mod pipeline;
pub mod sagc;
pub mod shading;
pub mod stages;
pub mod train;
