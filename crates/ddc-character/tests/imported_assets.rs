//! Imported real assets posed through this crate's forward kinematics and skinning: glTF
//! characters by their own clips, the CMU walk from BVH.

use ddc_character::kinematics::global_transforms;
use ddc_character::{Character, Skinning};
use ddc_formats::bvh::{read_bvh, CMU_CGSPEED_M_PER_UNIT};
use ddc_formats::gltf_import::{import, node_globals, GltfCharacter};
use glam::{Mat4, Quat, Vec3};
use std::path::{Path, PathBuf};

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data")
        .join(rel)
}

/// The nearest ancestor of each skin joint node that is itself a skin joint.
fn parent_joint_nodes(c: &GltfCharacter) -> Vec<Option<usize>> {
    c.joint_nodes
        .iter()
        .map(|&n| {
            let mut p = c.nodes[n].parent;
            while let Some(q) = p {
                if c.joint_nodes.contains(&q) {
                    return Some(q);
                }
                p = c.nodes[q].parent;
            }
            None
        })
        .collect()
}

/// Max over clips, frames and bones of |bone length − rest bone length|, with FK positions,
/// for bones whose node translation no clip animates (no `<bone>_tx` DOF): their length must
/// stay constant. Bones the file itself stretches (greenman's free-floating hands) are listed
/// with their length range instead; `fk_vs_direct` shows they follow the file exactly.
fn bone_length_deviation(c: &GltfCharacter) -> (f32, String) {
    let parents = parent_joint_nodes(c);
    let pos =
        |g: &[glam::Affine3A], node: usize| Vec3::from(g[c.nodes[node].joint.unwrap()].translation);
    let rest = global_transforms(&c.skeleton, &c.rest.frames[0]).unwrap();
    let mut worst = (0.0f32, String::new());
    let mut stretched = Vec::new();
    for (b, &n) in c.joint_nodes.iter().enumerate() {
        let Some(p) = parents[b] else { continue };
        let animated = c
            .skeleton
            .dof_index(&format!("{}_tx", c.skin.bones[b]))
            .is_some();
        let l0 = (pos(&rest, n) - pos(&rest, p)).length();
        let (mut lo, mut hi) = (l0, l0);
        for (name, m) in &c.clips {
            for (f, dofs) in m.frames.iter().enumerate() {
                let g = global_transforms(&c.skeleton, dofs).unwrap();
                let l = (pos(&g, n) - pos(&g, p)).length();
                (lo, hi) = (lo.min(l), hi.max(l));
                if !animated && (l - l0).abs() > worst.0 {
                    worst = (
                        (l - l0).abs(),
                        format!("clip {name} frame {f} bone {}", c.nodes[n].name),
                    );
                }
            }
        }
        if animated {
            stretched.push(format!("{} {lo:.3}..{hi:.3} m", c.nodes[n].name));
        }
    }
    let rigid = c.joint_nodes.len() - stretched.len();
    println!("  {rigid} bones without translation DOFs; translation-animated bones: {stretched:?}");
    worst
}

/// Max position (m) and rotation (rad) difference between this crate's FK of the converted
/// skeleton and the glTF hierarchy composed directly from the sampled TRS, at every 5th frame.
fn fk_vs_direct(c: &GltfCharacter) -> (f32, f32) {
    let rot = |m: &Mat4| {
        let (_, r, _) = m.to_scale_rotation_translation();
        r
    };
    let rest_locals: Vec<_> = c.nodes.iter().map(|n| n.rest).collect();
    let rest = node_globals(&c.nodes, &rest_locals);
    let (mut dp, mut dr) = (0.0f32, 0.0f32);
    for (ci, (name, m)) in c.clips.iter().enumerate() {
        for f in (0..m.frame_count()).step_by(5) {
            let g = global_transforms(&c.skeleton, &m.frames[f]).unwrap();
            let direct = node_globals(&c.nodes, &c.clip_node_poses[ci][f]);
            for (n, node) in c.nodes.iter().enumerate() {
                let Some(j) = node.joint else { continue };
                let d = (Vec3::from(g[j].translation) - direct[n].w_axis.truncate()).length();
                let want: Quat = rot(&direct[n]) * rot(&rest[n]).inverse();
                let got = Quat::from_mat3a(&g[j].matrix3);
                let r = 2.0 * (got.inverse() * want).xyz().length().min(1.0).asin();
                assert!(
                    d < 1e-5 && r < 1e-5,
                    "clip {name} frame {f} node {}: {d} m, {r} rad",
                    node.name
                );
                dp = dp.max(d);
                dr = dr.max(r);
            }
        }
    }
    (dp, dr)
}

/// Max distance between the character posed by LBS and Σ w·G_direct(f)·G_direct(rest)⁻¹·v.
fn skinning_vs_direct(path: &Path, c: &GltfCharacter) -> f32 {
    let ch = Character::load(path).unwrap();
    let rest_locals: Vec<_> = c.nodes.iter().map(|n| n.rest).collect();
    let rest = node_globals(&c.nodes, &rest_locals);
    let mut worst = 0.0f32;
    for (ci, (_, m)) in c.clips.iter().enumerate() {
        for f in (0..m.frame_count()).step_by(7) {
            let posed = ch.pose(&m.frames[f], Skinning::Lbs).unwrap();
            let direct = node_globals(&c.nodes, &c.clip_node_poses[ci][f]);
            for (v, infl) in c.skin.influences.iter().enumerate() {
                let mut want = Vec3::ZERO;
                for &(b, w) in infl {
                    let n = c.joint_nodes[b as usize];
                    let rel = direct[n] * rest[n].inverse();
                    want += w * rel.transform_point3(c.mesh.positions[v]);
                }
                worst = worst.max((posed[v] - want).length());
            }
        }
    }
    worst
}

fn check_gltf(rel: &str) {
    let path = asset(rel);
    let c = import(&path).unwrap();
    let frames: usize = c.clips.iter().map(|(_, m)| m.frame_count()).sum();
    let (dev, at) = bone_length_deviation(&c);
    println!(
        "{rel}: {} clips, {frames} frames; max bone-length deviation {dev:.3e} m ({at})",
        c.clips.len()
    );
    assert!(dev < 1e-4, "{rel}: bone length changes by {dev} m at {at}");
    let (dp, dr) = fk_vs_direct(&c);
    println!("{rel}: FK vs direct glTF composition: {dp:.2e} m, {dr:.2e} rad");
    let sk = skinning_vs_direct(&path, &c);
    println!(
        "{rel}: LBS pose vs direct glTF joint transforms: {sk:.2e} m (bind vs rest {:.1e})",
        c.bind_vs_rest
    );
    assert!(sk < 1e-4, "{rel}: skinned vertices off by {sk} m");
}

#[test]
fn greenman_clips_keep_bone_lengths_and_match_gltf() {
    check_gltf("greenman/greenman.glb");
}

#[test]
fn rigged_figure_clip_keeps_bone_lengths_and_matches_gltf() {
    check_gltf("rigged_figure/RiggedFigure.glb");
}

#[test]
fn cmu_walk_feet_stay_near_the_floor_below_the_hips() {
    let clip = read_bvh(
        asset("cmu_mocap_bvh/cmu_12_01_walk.bvh"),
        CMU_CGSPEED_M_PER_UNIT,
    )
    .unwrap();
    let node = |name: &str| clip.node_names.iter().position(|n| n == name).unwrap();
    let hips = clip.joint_of_bvh_node[node("Hips")];
    let feet = ["LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"]
        .map(|n| clip.joint_of_bvh_node[node(n)]);
    let mut lo = [f32::INFINITY; 4];
    let mut hi = [f32::NEG_INFINITY; 4];
    let mut min_hip_clearance = f32::INFINITY;
    for (f, dofs) in clip.motion.frames.iter().enumerate() {
        let g = global_transforms(&clip.skeleton, dofs).unwrap();
        let hip_y = g[hips].translation.y;
        for (k, &j) in feet.iter().enumerate() {
            let y = g[j].translation.y;
            lo[k] = lo[k].min(y);
            hi[k] = hi[k].max(y);
            min_hip_clearance = min_hip_clearance.min(hip_y - y);
            assert!(
                y < hip_y,
                "frame {f}: foot joint {k} at {y} m not below the hips at {hip_y} m"
            );
        }
    }
    let lowest = lo.iter().copied().fold(f32::INFINITY, f32::min);
    for (k, name) in ["LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"]
        .iter()
        .enumerate()
    {
        println!("{name}: height {:.3}..{:.3} m (min {:+.3} m above the lowest foot point {lowest:.3} m)", lo[k], hi[k], lo[k] - lowest);
        assert!(
            (-0.05..=0.20).contains(&(lo[k] - lowest)),
            "{name}: min height {} vs lowest {lowest}",
            lo[k]
        );
        assert!(hi[k] - lowest < 0.5, "{name}: lifted to {} m", hi[k]);
    }
    println!("min hip-above-foot clearance {min_hip_clearance:.3} m");
    assert!(
        min_hip_clearance > 0.4,
        "hips only {min_hip_clearance} m above a foot"
    );
}

/// Regression (`ddc synth --character greenman … --motion cmu_12_01_walk.bvh` failed with
/// "target leg length is 0"): greenman's leg bones start at its hips, so none of its driven
/// joints lies below the mapped root. Such a rig stands on its floor (y = 0): the leg is the
/// root's height above it, and the walk retargets with its root motion scaled by that leg.
#[test]
fn regression_a_rig_whose_legs_start_at_the_hips_retargets_the_cmu_walk() {
    use ddc_character::retarget::{retarget, JointMap, RetargetOptions, SourceClip};
    let bvh = asset("cmu_mocap_bvh/cmu_12_01_walk.bvh");
    let clip = read_bvh(&bvh, CMU_CGSPEED_M_PER_UNIT).unwrap();
    let source = SourceClip::from_bvh("cmu_12_01_walk.bvh", &clip).unwrap();
    let target = import(asset("greenman/greenman.glb")).unwrap();
    let mut map = JointMap {
        origin: "greenman test map".into(),
        ..JointMap::default()
    };
    for (s, t) in [
        ("Hips", "body-low"),
        ("LowerBack", "body-up"),
        ("LeftArm", "hand-L"),
        ("RightArm", "hand-R"),
        ("LeftUpLeg", "hip-L"),
        ("LeftLeg", "leg-L"),
        ("RightUpLeg", "hip-R"),
        ("RightLeg", "leg-R"),
    ] {
        map.entries.insert(s.into(), t.into());
    }
    let options = RetargetOptions {
        map: Some(map),
        ..RetargetOptions::default()
    };
    let r = retarget(&source, &target.skeleton, &options).expect("retargets");
    println!("root-motion scale {}", r.report.scale);
    // greenman's hips stand ~0.37 m above its floor against the CMU subject's ~0.9 m.
    assert!(
        (0.2..0.7).contains(&r.report.scale),
        "scale {}",
        r.report.scale
    );
    assert_eq!(r.motion.frame_count(), clip.motion.frame_count());
}
