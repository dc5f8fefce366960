//! glTF import: the real greenman.glb and RiggedFigure.glb, a tiny glTF written here (no index
//! buffer, u8 and u16 joints, a Z-up root, STEP and LINEAR channels, an external texture), and
//! malformed variants of it.

use ddc_core::{ErrorKind, JointKind, Location, Skeleton};
use ddc_formats::gltf_import::{import, import_with, node_globals, GltfCharacter, ImportOptions};
use ddc_testkit::{assert_vec3_close, Tol};
use glam::{Mat3, Mat4, Quat, Vec3};
use std::f32::consts::FRAC_1_SQRT_2;
use std::path::{Path, PathBuf};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// Minimal FK of the joint model (the crate cannot depend on ddc-character).
fn fk(s: &Skeleton, dofs: &[f32]) -> Vec<Mat4> {
    let theta = s.joint_params(dofs);
    let mut g: Vec<Mat4> = Vec::with_capacity(s.joints.len());
    for (j, joint) in s.joints.iter().enumerate() {
        let local = Mat4::from_translation(joint.offset * joint.scale)
            * match joint.kind {
                JointKind::Revolute => Mat4::from_axis_angle(joint.axis.normalize(), theta[j]),
                JointKind::Prismatic => Mat4::from_translation(joint.axis.normalize() * theta[j]),
            };
        g.push(joint.parent.map_or(Mat4::IDENTITY, |p| g[p]) * local);
    }
    g
}

fn rotation_of(m: &Mat4) -> Quat {
    let l = Mat3::from_mat4(*m);
    let k = l.determinant().cbrt();
    Quat::from_mat3(&(l * (1.0 / k))).normalize()
}

/// Angle between two rotations; asin of the vector part stays precise near zero, where
/// `acos` of an f32 dot product does not.
fn angle(a: Quat, b: Quat) -> f32 {
    2.0 * (a.inverse() * b).xyz().length().min(1.0).asin()
}

/// Max position / rotation-angle difference between the converted skeleton's FK and the glTF
/// hierarchy composed directly, over all clips and frames (see the module docs: model joint
/// rotation = R_n · R_n(rest)⁻¹).
fn fk_vs_direct(c: &GltfCharacter) -> (f32, f32) {
    let rest_locals: Vec<_> = c.nodes.iter().map(|n| n.rest).collect();
    let rest = node_globals(&c.nodes, &rest_locals);
    let (mut dp, mut dr) = (0.0f32, 0.0f32);
    for (ci, (_, motion)) in c.clips.iter().enumerate() {
        for (f, dofs) in motion.frames.iter().enumerate() {
            let g = fk(&c.skeleton, dofs);
            let direct = node_globals(&c.nodes, &c.clip_node_poses[ci][f]);
            for (n, node) in c.nodes.iter().enumerate() {
                let Some(j) = node.joint else { continue };
                let d = (g[j].w_axis - direct[n].w_axis).truncate().length();
                let want = rotation_of(&direct[n]) * rotation_of(&rest[n]).inverse();
                let r = angle(rotation_of(&g[j]), want);
                assert!(
                    d < 1e-5 && r < 1e-5,
                    "clip {ci} frame {f} node {}: position off by {d} m, rotation by {r} rad",
                    node.name
                );
                dp = dp.max(d);
                dr = dr.max(r);
            }
        }
    }
    (dp, dr)
}

fn summary(name: &str, c: &GltfCharacter) {
    let bb = c.mesh.bbox().unwrap();
    println!(
        "{name}: {} source vertices -> {} welded, {} faces, {} uvs, {} bones, {} model joints, {} DOFs, bbox {:?}..{:?}, texture {:?}",
        c.source_vertex_count,
        c.mesh.vertex_count(),
        c.mesh.face_count(),
        c.mesh.uvs.len(),
        c.skin.bones.len(),
        c.skeleton.joints.len(),
        c.skeleton.dofs.len(),
        bb.min,
        bb.max,
        c.texture.as_ref().map(|t| t.dimensions())
    );
    println!("  bind vs rest pose: {:.2e}", c.bind_vs_rest);
    for (n, m) in &c.clips {
        println!("  clip {n}: {} frames at {} fps", m.frame_count(), m.fps);
    }
}

#[test]
fn greenman_loads() {
    let c = import(data("greenman/greenman.glb")).unwrap();
    summary("greenman", &c);
    // The file: one primitive, 196 vertices, 1068 indices, 12 skin joints, 4 animations, a
    // 2D base-colour texture.
    assert_eq!(c.source_vertex_count, 196);
    assert!(c.mesh.vertex_count() < 196 && c.mesh.vertex_count() > 100);
    assert!(
        c.mesh.face_count() <= 356 && c.mesh.face_count() > 340,
        "{} faces",
        c.mesh.face_count()
    );
    assert_eq!(c.mesh.face_uvs.len(), c.mesh.face_count());
    assert_eq!(c.skin.bones.len(), 12);
    assert_eq!(c.skin.influences.len(), c.mesh.vertex_count());
    let names: Vec<&str> = c.clips.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["0_pose", "1_idle", "2_move", "3_attack"]);
    assert!(
        c.clips.iter().all(|(_, m)| m.fps == 24.0),
        "native 24 fps keys"
    );
    assert_eq!(c.clips[1].1.frame_count(), 60);
    assert!(
        c.texture.is_some() && c.mesh.texture_path.is_none(),
        "embedded texture"
    );
    let bb = c.mesh.bbox().unwrap().size();
    assert!(
        bb.y > bb.z && (1.5..2.5).contains(&bb.y),
        "y-up, about 2 m tall: {bb}"
    );
    let (dp, dr) = fk_vs_direct(&c);
    println!("greenman FK vs direct glTF composition: max {dp:.2e} m, {dr:.2e} rad");
}

#[test]
fn rigged_figure_loads_z_up_root_applied() {
    let c = import(data("rigged_figure/RiggedFigure.glb")).unwrap();
    summary("RiggedFigure", &c);
    assert_eq!(c.source_vertex_count, 370);
    assert!(c.mesh.face_count() <= 256 && c.mesh.face_count() > 240);
    assert_eq!(c.skin.bones.len(), 19);
    assert_eq!(c.clips.len(), 1);
    assert!(c.texture.is_none() && !c.mesh.has_uvs());
    // POSITION spans z ∈ [0, 1.45] under a Z_UP matrix root: the template stands along y.
    let bb = c.mesh.bbox().unwrap();
    assert!(
        (bb.size().y - 1.45).abs() < 0.05 && bb.min.y.abs() < 0.05,
        "bbox {bb:?}"
    );
    let (dp, dr) = fk_vs_direct(&c);
    println!("RiggedFigure FK vs direct glTF composition: max {dp:.2e} m, {dr:.2e} rad");
}

// ---------------------------------------------------------------------------------------------
// A tiny glTF written by the test.

/// Faults injected into the tiny glTF.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Fault {
    None,
    JointOutOfRange,
    NanPosition,
    JointsWithoutWeights,
    IndexOutOfRange,
    ShortView,
    AnimCountMismatch,
    TimesNotIncreasing,
    MissingBuffer,
    /// Not a fault: the Z-up root also scales by 0.01 (a centimetre rig).
    CentimetreRoot,
    NonUniformRoot,
    AnimatedScale,
}

#[derive(Default)]
struct Bin {
    bytes: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
}

impl Bin {
    /// Appends one buffer view and one accessor over it; returns the accessor index.
    fn push(&mut self, bytes: &[u8], comp: u32, count: usize, ty: &str, extra: &str) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let off = self.bytes.len();
        self.bytes.extend_from_slice(bytes);
        self.views.push(format!(
            r#"{{"buffer":0,"byteOffset":{off},"byteLength":{}}}"#,
            bytes.len()
        ));
        self.accessors.push(format!(
            r#"{{"bufferView":{},"componentType":{comp},"count":{count},"type":"{ty}"{extra}}}"#,
            self.views.len() - 1
        ));
        self.accessors.len() - 1
    }

    fn f32s(&mut self, v: &[f32], ty: &str, width: usize, extra: &str) -> usize {
        let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.push(&b, 5126, v.len() / width, ty, extra)
    }
}

fn base64(b: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in b.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Accessor indices of the tiny file, for asserting error locations.
struct Tiny {
    path: PathBuf,
    prim0_joints: usize,
    prim1_pos: usize,
    indices: usize,
    anim_out: usize,
    times: usize,
}

fn tiny(dir: &Path, fault: Fault) -> Tiny {
    let mut b = Bin::default();
    let minmax = r#","min":[0,0,0],"max":[1,1,0]"#;
    // Primitive 0: no index buffer, u8 joints, all on joint 0 (node A).
    let p0 = b.f32s(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3", 3, minmax);
    let uv0 = b.f32s(&[0., 0., 1., 0., 0., 1.], "VEC2", 2, "");
    let j0: Vec<u8> = if fault == Fault::JointOutOfRange {
        vec![5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    } else {
        vec![0; 12]
    };
    let prim0_joints = b.push(&j0, 5121, 3, "VEC4", "");
    let w0 = b.f32s(
        &[1., 0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0.],
        "VEC4",
        4,
        "",
    );
    // Primitive 1: u16 indices and u16 joints, all on joint 1 (node B); shares two positions
    // with primitive 0, which welding must merge.
    let y = if fault == Fault::NanPosition {
        f32::NAN
    } else {
        1.0
    };
    let prim1_pos = b.f32s(&[1., 0., 0., 1., y, 0., 0., 1., 0.], "VEC3", 3, minmax);
    let uv1 = b.f32s(&[1., 0., 1., 1., 0., 1.], "VEC2", 2, "");
    let j1: Vec<u8> = [1u16, 0, 0, 0]
        .repeat(3)
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let pj1 = b.push(&j1, 5123, 3, "VEC4", "");
    let w1 = b.f32s(&[1., 0., 0., 0.].repeat(3), "VEC4", 4, "");
    let col1 = b.f32s(&[1., 0., 0., 1.].repeat(3), "VEC4", 4, "");
    let idx: Vec<u16> = if fault == Fault::IndexOutOfRange {
        vec![0, 1, 7]
    } else {
        vec![0, 1, 2]
    };
    let ib: Vec<u8> = idx.iter().flat_map(|x| x.to_le_bytes()).collect();
    let indices = b.push(
        &ib,
        5123,
        if fault == Fault::ShortView { 30 } else { 3 },
        "SCALAR",
        "",
    );
    let ibm = b.f32s(&Mat4::IDENTITY.to_cols_array().repeat(2), "MAT4", 16, "");
    // Animation: B rotation STEP identity → 90° about z; A translation LINEAR (0,0,1) → (2,0,1).
    let t = if fault == Fault::TimesNotIncreasing {
        [1.0f32, 1.0]
    } else {
        [0.0, 1.0]
    };
    let times = b.f32s(&t, "SCALAR", 1, r#","min":[0],"max":[1]"#);
    let rot = b.f32s(
        &[0., 0., 0., 1., 0., 0., FRAC_1_SQRT_2, FRAC_1_SQRT_2],
        "VEC4",
        4,
        "",
    );
    let tr: &[f32] = if fault == Fault::AnimCountMismatch {
        &[0., 0., 1., 2., 0., 1., 3., 0., 1.]
    } else {
        &[0., 0., 1., 2., 0., 1.]
    };
    let anim_out = b.f32s(tr, "VEC3", 3, "");
    let prim0_attrs = if fault == Fault::JointsWithoutWeights {
        format!(r#""POSITION":{p0},"TEXCOORD_0":{uv0},"JOINTS_0":{prim0_joints}"#)
    } else {
        format!(r#""POSITION":{p0},"TEXCOORD_0":{uv0},"JOINTS_0":{prim0_joints},"WEIGHTS_0":{w0}"#)
    };
    let uri = if fault == Fault::MissingBuffer {
        "missing.bin".to_string()
    } else {
        format!("data:application/octet-stream;base64,{}", base64(&b.bytes))
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"name":"ZUp","rotation":[-{s},0,0,{s}]{root_scale},"children":[1,2]}},{{"name":"body","mesh":0,"skin":0}},
{{"name":"A","translation":[0,0,1],"children":[3]}},{{"name":"B","translation":[0,0,1]}}],
"meshes":[{{"primitives":[{{"attributes":{{{prim0_attrs}}},"material":0}},
{{"attributes":{{"POSITION":{prim1_pos},"TEXCOORD_0":{uv1},"JOINTS_0":{pj1},"WEIGHTS_0":{w1},"COLOR_0":{col1}}},"indices":{indices},"material":0}}]}}],
"skins":[{{"joints":[2,3],"inverseBindMatrices":{ibm}}}],
"materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],
"textures":[{{"source":0}}],"images":[{{"uri":"tex.png"}}],
"animations":[{{"name":"wave","samplers":[{{"input":{times},"output":{rot},"interpolation":"STEP"}},{{"input":{times},"output":{anim_out},"interpolation":"LINEAR"}}],
"channels":[{{"sampler":0,"target":{{"node":3,"path":"rotation"}}}},{{"sampler":1,"target":{{"node":2,"path":"{a_path}"}}}}]}}],
"accessors":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{},"uri":"{uri}"}}]}}"#,
        b.accessors.join(","),
        b.views.join(","),
        b.bytes.len(),
        s = FRAC_1_SQRT_2,
        root_scale = match fault {
            Fault::CentimetreRoot => r#","scale":[0.01,0.01,0.01]"#,
            Fault::NonUniformRoot => r#","scale":[1,2,1]"#,
            _ => "",
        },
        a_path = if fault == Fault::AnimatedScale {
            "scale"
        } else {
            "translation"
        },
    );
    let path = dir.join("tiny.gltf");
    std::fs::write(&path, json).unwrap();
    image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 100, 50, 255]))
        .save(dir.join("tex.png"))
        .unwrap();
    Tiny {
        path,
        prim0_joints,
        prim1_pos,
        indices,
        anim_out,
        times,
    }
}

#[test]
fn tiny_gltf_mesh_skin_and_z_up_root() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny(dir.path(), Fault::None);
    let c = import_with(&t.path, &ImportOptions { fps: Some(4.0) }).unwrap();
    summary("tiny", &c);
    assert_eq!(c.source_vertex_count, 6);
    assert_eq!(c.mesh.vertex_count(), 4, "two shared corners welded");
    assert_eq!(c.mesh.face_count(), 2);
    assert_eq!(
        c.mesh.uvs.len(),
        6,
        "uvs stay per source vertex / face corner"
    );
    assert_eq!(
        c.mesh.uvs[1],
        glam::Vec2::new(1.0, 1.0),
        "v flipped to bottom-left origin"
    );
    assert_eq!(
        c.mesh.texture_path.as_deref(),
        Some(dir.path().join("tex.png").as_path())
    );
    assert_eq!(c.texture.as_ref().map(|t| t.dimensions()), Some((2, 2)));
    // Rest skinning with identity inverse binds: v_world = Rx(-90°)·T(0,0,1)·v for joint A and
    // Rx(-90°)·T(0,0,2)·v for joint B; Rx(-90°) maps (x, y, z) → (x, z, -y).
    let want = [
        Vec3::new(0., 1., 0.),
        Vec3::new(1., 1., 0.),
        Vec3::new(0., 1., -1.),
        Vec3::new(1., 2., -1.),
    ];
    for (i, (g, w)) in c.mesh.positions.iter().zip(want).enumerate() {
        assert_vec3_close(&format!("vertex {i}"), *g, w, Tol::abs(1e-5));
    }
    // u8 joints of primitive 0 → bone 0, u16 joints of primitive 1 → bone 1; the welded
    // corner keeps the first duplicate's (primitive 0) weights.
    let bones: Vec<u16> = c.skin.influences.iter().map(|v| v[0].0).collect();
    assert_eq!(bones, [0, 0, 0, 1]);
    assert_eq!(c.skin.bones, ["A", "B"]);
    // COLOR_0 only on primitive 1: primitive 0's vertices (and the welded corners) are white.
    assert_eq!(c.mesh.colors, [Vec3::ONE, Vec3::ONE, Vec3::ONE, Vec3::X]);
    let a_joint = c.skin.bone_joints[0];
    let g = fk(&c.skeleton, &c.rest.frames[0]);
    assert_vec3_close(
        "A at rest",
        g[a_joint].w_axis.truncate(),
        Vec3::new(0., 1., 0.),
        Tol::abs(1e-5),
    );
}

#[test]
fn tiny_gltf_step_and_linear_sampling_exact() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny(dir.path(), Fault::None);
    let c = import_with(&t.path, &ImportOptions { fps: Some(4.0) }).unwrap();
    let (name, m) = &c.clips[0];
    assert_eq!(name, "wave");
    assert_eq!(m.frame_count(), 5, "t = 0, .25, .5, .75, 1");
    let dof = |n: &str| {
        c.skeleton
            .dof_index(n)
            .unwrap_or_else(|| panic!("no DOF {n}: {:?}", m.dof_names))
    };
    let (tx, ry) = (dof("A_tx"), dof("B_ry"));
    for (f, want_tx) in [0.0f32, 0.5, 1.0, 1.5, 2.0].iter().enumerate() {
        // LINEAR translation of A, (2,0,0)·t in world-aligned axes (the root keeps x).
        assert!(
            (m.frames[f][tx] - want_tx).abs() < 1e-6,
            "frame {f}: A_tx {} vs {want_tx}",
            m.frames[f][tx]
        );
        // STEP rotation of B: identity until the last key, then 90° about local z, which the
        // Z-up root turns into world y.
        let want_ry = if f == 4 {
            std::f32::consts::FRAC_PI_2
        } else {
            0.0
        };
        assert!(
            (m.frames[f][ry] - want_ry).abs() < 1e-6,
            "frame {f}: B_ry {} vs {want_ry}",
            m.frames[f][ry]
        );
        for (d, v) in m.frames[f].iter().enumerate() {
            if d != tx && d != ry {
                assert!(v.abs() < 1e-6, "frame {f}: DOF {} = {v}", m.dof_names[d]);
            }
        }
    }
    let b = c.nodes.iter().position(|n| n.name == "B").unwrap();
    let g = fk(&c.skeleton, &m.frames[4]);
    let pb = g[c.nodes[b].joint.unwrap()].w_axis.truncate();
    assert_vec3_close("B at t=1", pb, Vec3::new(2., 2., 0.), Tol::abs(1e-5));
    let (dp, dr) = fk_vs_direct(&c);
    println!("tiny FK vs direct: {dp:.2e} m, {dr:.2e} rad");
}

#[test]
fn malformed_gltf_gives_typed_errors() {
    let cases = [
        (Fault::JointOutOfRange, ErrorKind::IndexOutOfRange),
        (Fault::NanPosition, ErrorKind::NonFinite),
        (Fault::JointsWithoutWeights, ErrorKind::InvalidValue),
        (Fault::IndexOutOfRange, ErrorKind::IndexOutOfRange),
        (Fault::ShortView, ErrorKind::Truncated),
        (Fault::AnimCountMismatch, ErrorKind::CountMismatch),
        (Fault::TimesNotIncreasing, ErrorKind::InvalidValue),
        (Fault::MissingBuffer, ErrorKind::MissingFile),
    ];
    for (fault, kind) in cases {
        let dir = tempfile::tempdir().unwrap();
        let t = tiny(dir.path(), fault);
        let e = import(&t.path).expect_err("malformed glTF accepted");
        println!("{fault:?}: {e}");
        assert_eq!(e.kind, kind, "{fault:?}: {e}");
        let want_acc = match fault {
            Fault::JointOutOfRange | Fault::JointsWithoutWeights => Some(t.prim0_joints),
            Fault::NanPosition => Some(t.prim1_pos),
            Fault::IndexOutOfRange | Fault::ShortView => Some(t.indices),
            Fault::AnimCountMismatch => Some(t.anim_out),
            Fault::TimesNotIncreasing => Some(t.times),
            _ => None,
        };
        if let Some(a) = want_acc {
            assert_eq!(e.location, Location::Accessor(a), "{fault:?}: {e}");
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let e = import(tiny(dir.path(), Fault::NonUniformRoot).path).unwrap_err();
    assert_eq!(
        e.kind,
        ErrorKind::Unsupported,
        "non-uniform root scale: {e}"
    );
    let dir = tempfile::tempdir().unwrap();
    let e = import(dir.path().join("none.glb")).unwrap_err();
    assert_eq!(e.kind, ErrorKind::MissingFile, "{e}");
    let bad = dir.path().join("bad.gltf");
    std::fs::write(&bad, "{ not json").unwrap();
    let e = import(&bad).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Syntax, "{e}");
    let glb = dir.path().join("bad.glb");
    std::fs::write(&glb, b"glTF\x02\x00\x00\x00\xff\xff").unwrap();
    let e = import(&glb).unwrap_err();
    println!("truncated GLB: {e}");
    assert_eq!(
        (e.kind, e.location.clone()),
        (ErrorKind::Truncated, Location::Byte(0)),
        "{e}"
    );
}

#[test]
fn tiny_gltf_centimetre_root_is_baked_and_animated_scale_skips_the_clip() {
    let dir = tempfile::tempdir().unwrap();
    let cm = import_with(
        &tiny(dir.path(), Fault::CentimetreRoot).path,
        &ImportOptions { fps: Some(4.0) },
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let m = import_with(
        &tiny(dir.path(), Fault::None).path,
        &ImportOptions { fps: Some(4.0) },
    )
    .unwrap();
    for (i, (a, b)) in cm.mesh.positions.iter().zip(&m.mesh.positions).enumerate() {
        assert_vec3_close(
            &format!("vertex {i}: centimetre root vs 0.01 × metre root"),
            *a,
            *b * 0.01,
            Tol::abs(1e-5),
        );
    }
    let tx = cm.skeleton.dof_index("A_tx").unwrap();
    let (cf, mf) = (&cm.clips[0].1.frames, &m.clips[0].1.frames);
    assert!(
        (cf[4][tx] - 0.01 * mf[4][tx]).abs() < 1e-7,
        "A_tx {} vs {}",
        cf[4][tx],
        mf[4][tx]
    );
    let (dp, dr) = fk_vs_direct(&cm);
    println!("centimetre root: FK vs direct {dp:.2e} m, {dr:.2e} rad");

    let dir = tempfile::tempdir().unwrap();
    let s = import(tiny(dir.path(), Fault::AnimatedScale).path).unwrap();
    assert!(s.clips.is_empty(), "the scale clip is skipped");
    assert_eq!(s.skipped_clips.len(), 1);
    let e = &s.skipped_clips[0];
    println!("skipped: {e}");
    assert_eq!(e.kind, ErrorKind::Unsupported, "{e}");
    assert!(matches!(e.location, Location::Accessor(_)), "{e}");
}
