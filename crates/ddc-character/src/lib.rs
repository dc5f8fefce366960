//! The character model on plain f32 (paper Sec. 3.1, Eq. 1–3): skeleton forward kinematics,
//! linear and dual-quaternion skinning, the embedded graph, and the deformation function C.
//! This crate is the single source of truth that the differentiable code in `ddc-learn` is
//! tested against.
