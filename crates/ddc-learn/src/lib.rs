//! Everything differentiable, on burn tensors: differentiable shading and image losses, the
//! SAGC layer and networks, and (later) the training stages.

pub mod capture;
pub mod losses;
pub mod nets;
pub mod sagc;
pub mod shading;
pub mod train;
