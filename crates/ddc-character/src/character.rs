//! The [`Character`]: template, skeleton, skin, bind transforms, embedded graph, rigidity and
//! static texture, with the posing functions of Eq. 1–3 (`eq:character`, `eq:vnr`,
//! `eq:vi`).

use crate::deform::{embedded_deformation_into, Deformation};
use crate::error::{check_len, Result};
use crate::graph::{EmbeddedGraph, GraphParams};
use crate::kinematics::{
    bind_transforms, global_transforms_into, resolve_bone_joints, skinning_transforms_into,
    validate_skeleton,
};
use crate::rigidity::vertex_rigidity;
use crate::skinning::{
    skin_points_and_transforms_into, skin_points_into, SkinWeights, Skinning, SkinningPose,
};
use ddc_core::{Mesh, Skeleton, Skin};
use glam::{Affine3A, Mat3, Vec3};

/// What [`Character::new`] assembles a character from.
#[derive(Debug, Clone, Default)]
pub struct CharacterParts {
    /// Template mesh (metres, with uvs when the source has them): `[N]` vertices.
    pub mesh: Mesh,
    /// Skeleton (metres, radians).
    pub skeleton: Skeleton,
    /// Skin over the template's vertices; bone→joint resolved here when `bone_joints` is empty.
    pub skin: Skin,
    /// Rest-pose DOF values `[≤ D]` (the `.character`'s `pose`, glTF rest); empty = all zero.
    pub rest_pose: Vec<f32>,
    /// The embedded graph; `None` samples one with `graph_params`.
    pub graph: Option<EmbeddedGraph>,
    /// Graph sampling parameters, used when `graph` is `None`.
    pub graph_params: GraphParams,
    /// Human-parsing label per template vertex `[N]` (see [`crate::rigidity`]).
    pub segmentation: Option<Vec<u8>>,
    /// Static texture T_st.
    pub texture: Option<image::RgbImage>,
}

/// A rigged, deformable character (paper Sec. 3.1).
#[derive(Debug, Clone)]
pub struct Character {
    /// Template in the canonical pose: v̂ `[N]`.
    pub mesh: Mesh,
    /// Skeleton (metres, radians), validated.
    pub skeleton: Skeleton,
    /// The skin as given (see `skin_weights` for the normalised CSR form).
    pub skin: Skin,
    /// The joint each skin bone follows: `[B]`.
    pub bone_joints: Vec<usize>,
    /// Bind transforms B_b `[B]` (inverse of the bone joint's rest global, or the skin's
    /// inverse bind matrices).
    pub binds: Vec<Affine3A>,
    /// Normalised per-vertex skin weights `[N]`.
    pub skin_weights: SkinWeights,
    /// Rest-pose DOF values `[D]`.
    pub rest_pose: Vec<f32>,
    /// The embedded graph 𝒢.
    pub graph: EmbeddedGraph,
    /// Skin weights of each node's snapped vertex: `[K]`.
    pub node_skin: SkinWeights,
    /// Segmentation labels `[N]`, when known.
    pub segmentation: Option<Vec<u8>>,
    /// Per-vertex rigidity s_i `[N]`.
    pub rigidity: Vec<f32>,
    /// Static texture T_st.
    pub texture: Option<image::RgbImage>,
}

impl Character {
    /// Validates and assembles the parts: skeleton, skin (one influence list per vertex), rest
    /// pose length, bind transforms, graph (sampled if absent) and rigidity.
    pub fn new(parts: CharacterParts) -> Result<Character> {
        let CharacterParts {
            mesh,
            skeleton,
            skin,
            rest_pose,
            graph,
            graph_params,
            segmentation,
            texture,
        } = parts;
        validate_skeleton(&skeleton)?;
        check_len(
            "skin influences (one per vertex)",
            mesh.vertex_count(),
            skin.influences.len(),
        )?;
        let mut rest = rest_pose;
        if rest.len() > skeleton.dofs.len() {
            check_len("rest pose dofs", skeleton.dofs.len(), rest.len())?;
        }
        rest.resize(skeleton.dofs.len(), 0.0);
        let bone_joints = resolve_bone_joints(&skeleton, &skin)?;
        let binds = bind_transforms(&skeleton, &skin, &bone_joints, &rest)?;
        let skin_weights = SkinWeights::from_skin(&skin)?;
        let graph = match graph {
            Some(g) => {
                g.validate()?;
                check_len("graph vertex weights", mesh.vertex_count(), g.weights.len())?;
                g
            }
            None => EmbeddedGraph::sample(&mesh, &graph_params)?,
        };
        let node_skin = skin_weights.gather(&graph.node_vertex)?;
        let rigidity = vertex_rigidity(segmentation.as_deref(), mesh.vertex_count())?;
        Ok(Character {
            mesh,
            skeleton,
            skin,
            bone_joints,
            binds,
            skin_weights,
            rest_pose: rest,
            graph,
            node_skin,
            segmentation,
            rigidity,
            texture,
        })
    }

    /// Number of template vertices N.
    pub fn vertex_count(&self) -> usize {
        self.mesh.vertex_count()
    }

    /// Number of DOFs D.
    pub fn dof_count(&self) -> usize {
        self.skeleton.dofs.len()
    }

    /// Per-node rigidity `[K]` (mean s_i of the attached vertices; [`crate::rigidity`]).
    pub fn node_rigidity(&self) -> Result<Vec<f32>> {
        crate::rigidity::node_rigidity(&self.graph, &self.rigidity)
    }

    /// ARAP weights u_kl per graph edge `[E]` ([`crate::rigidity::edge_rigidity`]).
    pub fn edge_rigidity(&self) -> Result<Vec<f32>> {
        crate::rigidity::edge_rigidity(&self.graph, &self.rigidity)
    }

    /// Per-bone skinning transforms S_b(θ) `[B]` for DOF values `dofs: [≤ D]`.
    pub fn skinning_pose(&self, dofs: &[f32]) -> Result<SkinningPose> {
        let mut buffers = PoseBuffers::new(self);
        self.update_skinning_pose(dofs, &mut buffers)?;
        Ok(buffers.skinning)
    }

    fn update_skinning_pose(&self, dofs: &[f32], b: &mut PoseBuffers) -> Result<()> {
        global_transforms_into(&self.skeleton, dofs, &mut b.theta, &mut b.globals)?;
        skinning_transforms_into(&b.globals, &self.bone_joints, &self.binds, &mut b.bones)?;
        b.skinning.set(&b.bones)
    }

    /// The template posed by skinning alone: `[N]` (Eq. 3, `eq:vi`, with A = T = D = 0, z = 0).
    pub fn pose(&self, dofs: &[f32], method: Skinning) -> Result<Vec<Vec3>> {
        let mut buffers = PoseBuffers::new(self);
        let mut out = vec![Vec3::ZERO; self.vertex_count()];
        self.pose_into(dofs, Vec3::ZERO, None, method, &mut buffers, &mut out)?;
        Ok(out)
    }

    /// Eq. 1 (`eq:character`): the deformed and posed vertices v `[N]` (Eq. 2, `eq:vnr`, then
    /// Eq. 3, `eq:vi`, with translation z).
    pub fn pose_deformed(
        &self,
        dofs: &[f32],
        z: Vec3,
        deformation: &Deformation<'_>,
        method: Skinning,
    ) -> Result<Vec<Vec3>> {
        let mut buffers = PoseBuffers::new(self);
        let mut out = vec![Vec3::ZERO; self.vertex_count()];
        self.pose_into(dofs, z, Some(deformation), method, &mut buffers, &mut out)?;
        Ok(out)
    }

    /// Eq. 1 (`eq:character`) into `out: [N]` with caller-owned scratch (no allocation; the
    /// real-time path).
    /// `deformation: None` skins the template itself.
    pub fn pose_into(
        &self,
        dofs: &[f32],
        z: Vec3,
        deformation: Option<&Deformation<'_>>,
        method: Skinning,
        buffers: &mut PoseBuffers,
        out: &mut [Vec3],
    ) -> Result<()> {
        buffers.check(self)?;
        self.update_skinning_pose(dofs, buffers)?;
        let canonical: &[Vec3] = match deformation {
            Some(d) => {
                embedded_deformation_into(
                    &self.mesh.positions,
                    &self.graph,
                    d,
                    &mut buffers.node_rotations,
                    &mut buffers.canonical,
                )?;
                &buffers.canonical
            }
            None => &self.mesh.positions,
        };
        skin_points_into(
            &self.skin_weights,
            &buffers.skinning,
            method,
            canonical,
            out,
        )?;
        if z != Vec3::ZERO {
            out.iter_mut().for_each(|v| *v += z);
        }
        Ok(())
    }

    /// The graph nodes posed by skinning: positions `[K]` and the blended (R_sk, t_sk) per
    /// node `[K]` (the rotations and translations the EGNet input M_eg is built from). Each
    /// node uses the skin weights of its snapped template vertex.
    pub fn pose_nodes(&self, dofs: &[f32], method: Skinning) -> Result<(Vec<Vec3>, Vec<Affine3A>)> {
        let mut buffers = PoseBuffers::new(self);
        let k = self.graph.node_count();
        let mut pos = vec![Vec3::ZERO; k];
        let mut xf = vec![Affine3A::IDENTITY; k];
        self.pose_nodes_into(dofs, method, &mut buffers, &mut pos, &mut xf)?;
        Ok((pos, xf))
    }

    /// [`Character::pose_nodes`] into caller buffers `[K]` (no allocation).
    pub fn pose_nodes_into(
        &self,
        dofs: &[f32],
        method: Skinning,
        buffers: &mut PoseBuffers,
        positions: &mut [Vec3],
        transforms: &mut [Affine3A],
    ) -> Result<()> {
        buffers.check(self)?;
        self.update_skinning_pose(dofs, buffers)?;
        skin_points_and_transforms_into(
            &self.node_skin,
            &buffers.skinning,
            method,
            &self.graph.positions,
            positions,
            transforms,
        )
    }
}

/// Scratch for [`Character::pose_into`], sized for one character; reuse it across frames.
#[derive(Debug, Clone)]
pub struct PoseBuffers {
    /// Joint parameters θ `[J]`.
    pub theta: Vec<f32>,
    /// Global joint transforms `[J]`.
    pub globals: Vec<Affine3A>,
    /// Per-bone skinning transforms `[B]`.
    pub bones: Vec<Affine3A>,
    /// The same as matrices and dual quaternions `[B]`.
    pub skinning: SkinningPose,
    /// R(a_k) `[K]`.
    pub node_rotations: Vec<Mat3>,
    /// Deformed canonical vertices y `[N]` (Eq. 2, `eq:vnr`).
    pub canonical: Vec<Vec3>,
}

impl PoseBuffers {
    /// Buffers sized for `character`.
    pub fn new(character: &Character) -> PoseBuffers {
        let j = character.skeleton.joints.len();
        let b = character.bone_joints.len();
        PoseBuffers {
            theta: vec![0.0; j],
            globals: vec![Affine3A::IDENTITY; j],
            bones: vec![Affine3A::IDENTITY; b],
            skinning: SkinningPose::identity(b),
            node_rotations: vec![Mat3::IDENTITY; character.graph.node_count()],
            canonical: vec![Vec3::ZERO; character.vertex_count()],
        }
    }

    fn check(&self, c: &Character) -> Result<()> {
        check_len(
            "pose buffers: joints",
            c.skeleton.joints.len(),
            self.theta.len(),
        )?;
        check_len(
            "pose buffers: globals",
            c.skeleton.joints.len(),
            self.globals.len(),
        )?;
        check_len("pose buffers: bones", c.bone_joints.len(), self.bones.len())?;
        check_len(
            "pose buffers: nodes",
            c.graph.node_count(),
            self.node_rotations.len(),
        )?;
        check_len(
            "pose buffers: vertices",
            c.vertex_count(),
            self.canonical.len(),
        )
    }
}

/// The all-in-one deformation function C (Eq. 1, `eq:character`): `character` posed by
/// `dofs: [≤ D]` with global translation `z`, deformed by `deformation` (A `[K]`, T `[K]`,
/// D `[N]`) when given, skinned with `method`. Returns v `[N]`. For repeated frames use
/// [`Character::pose_into`].
pub fn pose_character(
    character: &Character,
    dofs: &[f32],
    z: Vec3,
    deformation: Option<&Deformation<'_>>,
    method: Skinning,
) -> Result<Vec<Vec3>> {
    let mut buffers = PoseBuffers::new(character);
    let mut out = vec![Vec3::ZERO; character.vertex_count()];
    character.pose_into(dofs, z, deformation, method, &mut buffers, &mut out)?;
    Ok(out)
}
