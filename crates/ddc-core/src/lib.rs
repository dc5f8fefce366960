//! Shared types of ddc, in SI units (metres, radians), right-handed, y up.
//!
//! Every other crate speaks these types: `ddc-formats` produces them from files (converting
//! millimetres and degrees at the boundary), `ddc-character` poses them, `ddc-render` draws
//! them. The types hold data only; the maths lives in the crates that own it, except four
//! small utilities every crate shares: the atomic file writer ([`atomic`]), the bounded file
//! reader ([`input`]), the deterministic random generator ([`rng`]) and the sorted-metadata
//! splice of the weight files ([`safetensors_header`]).
#![warn(missing_docs)]

pub mod atomic;
pub mod camera;
pub mod error;
pub mod hash;
pub mod input;
pub mod mesh;
pub mod motion;
pub mod pool;
pub mod rng;
pub mod safetensors_header;
pub mod skeleton;
pub mod skin;

pub use camera::Camera;
pub use error::{ErrorKind, InputError, Location};
pub use glam;
pub use mesh::{Aabb, Mesh};
pub use motion::Motion;
pub use rng::SplitMix64;
pub use skeleton::{Dof, Joint, JointKind, Marker, ScalingJoint, Skeleton};
pub use skin::Skin;
