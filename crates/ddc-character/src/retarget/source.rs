//! A source clip as world rotations and positions of named joints, whatever file it came from.

use super::RetargetError;
use crate::kinematics::global_transforms;
use ddc_formats::bvh::BvhClip;
use ddc_formats::gltf_import::{node_globals, GltfCharacter};
use glam::{Affine3A, Quat, Vec3};

/// A joint's world rotation and position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPose {
    /// World rotation (unit).
    pub rotation: Quat,
    /// World position, the clip's units.
    pub position: Vec3,
}

impl JointPose {
    fn from_affine(a: &Affine3A) -> JointPose {
        let (_, rotation, position) = a.to_scale_rotation_translation();
        JointPose {
            rotation: rotation.normalize(),
            position,
        }
    }
}

/// A clip on its own skeleton: `S` named joints, `F` frames. Units are the file's (the
/// retargeting is scale-free: root motion is scaled by the leg-length ratio).
#[derive(Debug, Clone)]
pub struct SourceClip {
    /// The file it came from (named in errors and reports).
    pub file: String,
    /// Joint names as the file spells them: `[S]`.
    pub names: Vec<String>,
    /// Parent joint of each joint: `[S]`.
    pub parents: Vec<Option<usize>>,
    /// The rest pose: `[S]`.
    pub rest: Vec<JointPose>,
    /// The poses: `[F][S]`.
    pub frames: Vec<Vec<JointPose>>,
    /// Frames per second.
    pub fps: f32,
}

impl SourceClip {
    /// A BVH clip (any channel order; rest = all channels zero).
    pub fn from_bvh(file: &str, clip: &BvhClip) -> Result<SourceClip, RetargetError> {
        let pose = |dofs: &[f32]| -> Result<Vec<JointPose>, RetargetError> {
            let g = global_transforms(&clip.skeleton, dofs).map_err(|e| RetargetError::Source {
                file: file.to_string(),
                message: e.to_string(),
            })?;
            Ok(clip
                .joint_of_bvh_node
                .iter()
                .map(|&j| JointPose::from_affine(&g[j]))
                .collect())
        };
        let rest = pose(&vec![0.0; clip.skeleton.dofs.len()])?;
        let frames = clip
            .motion
            .frames
            .iter()
            .map(|f| pose(f))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(SourceClip {
            file: file.to_string(),
            names: clip.node_names.clone(),
            parents: clip.node_parents.clone(),
            rest,
            frames,
            fps: clip.motion.fps,
        })
    }

    /// A motion `frames: [F][D]` of `skeleton` (e.g. the studio's rig), its joints the
    /// `bones` `[(name, joint)]` — each bone follows the last joint of its chain — at `fps`;
    /// rest = all DOFs zero. A bone's parent is the nearest bone above its joint.
    pub fn from_skeleton(
        file: &str,
        skeleton: &ddc_core::Skeleton,
        bones: &[(String, usize)],
        frames: &[Vec<f32>],
        fps: f32,
    ) -> Result<SourceClip, RetargetError> {
        let bad = |message: String| RetargetError::Source {
            file: file.to_string(),
            message,
        };
        if let Some((name, j)) = bones.iter().find(|(_, j)| *j >= skeleton.joints.len()) {
            return Err(bad(format!(
                "bone {name} follows joint {j} of {}",
                skeleton.joints.len()
            )));
        }
        let pose = |dofs: &[f32]| -> Result<Vec<JointPose>, RetargetError> {
            let g = global_transforms(skeleton, dofs).map_err(|e| bad(e.to_string()))?;
            Ok(bones
                .iter()
                .map(|&(_, j)| JointPose::from_affine(&g[j]))
                .collect())
        };
        let parents = bones
            .iter()
            .map(|&(_, j)| {
                let mut p = skeleton.joints[j].parent;
                while let Some(q) = p {
                    if let Some(b) = bones.iter().position(|&(_, k)| k == q) {
                        return Some(b);
                    }
                    p = skeleton.joints[q].parent;
                }
                None
            })
            .collect();
        let rest = pose(&vec![0.0; skeleton.dofs.len()])?;
        let frames = frames
            .iter()
            .map(|f| pose(f))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(SourceClip {
            file: file.to_string(),
            names: bones.iter().map(|(n, _)| n.clone()).collect(),
            parents,
            rest,
            frames,
            fps,
        })
    }

    /// Clip `clip` of a glTF file: its skin joints (names with any `prefix:` namespace kept;
    /// matching strips it), rest = the nodes' rest TRS.
    pub fn from_gltf(
        file: &str,
        gltf: &GltfCharacter,
        clip: usize,
    ) -> Result<SourceClip, RetargetError> {
        let poses = gltf
            .clip_node_poses
            .get(clip)
            .ok_or_else(|| RetargetError::Source {
                file: file.to_string(),
                message: format!("no clip {clip} (the file has {})", gltf.clips.len()),
            })?;
        let joints = &gltf.joint_nodes;
        let parents = joints
            .iter()
            .map(|&n| {
                let mut p = gltf.nodes.get(n).and_then(|x| x.parent);
                let mut steps = 0;
                while let Some(q) = p {
                    if let Some(i) = joints.iter().position(|&j| j == q) {
                        return Some(i);
                    }
                    steps += 1;
                    if steps > gltf.nodes.len() {
                        break;
                    }
                    p = gltf.nodes.get(q).and_then(|x| x.parent);
                }
                None
            })
            .collect();
        let pick = |g: Vec<glam::Mat4>| -> Vec<JointPose> {
            joints
                .iter()
                .map(|&n| JointPose::from_affine(&Affine3A::from_mat4(g[n])))
                .collect()
        };
        let rest_locals: Vec<_> = gltf.nodes.iter().map(|n| n.rest).collect();
        let rest = pick(node_globals(&gltf.nodes, &rest_locals));
        let frames = poses
            .iter()
            .map(|locals| pick(node_globals(&gltf.nodes, locals)))
            .collect();
        Ok(SourceClip {
            file: file.to_string(),
            names: joints.iter().map(|&n| gltf.nodes[n].name.clone()).collect(),
            parents,
            rest,
            frames,
            fps: gltf.clips.get(clip).map_or(30.0, |(_, m)| m.fps),
        })
    }
}

/// `source` resampled at `fps` (slerp of rotations, lerp of positions).
pub fn resample(source: &SourceClip, fps: f32) -> SourceClip {
    let n = source.frames.len();
    if n == 0 || source.fps.is_nan() || source.fps <= 0.0 || (source.fps - fps).abs() < 1e-6 {
        let mut out = source.clone();
        out.fps = if n == 0 { fps } else { source.fps };
        return out;
    }
    let duration = (n - 1) as f64 / source.fps as f64;
    let count = (duration * fps as f64 + 1e-6).floor() as usize + 1;
    let frames = (0..count)
        .map(|k| {
            let u = k as f64 / fps as f64 * source.fps as f64;
            let i = (u.floor() as usize).min(n - 1);
            let j = (i + 1).min(n - 1);
            let t = (u - i as f64) as f32;
            source.frames[i]
                .iter()
                .zip(&source.frames[j])
                .map(|(a, b)| JointPose {
                    rotation: a.rotation.slerp(b.rotation, t).normalize(),
                    position: a.position.lerp(b.position, t),
                })
                .collect()
        })
        .collect();
    SourceClip {
        frames,
        fps,
        ..source.clone()
    }
}
