//! Skeleton definitions in the Skeletool model: 1-DOF joints (revolute or prismatic) driven by
//! named DOFs through a joint×DOF weight matrix.

use glam::Vec3;

/// How a 1-DOF joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation by θ radians about the joint's unit axis.
    Revolute,
    /// Translation by θ metres along the joint's unit axis.
    Prismatic,
}

/// One joint. Local transform = T(offset·scale) · R(axis, θ) (revolute) or
/// T(offset·scale) · T(axis·θ) (prismatic); global = parent · local.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name, unique in the skeleton.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Index of the parent joint; always smaller than this joint's index. `None` for a root.
    pub parent: Option<usize>,
    /// Offset from the parent in the parent's frame, metres.
    pub offset: Vec3,
    /// Unit axis in the joint's frame.
    pub axis: Vec3,
    /// Multiplies `offset`.
    pub scale: f32,
}

/// A named degree of freedom driving one or more joints: θ_j += weight · value.
#[derive(Debug, Clone, PartialEq)]
pub struct Dof {
    /// DOF name, unique in the skeleton (the motion's column names).
    pub name: String,
    /// `(lo, hi)` in DOF units, or `None` for no limits.
    pub limits: Option<(f32, f32)>,
    /// `(joint index, weight)` pairs. For prismatic joints the weight includes the unit
    /// conversion to metres (a Skeletool `Root_tx 1000` becomes weight 1.0).
    pub joints: Vec<(usize, f32)>,
}

/// A marker attached to a joint (Skeletool `markers:` section).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Marker name.
    pub name: String,
    /// Index of the joint it is attached to.
    pub joint: usize,
    /// Offset in the joint's frame, metres.
    pub offset: Vec3,
    /// Display size, as the file states it.
    pub size: f32,
    /// Display colour, RGB in [0, 1].
    pub color: Vec3,
    /// `(w, x, y, z)` for oriented markers.
    pub orientation: Option<[f32; 4]>,
}

/// A named group of joints scaled together (Skeletool `scaling joints:` section).
#[derive(Debug, Clone, PartialEq)]
pub struct ScalingJoint {
    /// Group name.
    pub name: String,
    /// Indices of the joints in the group.
    pub joints: Vec<usize>,
}

/// A skeleton: joints listed parents first, markers, scaling groups and DOFs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Skeleton {
    /// Joints, every parent before its children: `[J]`.
    pub joints: Vec<Joint>,
    /// Markers attached to joints.
    pub markers: Vec<Marker>,
    /// Groups of joints scaled together.
    pub scaling_joints: Vec<ScalingJoint>,
    /// The named DOFs that drive the joints: `[D]`.
    pub dofs: Vec<Dof>,
}

impl Skeleton {
    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index of the DOF called `name`.
    pub fn dof_index(&self, name: &str) -> Option<usize> {
        self.dofs.iter().position(|d| d.name == name)
    }

    /// Joint parameters θ `[J]` for DOF values `[D]`: θ_j = Σ_d weight_jd · dof_d.
    /// Missing trailing DOF values count as zero.
    pub fn joint_params(&self, dof_values: &[f32]) -> Vec<f32> {
        let mut theta = vec![0.0; self.joints.len()];
        for (d, dof) in self.dofs.iter().enumerate() {
            let v = dof_values.get(d).copied().unwrap_or(0.0);
            for &(j, w) in &dof.joints {
                theta[j] += w * v;
            }
        }
        theta
    }
}
