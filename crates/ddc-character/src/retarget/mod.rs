//! Retargeting: a clip recorded on another skeleton (BVH from CMU or Bandai Namco, in any
//! channel order and unit; glTF clips with Mixamo-style names) becomes a [`Motion`] of a
//! character's own DOFs. Shared by the studio and the runtime side (`ddc animate`, `ddc export`).
//!
//! 1. Source joints drive target bones through a [`JointMap`] (built-in maps for the common
//!    rigs and the studio's, overridable by a TOML file). Source joints the map does not know
//!    and target bones nothing drives are listed by name in the [`RetargetReport`]; undriven
//!    bones keep their rest pose, unknown joints' rotations still reach their children (each
//!    bone matches a *world* rotation).
//! 2. The source world is turned onto the target's by the axis-aligned rotation that best
//!    fits the rest poses (so z-up files work), and root motion is scaled by the leg-length
//!    ratio `s` = (target root height above its lowest driven joint) / (the same in the
//!    source), both at rest.
//! 3. Rest-pose alignment: each bone with one driven child gets the shortest-arc rotation that
//!    turns its rest direction onto the source's (T-pose arms onto the studio's A-pose); a
//!    bone's wanted world rotation is `ΔQ_src(t) · A_b · R_rest_b` with
//!    `ΔQ_src(t) = Q_src(t) · Q_src(rest)⁻¹`. Leaves inherit their parent's `A`.
//! 4. Bones are solved parents first: the DOFs driving a bone's chain, from the previous
//!    frame's values (several starts on the first frame or when that fails), by damped
//!    Gauss–Newton on the rotation error; values are kept within the DOF limits (reported).
//! 5. Root height: `y(t) = y_rest + s · (y_src(t) − y_ref)`, with `y_ref` chosen so that the
//!    target's lowest driven joint comes as low as it is in the target's rest pose in the
//!    clip's floor frames (the 10th percentile over frames of the lowest joint of the
//!    retargeted pose): the clip's floor becomes the target's, under the target's own feet.
//! 6. Ground contact ([`RetargetOptions::feet`]): feet are the driven bones within 15 % of the
//!    leg length above the lowest; contact points are the caller's sole points
//!    ([`RetargetOptions::contacts`]) or the feet's joints; a foot whose lowest contact point is under 2 cm above its
//!    rest height is put on the floor (fading out up to 6 cm, so jumps keep their height),
//!    and while one contact point stays lowest and on the floor the root moves so that point
//!    does not slide. Horizontally the root path is scaled by `s` and,
//!    with [`RetargetOptions::centre`], centred on the origin.

mod error;
mod ground;
pub mod map;
mod solve;
pub mod source;

pub use error::RetargetError;
pub use map::{detect_rig, JointMap, RigTable, BUILT_IN};
pub use source::{resample, JointPose, SourceClip};

use ground::{floor_plane, ground_contact};

use crate::kinematics::{global_transforms, validate_skeleton};
use ddc_core::{JointKind, Motion, Skeleton};
use glam::{DQuat, DVec3, Mat3, Quat, Vec3};
use solve::{chain_rotation, least_squares, rotation_error, starts, ChainJoint};

/// Retargeting settings.
#[derive(Debug, Clone, Default)]
pub struct RetargetOptions {
    /// The joint map; `None`: the built-in map between the detected source and target rigs.
    pub map: Option<JointMap>,
    /// Output frame rate (the clip is resampled by slerp); `None`: the clip's own.
    pub fps: Option<f32>,
    /// Centre the root's horizontal path (its bounding box) on the origin.
    pub centre: bool,
    /// Ground contact: put a foot within 2 cm of the floor on it and keep a stance foot's
    /// contact point from sliding, by moving the root (see the module docs).
    pub feet: bool,
    /// Ground-contact points (soles); empty: the foot joints.
    pub contacts: Vec<Contact>,
}

/// A point that touches the floor when its bone's foot is planted.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// The target bone it moves with.
    pub bone: String,
    /// Its world position in the target's rest pose (y: its height above the floor there).
    pub point: Vec3,
}

/// What the retargeting did, for the caller to print.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RetargetReport {
    /// Where the map came from (`cmu → studio`, plus any TOML file).
    pub map: String,
    /// Source joints the map does not know (not driving anything; their rotations still reach
    /// their children).
    pub unmapped_source: Vec<String>,
    /// Target bones nothing drives (held at their rest pose).
    pub undriven_target: Vec<String>,
    /// `(DOF, frames)`: DOFs held at a limit, and in how many frames.
    pub clamped: Vec<(String, usize)>,
    /// Root-motion scale: target leg length / source leg length.
    pub scale: f32,
    /// Mean and max world-rotation error of the driven bones over all frames, radians (a bone
    /// with fewer DOFs than its source joint cannot follow it exactly).
    pub rotation_error_mean: f32,
    /// See `rotation_error_mean`.
    pub rotation_error_max: f32,
}

/// A retargeted clip.
#[derive(Debug, Clone)]
pub struct Retargeted {
    /// The target's DOF values per frame (named by the target's DOFs).
    pub motion: Motion,
    /// What was mapped, dropped and clamped.
    pub report: RetargetReport,
}

/// A bone of the target: the joints sharing a name prefix (the Skeletool bone rule).
#[derive(Debug, Clone)]
struct Bone {
    name: String,
    joints: Vec<usize>,
    parent: Option<usize>,
}

/// The target's bones: joints grouped by the part of their name before the first `_`.
fn target_bones(skeleton: &Skeleton) -> Vec<Bone> {
    let mut bones: Vec<Bone> = Vec::new();
    let mut bone_of = vec![0usize; skeleton.joints.len()];
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let prefix = joint.name.split('_').next().unwrap_or(&joint.name);
        let parent_bone = joint.parent.map(|p| bone_of[p]);
        match parent_bone.filter(|&b| bones[b].name == prefix) {
            Some(b) => {
                bones[b].joints.push(j);
                bone_of[j] = b;
            }
            None => {
                bone_of[j] = bones.len();
                bones.push(Bone {
                    name: prefix.to_string(),
                    joints: vec![j],
                    parent: parent_bone,
                });
            }
        }
    }
    bones
}

/// The 24 rotations that permute the axes (with signs).
fn axis_rotations() -> Vec<Mat3> {
    let mut out = Vec::new();
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    for a in 0..3 {
        for b in 0..3 {
            if a == b {
                continue;
            }
            for sa in [1.0, -1.0] {
                for sb in [1.0, -1.0] {
                    let x = axes[a] * sa;
                    let y = axes[b] * sb;
                    out.push(Mat3::from_cols(x, y, x.cross(y)));
                }
            }
        }
    }
    out
}

fn list(names: impl IntoIterator<Item = impl AsRef<str>>) -> String {
    names
        .into_iter()
        .map(|n| n.as_ref().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The built-in map for `source` onto `target` (rigs detected from the joint names).
pub fn built_in_map(source: &SourceClip, target: &Skeleton) -> Result<JointMap, RetargetError> {
    let src = detect_rig(source.names.iter().map(String::as_str)).ok_or_else(|| {
        RetargetError::NoRig {
            file: source.file.clone(),
            side: "source",
            joints: list(&source.names),
        }
    })?;
    let bones = target_bones(target);
    let tgt =
        detect_rig(bones.iter().map(|b| b.name.as_str())).ok_or_else(|| RetargetError::NoRig {
            file: "target skeleton".into(),
            side: "target",
            joints: list(bones.iter().map(|b| &b.name)),
        })?;
    Ok(JointMap::between(&src, &tgt))
}

/// Retargets `source` onto `target` (see the module docs). Never panics on bad input.
pub fn retarget(
    source: &SourceClip,
    target: &Skeleton,
    options: &RetargetOptions,
) -> Result<Retargeted, RetargetError> {
    validate_skeleton(target).map_err(|e| RetargetError::Skeleton(e.to_string()))?;
    let map = match &options.map {
        Some(m) => m.clone(),
        None => built_in_map(source, target)?,
    };
    let clip = match options.fps {
        Some(fps) if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) => {
            return Err(RetargetError::Option {
                option: "fps",
                message: format!("{fps} outside (0, 1000]"),
            })
        }
        Some(fps) => resample(source, fps),
        None => source.clone(),
    };
    if clip.frames.is_empty() {
        return Err(RetargetError::Source {
            file: source.file.clone(),
            message: "the clip has no frames".into(),
        });
    }
    let bones = target_bones(target);
    for joint in &map.required {
        if !clip
            .names
            .iter()
            .any(|n| map::strip_namespace(n) == joint.as_str())
        {
            return Err(RetargetError::UnknownSourceJoint {
                map: map.origin.clone(),
                joint: joint.clone(),
                file: source.file.clone(),
            });
        }
    }
    // driver[b]: the source joint driving target bone b.
    let mut driver: Vec<Option<usize>> = vec![None; bones.len()];
    let mut report = RetargetReport {
        map: map.origin.clone(),
        ..RetargetReport::default()
    };
    for (s, name) in clip.names.iter().enumerate() {
        match map.target_of(name) {
            None => report.unmapped_source.push(name.clone()),
            Some("") => {}
            Some(t) => {
                let b = bones.iter().position(|b| b.name == t).ok_or_else(|| {
                    RetargetError::UnknownTargetBone {
                        map: map.origin.clone(),
                        joint: name.clone(),
                        bone: t.to_string(),
                        known: list(bones.iter().map(|b| &b.name)),
                    }
                })?;
                if driver[b].is_none() {
                    driver[b] = Some(s);
                } else {
                    report.unmapped_source.push(name.clone());
                }
            }
        }
    }
    if driver.iter().all(Option::is_none) {
        return Err(RetargetError::NothingMapped {
            file: source.file.clone(),
            map: map.origin.clone(),
            joints: list(&clip.names),
        });
    }
    report.undriven_target = bones
        .iter()
        .zip(&driver)
        .filter(|(b, d)| d.is_none() && b.joints.iter().any(|&j| has_dof(target, j)))
        .map(|(b, _)| b.name.clone())
        .collect();

    let rest_g = global_transforms(target, &vec![0.0; target.dofs.len()])
        .map_err(|e| RetargetError::Skeleton(e.to_string()))?;
    let last = |b: usize| *bones[b].joints.last().unwrap_or(&0);
    let t_pos: Vec<Vec3> = (0..bones.len())
        .map(|b| rest_g[last(b)].translation.into())
        .collect();
    let t_rot: Vec<Quat> = (0..bones.len())
        .map(|b| Quat::from_mat3a(&rest_g[last(b)].matrix3).normalize())
        .collect();
    let driven: Vec<usize> = (0..bones.len()).filter(|&b| driver[b].is_some()).collect();
    let root = driven[0];
    let src_root = driver[root].unwrap_or(0);

    // The source world onto the target's: the axis rotation fitting the rest poses best.
    let centred = |p: &[Vec3], r: Vec3| p.iter().map(|&q| q - r).collect::<Vec<_>>();
    let tp = centred(
        &driven.iter().map(|&b| t_pos[b]).collect::<Vec<_>>(),
        t_pos[root],
    );
    let sp_raw: Vec<Vec3> = driven
        .iter()
        .map(|&b| clip.rest[driver[b].unwrap_or(0)].position)
        .collect();
    let sp = centred(&sp_raw, clip.rest[src_root].position);
    let norm = |v: &[Vec3]| v.iter().map(|p| p.length()).sum::<f32>().max(1e-12);
    let (nt, ns) = (norm(&tp), norm(&sp));
    let w = axis_rotations()
        .into_iter()
        .min_by(|a, b| {
            let cost = |m: &Mat3| {
                tp.iter()
                    .zip(&sp)
                    .map(|(t, s)| (*m * *s / ns - *t / nt).length_squared())
                    .sum::<f32>()
            };
            cost(a).total_cmp(&cost(b))
        })
        .unwrap_or(Mat3::IDENTITY);
    let wq = Quat::from_mat3(&w).normalize();
    let to_t = |p: &JointPose| JointPose {
        rotation: (wq * p.rotation * wq.inverse()).normalize(),
        position: w * p.position,
    };
    let rest: Vec<JointPose> = clip.rest.iter().map(to_t).collect();
    let frames: Vec<Vec<JointPose>> = clip
        .frames
        .iter()
        .map(|f| f.iter().map(to_t).collect())
        .collect();

    // Leg lengths and the root-motion scale.
    let t_low = driven
        .iter()
        .map(|&b| t_pos[b].y)
        .fold(f32::INFINITY, f32::min);
    let s_low = driven
        .iter()
        .map(|&b| rest[driver[b].unwrap_or(0)].position.y)
        .fold(f32::INFINITY, f32::min);
    // A target whose leg bones all start at or above its root (e.g. a rig with a short leg
    // chain whose bones start at the hips) stands on its floor, y = 0, as a rig's rest pose
    // does: its leg is then the root's height above the floor.
    let leg_t = match t_pos[root].y - t_low {
        l if l > 1e-6 => l,
        _ => t_pos[root].y,
    };
    let leg_s = rest[src_root].position.y - s_low;
    if leg_t.is_nan() || leg_t <= 1e-6 {
        return Err(RetargetError::Legs {
            file: "target skeleton".into(),
            side: "target",
            length: leg_t,
        });
    }
    if leg_s.is_nan() || leg_s <= 1e-9 {
        return Err(RetargetError::Legs {
            file: source.file.clone(),
            side: "source",
            length: leg_s,
        });
    }
    let scale = leg_t / leg_s;
    report.scale = scale;

    // Rest-pose alignment per bone.
    let children = |b: usize| -> Vec<usize> {
        let mut out = Vec::new();
        let mut stack: Vec<usize> = (0..bones.len())
            .filter(|&c| bones[c].parent == Some(b))
            .collect();
        while let Some(c) = stack.pop() {
            if driver[c].is_some() {
                out.push(c);
            } else {
                stack.extend((0..bones.len()).filter(|&d| bones[d].parent == Some(c)));
            }
        }
        out
    };
    let mut align = vec![Quat::IDENTITY; bones.len()];
    for &b in &driven {
        let kids = children(b);
        align[b] = match kids.as_slice() {
            [c] => {
                let dt = (t_pos[*c] - t_pos[b]).normalize_or_zero();
                let ds = (rest[driver[*c].unwrap_or(0)].position
                    - rest[driver[b].unwrap_or(0)].position)
                    .normalize_or_zero();
                if dt == Vec3::ZERO || ds == Vec3::ZERO {
                    Quat::IDENTITY
                } else {
                    Quat::from_rotation_arc(dt, ds)
                }
            }
            [] => {
                let mut p = bones[b].parent;
                while let Some(q) = p.filter(|&q| driver[q].is_none()) {
                    p = bones[q].parent;
                }
                p.map_or(Quat::IDENTITY, |q| align[q])
            }
            _ => Quat::IDENTITY,
        };
    }

    // Root targets.
    let root_path: Vec<Vec3> = frames.iter().map(|f| f[src_root].position).collect();
    // The floor: the 10th percentile of the per-frame lowest driven joint (robust to a few
    // frames off the floor's level, such as the T-pose frame CMU files start with).
    let mut lows: Vec<f32> = frames
        .iter()
        .map(|f| {
            driven
                .iter()
                .map(|&b| f[driver[b].unwrap_or(0)].position.y)
                .fold(f32::INFINITY, f32::min)
        })
        .collect();
    lows.sort_by(f32::total_cmp);
    let low_over_clip = lows[(lows.len() - 1) / 10];
    let y_ref = low_over_clip - (t_low - t_pos[root].y) / scale;
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in &root_path {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let centre_xz = if options.centre {
        (lo + hi) * 0.5
    } else {
        rest[src_root].position
    };

    // Chains and DOF ownership.
    let mut drivers_of: Vec<Vec<(usize, f64)>> = vec![Vec::new(); target.joints.len()];
    for (d, dof) in target.dofs.iter().enumerate() {
        for &(j, wgt) in &dof.joints {
            if let Some(v) = drivers_of.get_mut(j) {
                v.push((d, wgt as f64));
            }
        }
    }
    let chain = |b: usize| -> Vec<ChainJoint> {
        bones[b]
            .joints
            .iter()
            .map(|&j| ChainJoint {
                axis: match target.joints[j].kind {
                    JointKind::Revolute => {
                        Some(target.joints[j].axis.normalize_or_zero().as_dvec3())
                    }
                    JointKind::Prismatic => None,
                },
                drivers: drivers_of[j].clone(),
            })
            .collect()
    };
    let mut owned = vec![false; target.dofs.len()];
    let mut plan = Vec::new();
    for &b in &driven {
        let mut rot = Vec::new();
        let mut trans = Vec::new();
        for &j in &bones[b].joints {
            for &(d, _) in &drivers_of[j] {
                if !owned[d] {
                    owned[d] = true;
                    match target.joints[j].kind {
                        JointKind::Revolute => rot.push(d),
                        JointKind::Prismatic => trans.push(d),
                    }
                }
            }
        }
        plan.push((b, chain(b), rot, trans));
    }

    let limits: Vec<Option<(f64, f64)>> = target
        .dofs
        .iter()
        .map(|d| d.limits.map(|(a, b)| (a as f64, b as f64)))
        .collect();
    let mut clamped = vec![0usize; target.dofs.len()];
    let mut x = vec![0.0f64; target.dofs.len()];
    let mut out_frames = Vec::with_capacity(frames.len());
    let mut root_wants: Vec<(usize, Vec<usize>, DVec3)> = Vec::new();
    let (mut err_sum, mut err_max, mut err_n) = (0.0f64, 0.0f64, 0usize);
    for (f, pose) in frames.iter().enumerate() {
        for (b, ch, rot, trans) in &plan {
            let s = driver[*b].unwrap_or(0);
            let dq = pose[s].rotation * rest[s].rotation.inverse();
            let want = (dq * align[*b] * t_rot[*b]).normalize().as_dquat();
            let parent_rot = match target.joints[bones[*b].joints[0]].parent {
                Some(p) => {
                    let xf: Vec<f32> = x.iter().map(|&v| v as f32).collect();
                    let g = global_transforms(target, &xf)
                        .map_err(|e| RetargetError::Skeleton(e.to_string()))?;
                    Quat::from_mat3a(&g[p].matrix3).normalize().as_dquat()
                }
                None => DQuat::IDENTITY,
            };
            let residual = |v: &[f64]| rotation_error(parent_rot * chain_rotation(ch, v), want);
            let mut e = solve_bone(&mut x, rot, &residual, f == 0);
            // Limits: clamp what left them and solve the rest again.
            let out: Vec<usize> = rot
                .iter()
                .copied()
                .filter(|&d| limits[d].is_some_and(|(lo, hi)| x[d] < lo || x[d] > hi))
                .collect();
            if !out.is_empty() {
                for &d in &out {
                    if let Some((lo, hi)) = limits[d] {
                        x[d] = x[d].clamp(lo, hi);
                    }
                    clamped[d] += 1;
                }
                let rest_free: Vec<usize> =
                    rot.iter().copied().filter(|d| !out.contains(d)).collect();
                e = least_squares(&mut x, &rest_free, &residual);
                for &d in &rest_free {
                    if let Some((lo, hi)) = limits[d] {
                        x[d] = x[d].clamp(lo, hi);
                    }
                }
                e = e.max(residual(&x).length());
            }
            err_sum += e;
            err_max = err_max.max(e);
            err_n += 1;
            if !trans.is_empty() {
                let p = pose[s].position;
                let want_p = DVec3::new(
                    (t_pos[*b].x + scale * (p.x - centre_xz.x)) as f64,
                    (t_pos[*b].y + scale * (p.y - y_ref)) as f64,
                    (t_pos[*b].z + scale * (p.z - centre_xz.z)) as f64,
                );
                solve_position(target, &mut x, trans, last(*b), want_p)?;
                root_wants.push((last(*b), trans.clone(), want_p));
            }
        }
        out_frames.push(x.iter().map(|&v| v as f32).collect::<Vec<f32>>());
    }
    // The target's own floor: the plane through the lowest driven joint of the retargeted
    // poses (mocap floors are rarely level), fitted to the frames near its lower envelope and
    // lifted or lowered so that its 10th percentile is as high as the lowest joint at rest.
    if root_wants.len() == out_frames.len() {
        let mut lows = Vec::with_capacity(out_frames.len());
        for f in &out_frames {
            let g =
                global_transforms(target, f).map_err(|e| RetargetError::Skeleton(e.to_string()))?;
            let p = driven
                .iter()
                .map(|&b| Vec3::from(g[last(b)].translation))
                .min_by(|a, b| a.y.total_cmp(&b.y))
                .unwrap_or(Vec3::ZERO);
            lows.push(p.as_dvec3());
        }
        let plane = floor_plane(&lows);
        let mut rel: Vec<f64> = lows.iter().map(|p| p.y - plane(p)).collect();
        rel.sort_by(f64::total_cmp);
        let level = rel[(rel.len() - 1) / 10];
        let mut wants: Vec<DVec3> = root_wants
            .iter()
            .map(|(_, _, w)| *w + DVec3::new(0.0, t_low as f64 - level - plane(w), 0.0))
            .collect();
        if options.feet {
            let feet: Vec<usize> = driven
                .iter()
                .copied()
                .filter(|&b| t_pos[b].y <= t_low + 0.15 * leg_t)
                .collect();
            // Contact points: the caller's (bone, rest point) or the foot joints.
            let mut contacts: Vec<(usize, Vec3)> = Vec::new();
            for c in &options.contacts {
                let b = bones.iter().position(|b| b.name == c.bone).ok_or_else(|| {
                    RetargetError::Option {
                        option: "contacts",
                        message: format!("bone `{}` is not in the target skeleton", c.bone),
                    }
                })?;
                contacts.push((b, c.point));
            }
            if contacts.is_empty() {
                contacts = feet.iter().map(|&b| (b, t_pos[b])).collect();
            }
            let mut points = Vec::with_capacity(out_frames.len());
            for (f, (j, trans, _)) in out_frames.iter().zip(&root_wants) {
                let mut xf: Vec<f64> = f.iter().map(|&v| v as f64).collect();
                solve_position(target, &mut xf, trans, *j, wants[points.len()])?;
                let xf: Vec<f32> = xf.iter().map(|&v| v as f32).collect();
                let g = global_transforms(target, &xf)
                    .map_err(|e| RetargetError::Skeleton(e.to_string()))?;
                points.push(
                    contacts
                        .iter()
                        .map(|&(b, p)| {
                            let j = last(b);
                            let at = g[j].transform_point3(rest_g[j].inverse().transform_point3(p));
                            (at - Vec3::new(0.0, p.y, 0.0)).as_dvec3()
                        })
                        .collect::<Vec<_>>(),
                );
            }
            for (w, d) in wants.iter_mut().zip(ground_contact(&points)) {
                *w += d;
            }
        }
        for (f, ((j, trans, _), want)) in out_frames.iter_mut().zip(root_wants.iter().zip(&wants)) {
            let mut xf: Vec<f64> = f.iter().map(|&v| v as f64).collect();
            solve_position(target, &mut xf, trans, *j, *want)?;
            *f = xf.iter().map(|&v| v as f32).collect();
        }
    }
    report.clamped = clamped
        .iter()
        .enumerate()
        .filter(|(_, &n)| n > 0)
        .map(|(d, &n)| (target.dofs[d].name.clone(), n))
        .collect();
    report.rotation_error_mean = (err_sum / err_n.max(1) as f64) as f32;
    report.rotation_error_max = err_max as f32;
    Ok(Retargeted {
        motion: Motion {
            fps: clip.fps,
            frame_ids: (0..out_frames.len() as i64).collect(),
            frames: out_frames,
            dof_names: target.dofs.iter().map(|d| d.name.clone()).collect(),
        },
        report,
    })
}

/// Solves the translation DOFs `trans` so that joint `j` lands on `want`.
fn solve_position(
    target: &Skeleton,
    x: &mut [f64],
    trans: &[usize],
    j: usize,
    want: DVec3,
) -> Result<(), RetargetError> {
    let pos_res = |v: &[f64]| -> DVec3 {
        let xf: Vec<f32> = v.iter().map(|&q| q as f32).collect();
        match global_transforms(target, &xf) {
            Ok(g) => Vec3::from(g[j].translation).as_dvec3() - want,
            Err(_) => DVec3::splat(f64::INFINITY),
        }
    };
    least_squares(x, trans, &pos_res);
    Ok(())
}

fn has_dof(skeleton: &Skeleton, joint: usize) -> bool {
    skeleton
        .dofs
        .iter()
        .any(|d| d.joints.iter().any(|&(j, _)| j == joint))
}

/// Solves one bone's DOFs `free` from the current `x`; on the first frame, or when the warm
/// start stays above 0.05 rad, also from every start of [`starts`], keeping the best.
fn solve_bone(
    x: &mut [f64],
    free: &[usize],
    residual: &dyn Fn(&[f64]) -> DVec3,
    first: bool,
) -> f64 {
    let mut best = x.to_vec();
    let mut e = least_squares(&mut best, free, residual);
    if first || e > 0.05 {
        for start in starts(free.len()) {
            let mut y = x.to_vec();
            for (c, &d) in free.iter().enumerate() {
                y[d] = if first { start[c] } else { x[d] + start[c] };
            }
            let ey = least_squares(&mut y, free, residual);
            if ey + 1e-9 < e {
                e = ey;
                best = y;
            }
        }
    }
    x.copy_from_slice(&best);
    e
}
