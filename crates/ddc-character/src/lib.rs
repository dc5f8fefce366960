//! The character model on plain f32 (paper Sec. 3.1, Eq. 1–3): skeleton forward kinematics,
//! linear and dual-quaternion skinning, the embedded graph, and the deformation function C.
//! This crate is the single source of truth that the differentiable code in `ddc-learn` is
//! tested against.
//!
//! Shapes in the docs: `N` template vertices, `K` graph nodes, `J` joints, `D` DOFs, `B` skin
//! bones. Units are SI (metres, radians).

pub mod dualquat;
pub mod error;
pub mod kinematics;
pub mod skinning;

pub use dualquat::DualQuat;
pub use error::{CharacterError, Result};
pub use skinning::{SkinWeights, Skinning, SkinningPose};
