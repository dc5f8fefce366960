//! glTF 2.0 import (`.gltf` with embedded or external buffers, `.glb`) into the Skeletool
//! joint model, so one forward kinematics serves Skeletool, BVH and glTF characters.
//!
//! # Joint model
//! Every node on the path from the scene root to a skin joint becomes a chain of 1-DOF joints:
//! - three prismatic joints `<node>_tx/_ty/_tz` for translation deltas, for chain roots and for
//!   nodes whose translation some clip moves (by more than 10 µm);
//! - three revolute joints `<node>_r?` for skin joints and nodes whose rotation some clip moves,
//!   in a per-node Euler order (the one of XYZ, ZYX, YXZ, XZY, YZX, ZXY that keeps the middle
//!   angle farthest from gimbal lock over all frames; joints named by axis, listed in order);
//! - a single DOF-less joint `<node>_fixed` for a node with neither.
//!
//! The first joint of a chain carries the offset; children hang off its last joint
//! ([`GltfCharacter::nodes`]`[n].joint`). All model frames are **world-aligned at the rest
//! pose** (the file's node TRS, root transform applied), as in Skeletool: the rest pose is all
//! DOFs zero, an offset is the rest-position difference to the parent node in world metres,
//! and for a posed frame the model joint's global transform is `(R_n·R_n⁰⁻¹, p_n)` where
//! `(R_n, p_n)` is the node's glTF world rotation and position and `R_n⁰` its rest rotation.
//! Skinning with `G(pose)·G(rest)⁻¹` therefore equals glTF's own skinning when the file's rest
//! node pose is its bind pose ([`GltfCharacter::bind_vs_rest`] ≈ 0). Non-joint ancestors
//! that no clip animates (e.g. a Z-up `matrix` root, a 0.01 scale) produce no joints: their
//! transform is folded into the offsets and the template. Node names get `_` replaced by `-`
//! (and duplicates a `-<index>` suffix) so the Skeletool bone rule resolves `skin.bones`.
//!
//! # Mesh and skin
//! The first node with a skinned mesh is imported; all its primitives are merged (triangles
//! only). The template is the mesh skinned by glTF's own LBS (`Σ w·G_j·IBM_j`) at the rest pose,
//! in world metres (y up, root transform applied). Vertices with bit-identical bind positions
//! are welded (the first duplicate's weights kept, normals averaged), uvs stay per face corner
//! with v flipped to the bottom-left origin. Influences: JOINTS/WEIGHTS sets 0 and 1, largest
//! first, at most 6, renormalised. `Skin.inverse_bind` stays empty: bind transforms come from
//! the rest pose. COLOR_0 becomes `Mesh.colors` (linear RGB). The base-colour texture of the
//! first textured primitive is decoded (always from TEXCOORD_0; texture transforms are
//! ignored).
//!
//! # Clips
//! Each animation is sampled from its first to its last key at [`ImportOptions::fps`], by
//! default the clip's own rate when its keys lie on a regular grid of 10–240 fps, else
//! [`DEFAULT_FPS`]. LINEAR (slerp for rotations), STEP and CUBICSPLINE are evaluated. Scale is
//! not a joint-model DOF: a static uniform scale is baked in; a static non-uniform scale is only
//! accepted on nodes without joints below them (`Unsupported` otherwise); a clip that scales a
//! converted node by more than 0.1 % is skipped and reported in
//! [`GltfCharacter::skipped_clips`]. Morph targets are ignored.
//!
//! # Limits
//! Every length is bounded before anything of that size is allocated (`load`): the file is
//! a regular file of at most 4 GiB; a GLB's header and chunk lengths must lie inside the
//! file (else `Truncated` at the [`Location::Byte`] of the length); buffers come from the
//! BIN chunk, base64 `data:` URIs, or regular files inside the asset's folder (no other URI
//! scheme, no absolute path, no `..`, no symlink out of the folder, no device), each holding
//! its `byteLength`, [`MAX_BUFFER_BYTES`] together; only the base-colour image the template
//! uses is decoded, with the decoder limited to 16384 pixels a side and [`MAX_IMAGE_BYTES`];
//! accessors decode at most [`MAX_DECODED_VALUES`] values in all; clips sample at most
//! [`MAX_CLIP_FRAMES`] frames each and [`MAX_CLIP_SAMPLES`] node poses together. What the
//! `gltf` crate's validation lets through but its document API would panic on (primitive
//! attributes naming missing accessors, channel targets, images without `mimeType`/`uri`) is
//! checked first. Each refusal is an [`InputError`] (`TooLarge` for the limits).

pub(crate) mod access;
mod anim;
mod euler;
pub(crate) mod load;
mod mesh;
mod rig;

pub use access::MAX_DECODED_VALUES;
pub use anim::{MAX_CLIP_FRAMES, MAX_CLIP_SAMPLES};
pub use load::{MAX_BUFFER_BYTES, MAX_IMAGE_BYTES, MAX_IMAGE_FILE_BYTES};

use ddc_core::{ErrorKind, InputError, Location, Mesh, Motion, Skeleton, Skin};
use glam::{DMat4, DQuat, DVec3, Mat4, Quat, Vec3};
use std::path::Path;

/// Sampling rate of clips whose keys are not on a regular grid (frames per second).
pub const DEFAULT_FPS: f32 = 30.0;

/// Highest sampling rate [`ImportOptions::fps`] may ask for (frames per second).
pub const MAX_FPS: f32 = 1000.0;

/// Import settings.
#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    /// Clip sampling rate; `None`: the clip's native rate if regular, else [`DEFAULT_FPS`].
    pub fps: Option<f32>,
}

/// A node's local translation, rotation and scale (glTF units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trs {
    /// Translation in the parent node's frame.
    pub translation: Vec3,
    /// Unit rotation quaternion.
    pub rotation: Quat,
    /// Per-axis scale.
    pub scale: Vec3,
}

impl Trs {
    /// `T · R · S`.
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// One glTF node.
#[derive(Debug, Clone)]
pub struct GltfNode {
    /// The node's name (or `node<index>`).
    pub name: String,
    /// Parent node index; `None` for scene roots.
    pub parent: Option<usize>,
    /// Local TRS at rest (as the file states it).
    pub rest: Trs,
    /// The last model joint of the node's chain, when the node was converted.
    pub joint: Option<usize>,
}

/// An imported glTF character.
#[derive(Debug, Clone)]
pub struct GltfCharacter {
    /// Template at the rest pose, world metres.
    pub mesh: Mesh,
    /// The converted joint model (see the module docs).
    pub skeleton: Skeleton,
    /// `bones[b]` is the (renamed) skin joint node, `bone_joints[b]` its last model joint.
    pub skin: Skin,
    /// The rest pose: one frame, all DOFs zero.
    pub rest: Motion,
    /// `(animation name or "clip<i>", motion)` per imported animation.
    pub clips: Vec<(String, Motion)>,
    /// The sampled local TRS of every node, `[clip][frame][node]`, parallel to `clips`.
    pub clip_node_poses: Vec<Vec<Vec<Trs>>>,
    /// Decoded base-colour texture.
    pub texture: Option<image::RgbaImage>,
    /// All glTF nodes of the file.
    pub nodes: Vec<GltfNode>,
    /// glTF node index of each skin joint (parallel to `skin.bones`).
    pub joint_nodes: Vec<usize>,
    /// Vertices before seam welding.
    pub source_vertex_count: usize,
    /// Animations not imported, with the reason (e.g. animated scale → `Unsupported`).
    pub skipped_clips: Vec<InputError>,
    /// Max element difference of `G_j(rest) · IBM_j` across skin joints: ~0 when the file's
    /// rest node pose is its bind pose, and then posing the template through the skeleton
    /// reproduces glTF's own skinning exactly; otherwise only vertices bound to one joint do.
    pub bind_vs_rest: f32,
}

/// Double-precision TRS used internally.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Trs64 {
    pub t: DVec3,
    pub r: DQuat,
    pub s: DVec3,
}

impl Trs64 {
    fn matrix(&self) -> DMat4 {
        DMat4::from_scale_rotation_translation(self.s, self.r, self.t)
    }

    fn to_f32(self) -> Trs {
        Trs {
            translation: self.t.as_vec3(),
            rotation: self.r.as_quat(),
            scale: self.s.as_vec3(),
        }
    }
}

/// Hierarchy of all nodes: names, parents, children, a parents-first order, rest TRS and rest
/// world positions.
pub(crate) struct Scene64 {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    pub children: Vec<Vec<usize>>,
    pub order: Vec<usize>,
    pub rest: Vec<Trs64>,
    pub rest_pos: Vec<DVec3>,
}

fn file_err(kind: ErrorKind, file: &Path, field: &str, msg: impl Into<String>) -> InputError {
    InputError::new(kind, file, Location::File, field, msg)
}

/// Maps the `gltf` crate's own errors.
fn map_gltf_error(file: &Path, e: gltf::Error) -> InputError {
    use gltf::Error as E;
    let kind = match &e {
        E::Io(io) => {
            return InputError {
                field: "file or external buffer/image".into(),
                ..InputError::io(file, io)
            }
        }
        E::BufferLength { .. } | E::MissingBlob => ErrorKind::Truncated,
        E::Binary(_) => ErrorKind::BadHeader,
        E::UnsupportedImageEncoding | E::UnsupportedScheme => ErrorKind::Unsupported,
        _ => ErrorKind::Syntax,
    };
    file_err(kind, file, "glTF", e.to_string())
}

/// Imports with default [`ImportOptions`].
pub fn import(path: impl AsRef<Path>) -> Result<GltfCharacter, InputError> {
    import_with(path, &ImportOptions::default())
}

/// Imports the first skinned mesh of a glTF file with its skeleton, rest pose, clips and
/// texture (see the module docs). Never panics: malformed accessors give [`InputError`] at
/// [`Location::Accessor`], a missing file or external buffer `MissingFile`.
pub fn import_with(
    path: impl AsRef<Path>,
    options: &ImportOptions,
) -> Result<GltfCharacter, InputError> {
    let path = path.as_ref();
    if let Err(e) = std::fs::metadata(path) {
        return Err(InputError::io(path, &e));
    }
    if let Some(fps) = options.fps {
        if !(fps.is_finite() && fps > 0.0 && fps <= MAX_FPS) {
            let msg = format!("sampling rate {fps} outside (0, {MAX_FPS}] frames per second");
            return Err(file_err(ErrorKind::InvalidValue, path, "fps", msg));
        }
    }
    // The gltf crate trusts parts of its input (e.g. image mime types); contain any panic.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| import_inner(path, options)))
        .unwrap_or_else(|_| {
            Err(file_err(
                ErrorKind::Syntax,
                path,
                "glTF",
                "malformed glTF (the glTF reader gave up)",
            ))
        })
}

fn scene_of(path: &Path, doc: &gltf::Document) -> Result<Scene64, InputError> {
    let n = doc.nodes().len();
    let mut parents = vec![None; n];
    let mut children = vec![Vec::new(); n];
    let (mut names, mut rest) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for node in doc.nodes() {
        let i = node.index();
        names.push(
            node.name()
                .map_or_else(|| format!("node{i}"), str::to_string),
        );
        for c in node.children() {
            if parents[c.index()].replace(i).is_some() || c.index() == i {
                return Err(file_err(
                    ErrorKind::InvalidValue,
                    path,
                    "node children",
                    format!("node {} has several parents", c.index()),
                ));
            }
            children[i].push(c.index());
        }
        let (t, r, s) = node.transform().decomposed();
        let trs = Trs64 {
            t: Vec3::from_array(t).as_dvec3(),
            r: Quat::from_array(r).as_dquat().normalize(),
            s: Vec3::from_array(s).as_dvec3(),
        };
        if !(trs.t.is_finite() && trs.r.is_finite() && trs.s.is_finite()) {
            return Err(file_err(
                ErrorKind::NonFinite,
                path,
                &format!("node {i} transform"),
                "non-finite transform",
            ));
        }
        if let gltf::scene::Transform::Matrix { matrix } = node.transform() {
            let m = Mat4::from_cols_array_2d(&matrix).as_dmat4();
            let err = (m - trs.matrix())
                .to_cols_array()
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs()));
            if err
                > 1e-4
                    * (1.0
                        + m.abs()
                            .to_cols_array()
                            .iter()
                            .fold(0.0f64, |a, &v| a.max(v)))
            {
                return Err(file_err(
                    ErrorKind::Unsupported,
                    path,
                    &format!("node {i} matrix"),
                    "matrix with shear (not a TRS)",
                ));
            }
        }
        rest.push(trs);
    }
    let mut order = Vec::with_capacity(n);
    let mut stack: Vec<usize> = (0..n).rev().filter(|&i| parents[i].is_none()).collect();
    while let Some(i) = stack.pop() {
        order.push(i);
        stack.extend(children[i].iter().rev());
    }
    if order.len() != n {
        return Err(file_err(
            ErrorKind::InvalidValue,
            path,
            "node children",
            "the node hierarchy has a cycle",
        ));
    }
    let mut scene = Scene64 {
        names,
        parents,
        children,
        order,
        rest,
        rest_pos: vec![DVec3::ZERO; n],
    };
    let globals = globals64(&scene, &scene.rest);
    scene.rest_pos = globals.iter().map(|g| g.w_axis.truncate()).collect();
    Ok(scene)
}

/// World matrices of all nodes for local TRS `locals`.
fn globals64(scene: &Scene64, locals: &[Trs64]) -> Vec<DMat4> {
    let mut g = vec![DMat4::IDENTITY; locals.len()];
    for &i in &scene.order {
        g[i] = scene.parents[i].map_or(DMat4::IDENTITY, |p| g[p]) * locals[i].matrix();
    }
    g
}

/// World matrices of all nodes composed directly from local TRS (`locals[node]`), parents
/// before children: the reference the joint-model conversion is tested against.
pub fn node_globals(nodes: &[GltfNode], locals: &[Trs]) -> Vec<Mat4> {
    let mut g: Vec<Option<Mat4>> = vec![None; nodes.len()];
    for i in 0..nodes.len() {
        // Walk up to the first computed ancestor (at most `nodes.len()` steps, so a cyclic
        // input cannot loop), then compose back down.
        let mut chain = vec![i];
        while let Some(p) = nodes[*chain.last().unwrap_or(&i)].parent {
            if p >= nodes.len() || g[p].is_some() || chain.len() > nodes.len() {
                break;
            }
            chain.push(p);
        }
        for &n in chain.iter().rev() {
            if g[n].is_some() {
                continue;
            }
            let parent = nodes[n]
                .parent
                .and_then(|p| g.get(p).copied().flatten())
                .unwrap_or(Mat4::IDENTITY);
            g[n] = Some(parent * locals.get(n).map_or(Mat4::IDENTITY, Trs::matrix));
        }
    }
    g.into_iter().map(|m| m.unwrap_or(Mat4::IDENTITY)).collect()
}

fn import_inner(path: &Path, options: &ImportOptions) -> Result<GltfCharacter, InputError> {
    let loaded = load::load(path)?;
    let (doc, buffers) = (&loaded.doc, &loaded);
    let scene = scene_of(path, doc)?;
    let Some(mesh_node) = doc
        .nodes()
        .find(|n| n.mesh().is_some() && n.skin().is_some())
    else {
        return Err(file_err(
            ErrorKind::Unsupported,
            path,
            "skin",
            "no node with a skinned mesh",
        ));
    };
    let (Some(gmesh), Some(gskin)) = (mesh_node.mesh(), mesh_node.skin()) else {
        return Err(file_err(
            ErrorKind::Unsupported,
            path,
            "skin",
            "no node with a skinned mesh",
        ));
    };
    let joints: Vec<usize> = gskin.joints().map(|j| j.index()).collect();
    if joints.is_empty() || joints.len() > u16::MAX as usize {
        return Err(file_err(
            ErrorKind::InvalidValue,
            path,
            "skin joints",
            format!("{} joints", joints.len()),
        ));
    }
    let ibm: Vec<DMat4> = match gskin.inverse_bind_matrices() {
        Some(acc) => {
            let d = access::decode(
                path,
                buffers,
                &acc,
                &[gltf::accessor::DataType::F32],
                gltf::accessor::Dimensions::Mat4,
                "inverseBindMatrices",
            )?;
            if d.count() != joints.len() {
                return Err(access::acc_err(
                    ErrorKind::CountMismatch,
                    path,
                    acc.index(),
                    "inverseBindMatrices",
                    format!("{} matrices, {} joints", d.count(), joints.len()),
                ));
            }
            (0..d.count())
                .map(|i| DMat4::from_cols_slice(d.get(i)))
                .collect()
        }
        None => vec![DMat4::IDENTITY; joints.len()],
    };
    // Clips: sample every node's local TRS.
    let mut on_path = vec![false; scene.parents.len()];
    for &j in &joints {
        let mut cur = Some(j);
        while let Some(c) = cur {
            on_path[c] = true;
            cur = scene.parents[c];
        }
    }
    let (mut clip_meta, mut clip_frames, mut skipped) = (Vec::new(), Vec::new(), Vec::new());
    // Node poses sampled so far over all clips (bounded by `anim::MAX_CLIP_SAMPLES`).
    let mut samples = 0usize;
    for (ai, anim) in doc.animations().enumerate() {
        let tracks = anim::read_tracks(path, buffers, &anim)?;
        let nodes = scene.parents.len();
        let (fps, times) = anim::sample_times(path, ai, &tracks, options.fps, nodes, &mut samples)?;
        let frames: Vec<Vec<Trs64>> = times
            .iter()
            .map(|&t| {
                let mut locals = scene.rest.clone();
                tracks
                    .iter()
                    .for_each(|tr| tr.apply(t, &mut locals[tr.node]));
                locals
            })
            .collect();
        let name = anim
            .name()
            .map_or_else(|| format!("clip{ai}"), str::to_string);
        let bad_scale = tracks.iter().find(|tr| {
            let s0 = scene.rest[tr.node].s;
            tr.target == anim::Target::Scale
                && on_path[tr.node]
                && frames.iter().any(|f| {
                    (f[tr.node].s - s0).abs().max_element()
                        > rig::SCALE_TOL * s0.abs().max_element()
                })
        });
        if let Some(tr) = bad_scale {
            skipped.push(access::acc_err(
                ErrorKind::Unsupported,
                path,
                tr.output_accessor,
                "animation scale",
                format!("clip `{name}` scales node `{}`", scene.names[tr.node]),
            ));
            continue;
        }
        clip_meta.push((name, fps));
        clip_frames.push(frames);
    }
    let rig = rig::build(path, &scene, &joints, &clip_frames)?;
    let rest_globals = globals64(&scene, &scene.rest);
    let skin_mats: Vec<DMat4> = joints
        .iter()
        .zip(&ibm)
        .map(|(&j, m)| rest_globals[j] * *m)
        .collect();
    let bind_vs_rest = skin_mats
        .iter()
        .map(|m| {
            (*m - skin_mats[0])
                .abs()
                .to_cols_array()
                .into_iter()
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max) as f32;
    let sm = mesh::read_mesh(path, buffers, &gmesh, &skin_mats)?;
    let mut mesh = sm.mesh;
    let texture = match sm.texture_image {
        Some(i) => {
            let (image, file) = load::texture(path, &loaded, i)?;
            mesh.texture_path = file;
            Some(image)
        }
        None => None,
    };
    let dof_names: Vec<String> = rig.skeleton.dofs.iter().map(|d| d.name.clone()).collect();
    let nd = dof_names.len();
    let clips = clip_meta
        .into_iter()
        .zip(&clip_frames)
        .map(|((name, fps), frames)| {
            let dofs = rig.dof_frames(&scene, frames);
            (
                name,
                Motion {
                    fps,
                    frame_ids: (0..dofs.len() as i64).collect(),
                    frames: dofs,
                    dof_names: dof_names.clone(),
                },
            )
        })
        .collect();
    let nodes: Vec<GltfNode> = (0..scene.parents.len())
        .map(|i| GltfNode {
            name: scene.names[i].clone(),
            parent: scene.parents[i],
            rest: scene.rest[i].to_f32(),
            joint: rig.joint_of_node[i],
        })
        .collect();
    let mut bone_joints = Vec::with_capacity(joints.len());
    for &j in &joints {
        bone_joints.push(rig.joint_of_node[j].ok_or_else(|| {
            file_err(
                ErrorKind::InvalidValue,
                path,
                "skin joints",
                format!("joint node {j} was not converted"),
            )
        })?);
    }
    let skin = Skin {
        bones: bone_joints
            .iter()
            .map(|&j| {
                rig.skeleton.joints[j]
                    .name
                    .split('_')
                    .next()
                    .unwrap_or_default()
                    .to_string()
            })
            .collect(),
        bone_joints,
        influences: sm.influences,
        inverse_bind: Vec::new(),
    };
    Ok(GltfCharacter {
        mesh,
        skeleton: rig.skeleton,
        skin,
        rest: Motion {
            fps: DEFAULT_FPS,
            frame_ids: vec![0],
            frames: vec![vec![0.0; nd]],
            dof_names,
        },
        clips,
        clip_node_poses: clip_frames
            .iter()
            .map(|c| {
                c.iter()
                    .map(|f| f.iter().map(|t| t.to_f32()).collect())
                    .collect()
            })
            .collect(),
        texture,
        nodes,
        joint_nodes: joints,
        source_vertex_count: sm.source_vertices,
        skipped_clips: skipped,
        bind_vs_rest,
    })
}
