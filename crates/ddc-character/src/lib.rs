//! The character model on plain f32 (paper Sec. 3.1, Eq. 1–3:
//! `eq:character`, `eq:vnr`, `eq:vi`): skeleton forward kinematics,
//! linear and dual-quaternion skinning, the embedded graph, and the deformation function C.
//! This crate is the single source of truth that the differentiable code in `ddc-learn` is
//! tested against.
//!
//! Shapes in the docs: `N` template vertices, `K` graph nodes, `E` graph edges, `J` joints,
//! `D` DOFs, `B` skin bones. Units are SI (metres, radians).
//!
//! | module | contents |
//! | --- | --- |
//! | [`kinematics`] | DOFs → joint parameters → global joint transforms, bind transforms |
//! | [`dualquat`], [`skinning`] | dual quaternions, LBS and DQS (Eq. 3, `eq:vi`) |
//! | [`geodesic`], [`graph`] | mesh edge graph, Dijkstra, the embedded graph and w_ik |
//! | [`rings`] | R-ring neighbourhoods and SAGC weights a_kl (Eq. 5–6, unlabelled) |
//! | [`rigidity`] | s_i from segmentation labels, u_kl for ARAP (Eq. 9, `eq:lossARAP`) |
//! | [`build`] | `ddc character build`: the trainable files (segmentation, graph, atlas, texture) from a rig |
//! | [`atlas`] | a generated uv atlas for a template without uvs |
//! | [`dress`] | a skirt or dress fitted to any humanoid rig, for the studio to simulate |
//! | [`segment`] | a segmentation from skin-bone names (rig tables, name words, geometry) |
//! | [`deform`] | Euler angles, embedded deformation (Eq. 2, `eq:vnr`) |
//! | [`character`] | the [`Character`] bundle and its posing functions (Eq. 1, `eq:character`) |
//! | [`load`] | [`Character::load`] for `.character` and `.glb`/`.gltf` files |
//! | [`retarget`] | BVH / glTF clips of other rigs onto a character's DOFs (joint-name maps) |

#![warn(missing_docs)]

pub mod atlas;
pub mod build;
pub mod character;
pub mod deform;
pub mod dress;
pub mod dualquat;
pub mod error;
pub mod geodesic;
pub mod graph;
pub mod kinematics;
pub mod load;
pub mod retarget;
pub mod rigidity;
pub mod rings;
pub mod segment;
pub mod skinning;

pub use character::{pose_character, Character, CharacterParts, PoseBuffers};
pub use deform::{embedded_deformation, euler_to_matrix, Deformation};
pub use dualquat::DualQuat;
pub use error::{CharacterError, Result};
pub use geodesic::Adjacency;
pub use graph::{EmbeddedGraph, GraphParams, VertexWeights};
pub use load::LoadOptions;
pub use rings::Rings;
pub use skinning::{SkinWeights, Skinning, SkinningPose};
