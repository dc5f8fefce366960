//! The procedural skeleton (Skeletool 1-DOF-joint model), forward kinematics and linear blend
//! skinning on plain f32.
//!
//! The character faces +z, its left side is +x, y is up, it stands on y = 0. All DOFs zero is
//! the template (A-) pose, so every bind transform is a pure translation.
//!
//! FK and LBS live here rather than in `ddc-character` so the ground truth does not change when
//! that crate's implementation evolves; `tests/` checks that both agree.

use ddc_core::{Dof, Joint, JointKind, Skeleton};
use glam::{Mat4, Vec3};

/// Unit direction of the left arm in the template pose (40° below horizontal).
pub fn left_arm_dir() -> Vec3 {
    let a = 40f32.to_radians();
    Vec3::new(a.cos(), -a.sin(), 0.0)
}

/// Named anatomical landmarks of the template pose, metres; limb landmarks are those of the
/// left side (mirror x for the right).
#[derive(Debug, Clone, Copy)]
pub struct Landmarks {
    /// Pelvis (root) joint.
    pub pelvis: Vec3,
    /// Lowest spine joint.
    pub spine1: Vec3,
    /// Middle spine joint.
    pub spine2: Vec3,
    /// Upper spine joint.
    pub spine3: Vec3,
    /// Neck joint.
    pub neck: Vec3,
    /// Head joint.
    pub head: Vec3,
    /// Top of the head (end of the head bone).
    pub head_top: Vec3,
    /// Left clavicle joint.
    pub clavicle: Vec3,
    /// Left shoulder joint.
    pub shoulder: Vec3,
    /// Left elbow joint.
    pub elbow: Vec3,
    /// Left wrist joint.
    pub wrist: Vec3,
    /// Tip of the left hand.
    pub hand_tip: Vec3,
    /// Left hip joint.
    pub hip: Vec3,
    /// Left knee joint.
    pub knee: Vec3,
    /// Left ankle joint.
    pub ankle: Vec3,
    /// Left toe joint (ball of the foot).
    pub toe: Vec3,
    /// Tip of the left foot.
    pub toe_tip: Vec3,
}

/// Landmarks of the left side (mirror x for the right).
pub fn landmarks() -> Landmarks {
    let a = left_arm_dir();
    let shoulder = Vec3::new(0.18, 1.40, 0.0);
    Landmarks {
        pelvis: Vec3::new(0.0, 0.95, 0.0),
        spine1: Vec3::new(0.0, 1.05, 0.0),
        spine2: Vec3::new(0.0, 1.17, 0.0),
        spine3: Vec3::new(0.0, 1.30, 0.0),
        neck: Vec3::new(0.0, 1.47, 0.0),
        head: Vec3::new(0.0, 1.57, 0.0),
        head_top: Vec3::new(0.0, 1.76, 0.0),
        clavicle: Vec3::new(0.03, 1.42, 0.0),
        shoulder,
        elbow: shoulder + a * 0.28,
        wrist: shoulder + a * 0.53,
        hand_tip: shoulder + a * 0.70,
        hip: Vec3::new(0.09, 0.90, 0.0),
        knee: Vec3::new(0.09, 0.48, 0.0),
        ankle: Vec3::new(0.09, 0.08, -0.01),
        toe: Vec3::new(0.09, 0.03, 0.12),
        toe_tip: Vec3::new(0.09, 0.03, 0.19),
    }
}

/// One skinning bone: a name (the Skeletool joint-name prefix), the joint it follows and the
/// segment it spans in the template pose (for distance-based weights and collision capsules).
#[derive(Debug, Clone)]
pub struct Bone {
    /// Skeletool joint-name prefix (`LeftElbow` for `LeftElbow_flex`, …).
    pub name: String,
    /// The joint the bone follows (last joint of its chain).
    pub joint: usize,
    /// Segment start, template pose.
    pub start: Vec3,
    /// Segment end, template pose.
    pub end: Vec3,
}

/// The skeleton and its bones.
#[derive(Debug, Clone)]
pub struct Rig {
    /// The skeleton.
    pub skeleton: Skeleton,
    /// Skinning bones in skin order.
    pub bones: Vec<Bone>,
}

impl Rig {
    /// Bone index by name.
    pub fn bone(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|b| b.name == name)
    }
}

/// `(dof name, kind, axis, limits)` of one joint of a chain.
type AxisSpec<'a> = (&'a str, JointKind, Vec3, Option<(f32, f32)>);

struct Builder {
    joints: Vec<Joint>,
    /// World position of each joint in the template pose.
    world: Vec<Vec3>,
    dofs: Vec<Dof>,
    bones: Vec<Bone>,
}

impl Builder {
    /// Adds a chain of 1-DOF joints `"{bone}_{dof}"` at `pos`, one DOF each (limits in radians),
    /// and registers the bone (following the chain's last joint). Returns the last joint.
    fn chain(
        &mut self,
        bone: &str,
        parent: Option<usize>,
        pos: Vec3,
        end: Vec3,
        axes: &[AxisSpec],
    ) -> usize {
        let mut parent = parent;
        let mut at = parent.map_or(Vec3::ZERO, |p| self.world[p]);
        for &(dof, kind, axis, limits) in axes {
            // A leading '~' marks a joint driven by a shared DOF added by the caller.
            let (dof, own) = match dof.strip_prefix('~') {
                Some(d) => (d, false),
                None => (dof, true),
            };
            let idx = self.joints.len();
            self.joints.push(Joint {
                name: format!("{bone}_{dof}"),
                kind,
                parent,
                offset: pos - at,
                axis: axis.normalize(),
                scale: 1.0,
            });
            self.world.push(pos);
            if own {
                self.dofs.push(Dof {
                    name: format!("{bone}_{dof}"),
                    limits,
                    joints: vec![(idx, 1.0)],
                });
            }
            parent = Some(idx);
            at = pos;
        }
        let joint = self.joints.len() - 1;
        self.bones.push(Bone {
            name: bone.to_string(),
            joint,
            start: pos,
            end,
        });
        joint
    }
}

fn lim(lo: f32, hi: f32) -> Option<(f32, f32)> {
    Some((lo, hi))
}

/// Builds the 51-DOF skeleton: root translation (x, y, z, prismatic) and rotation (y, z, x);
/// three spine joints (flexion and side bend each, one twist DOF spread 0.3/0.4/0.3 over
/// them); 3-DOF neck and head; per arm clavicle (2), shoulder (3), elbow flexion and twist,
/// wrist (2); per leg hip (3), knee, ankle (2), toe. Positive values mean the same
/// anatomical motion on both sides (flexion forward, abduction outward).
pub fn build_rig() -> Rig {
    use JointKind::{Prismatic as P, Revolute as R};
    let l = landmarks();
    let mut b = Builder {
        joints: Vec::new(),
        world: Vec::new(),
        dofs: Vec::new(),
        bones: Vec::new(),
    };
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    let free = None;
    let root = b.chain(
        "Root",
        None,
        l.pelvis,
        l.spine1,
        &[
            ("tx", P, x, free),
            ("ty", P, y, free),
            ("tz", P, z, free),
            ("ry", R, y, free),
            ("rz", R, z, free),
            ("rx", R, x, free),
        ],
    );
    let spine = [
        ("rx", R, x, lim(-0.6, 1.0)),
        ("rz", R, z, lim(-0.5, 0.5)),
        ("~ry", R, y, None),
    ];
    let s1 = b.chain("Spine1", Some(root), l.spine1, l.spine2, &spine);
    let s2 = b.chain("Spine2", Some(s1), l.spine2, l.spine3, &spine);
    let s3 = b.chain("Spine3", Some(s2), l.spine3, l.neck, &spine);
    // One twist DOF spread over the three spine joints, as real Skeletool skeletons do.
    b.dofs.push(Dof {
        name: "Spine_ry".into(),
        limits: lim(-1.2, 1.2),
        joints: vec![(s1, 0.3), (s2, 0.4), (s3, 0.3)],
    });
    let rot3 = |lo: f32, hi: f32| {
        [
            ("rx", R, x, lim(lo, hi)),
            ("ry", R, y, lim(lo, hi)),
            ("rz", R, z, lim(lo, hi)),
        ]
    };
    let neck = b.chain("Neck", Some(s3), l.neck, l.head, &rot3(-0.8, 0.8));
    b.chain("Head", Some(neck), l.head, l.head_top, &rot3(-0.8, 0.8));
    for side in ["Left", "Right"] {
        let m = if side == "Left" { 1.0 } else { -1.0 };
        let mx = |p: Vec3| Vec3::new(p.x * m, p.y, p.z);
        let arm = mx(left_arm_dir());
        // Flexion swings the limb forward (+z), abduction lifts it away from the body.
        let arm_flex = arm.cross(z).normalize();
        let abd = z * m;
        let clav = b.chain(
            &format!("{side}Clavicle"),
            Some(s3),
            mx(l.clavicle),
            mx(l.shoulder),
            &[
                ("abd", R, abd, lim(-0.3, 0.5)),
                ("flex", R, -y * m, lim(-0.4, 0.4)),
            ],
        );
        let sh = b.chain(
            &format!("{side}Shoulder"),
            Some(clav),
            mx(l.shoulder),
            mx(l.elbow),
            &[
                ("abd", R, abd, lim(-0.8, 2.4)),
                ("flex", R, arm_flex, lim(-1.2, 2.6)),
                ("twist", R, arm, lim(-1.5, 1.5)),
            ],
        );
        let el = b.chain(
            &format!("{side}Elbow"),
            Some(sh),
            mx(l.elbow),
            mx(l.wrist),
            &[
                ("flex", R, arm_flex, lim(0.0, 2.5)),
                ("twist", R, arm, lim(-1.5, 1.5)),
            ],
        );
        b.chain(
            &format!("{side}Wrist"),
            Some(el),
            mx(l.wrist),
            mx(l.hand_tip),
            &[
                ("flex", R, arm_flex, lim(-1.0, 1.0)),
                ("abd", R, abd, lim(-0.5, 0.5)),
            ],
        );
        let hip = b.chain(
            &format!("{side}Hip"),
            Some(root),
            mx(l.hip),
            mx(l.knee),
            &[
                ("flex", R, -x, lim(-0.6, 2.2)),
                ("abd", R, abd, lim(-0.4, 1.0)),
                ("twist", R, y * m, lim(-0.8, 0.8)),
            ],
        );
        let knee = b.chain(
            &format!("{side}Knee"),
            Some(hip),
            mx(l.knee),
            mx(l.ankle),
            &[("flex", R, x, lim(0.0, 2.5))],
        );
        let ankle = b.chain(
            &format!("{side}Ankle"),
            Some(knee),
            mx(l.ankle),
            mx(l.toe),
            &[
                ("flex", R, x, lim(-0.8, 0.8)),
                ("abd", R, abd, lim(-0.4, 0.4)),
            ],
        );
        b.chain(
            &format!("{side}Toe"),
            Some(ankle),
            mx(l.toe),
            mx(l.toe_tip),
            &[("flex", R, x, lim(-0.6, 0.6))],
        );
    }
    Rig {
        skeleton: Skeleton {
            joints: b.joints,
            markers: Vec::new(),
            scaling_joints: Vec::new(),
            dofs: b.dofs,
        },
        bones: b.bones,
    }
}

/// Global joint transforms `[J]` for DOF values `[D]` (Skeletool convention: local =
/// T(offset·scale)·R(axis, θ) or T(offset·scale)·T(axis·θ); global = parent · local).
pub fn global_transforms(skel: &Skeleton, dofs: &[f32]) -> Vec<Mat4> {
    let theta = skel.joint_params(dofs);
    let mut g: Vec<Mat4> = Vec::with_capacity(skel.joints.len());
    for (j, joint) in skel.joints.iter().enumerate() {
        let t = Mat4::from_translation(joint.offset * joint.scale);
        let m = match joint.kind {
            JointKind::Revolute => Mat4::from_axis_angle(joint.axis, theta[j]),
            JointKind::Prismatic => Mat4::from_translation(joint.axis * theta[j]),
        };
        let local = t * m;
        let global = match joint.parent {
            Some(p) if p < j => g[p] * local,
            _ => local,
        };
        g.push(global);
    }
    g
}

/// Per-bone skinning transforms `G_b(θ) · G_b(rest)⁻¹`: `[B]`.
pub fn skinning_transforms(
    skel: &Skeleton,
    bone_joints: &[usize],
    rest: &[Mat4],
    dofs: &[f32],
) -> Vec<Mat4> {
    let g = global_transforms(skel, dofs);
    bone_joints
        .iter()
        .map(|&j| match (g.get(j), rest.get(j)) {
            (Some(gj), Some(rj)) => *gj * rj.inverse(),
            _ => Mat4::IDENTITY,
        })
        .collect()
}

/// Linear blend skinning of `rest: [N]` with `influences: [N][≤6]` and bone transforms `[B]`.
pub fn lbs(rest: &[Vec3], influences: &[Vec<(u16, f32)>], bones: &[Mat4]) -> Vec<Vec3> {
    rest.iter()
        .zip(influences)
        .map(|(&p, inf)| {
            let mut acc = Vec3::ZERO;
            let mut wsum = 0.0;
            for &(b, w) in inf {
                if let Some(m) = bones.get(b as usize) {
                    acc += w * m.transform_point3(p);
                    wsum += w;
                }
            }
            if wsum > 0.0 {
                acc / wsum
            } else {
                p
            }
        })
        .collect()
}
