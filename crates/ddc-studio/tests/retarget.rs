//! Retargeting the CMU walk (cgspeed BVH) onto the studio skeleton: the feet stay on the floor
//! and a stance foot does not slide.

use ddc_character::kinematics::global_transforms;
use ddc_character::retarget::{retarget, Contact, RetargetOptions, SourceClip};
use ddc_formats::bvh;
use ddc_studio::rig::{build_rig, landmarks};
use glam::Vec3;
use std::path::PathBuf;

fn cmu_walk() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data/cmu_mocap_bvh/cmu_12_01_walk.bvh")
}

/// Sole points per foot, world, per frame: heel (follows the ankle), ball and tip (follow the
/// toe): `[F][2 feet][3 points]`.
fn sole_points(frames: &[Vec<f32>]) -> Vec<[[Vec3; 3]; 2]> {
    let rig = build_rig();
    let skel = &rig.skeleton;
    let l = landmarks();
    let rest = global_transforms(skel, &vec![0.0; skel.dofs.len()]).unwrap();
    let feet: Vec<(usize, usize, f32)> = [("Left", 1.0f32), ("Right", -1.0)]
        .iter()
        .map(|&(side, m)| {
            let a = rig.bones[rig.bone(&format!("{side}Ankle")).unwrap()].joint;
            let t = rig.bones[rig.bone(&format!("{side}Toe")).unwrap()].joint;
            (a, t, m)
        })
        .collect();
    frames
        .iter()
        .map(|dofs| {
            let g = global_transforms(skel, dofs).unwrap();
            let mut out = [[Vec3::ZERO; 3]; 2];
            for (f, &(a, t, m)) in feet.iter().enumerate() {
                let on = |j: usize, p: Vec3| {
                    let p = Vec3::new(p.x * m, 0.0, p.z);
                    g[j].transform_point3(rest[j].inverse().transform_point3(p))
                };
                out[f] = [on(a, l.ankle), on(t, l.toe), on(t, l.toe_tip)];
            }
            out
        })
        .collect()
}

/// `(worst lower-foot height (frame, m), worst stance slide (first frame, m), root travel m)`.
fn foot_figures(frames: &[Vec<f32>], label: &str) -> ((usize, f32), (usize, f32), f32) {
    let soles = sole_points(frames);
    let low =
        |f: &[[Vec3; 3]; 2], foot: usize| f[foot].iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let mut worst = (0usize, 0.0f32);
    for (i, f) in soles.iter().enumerate() {
        let h = low(f, 0).min(low(f, 1));
        if h.abs() > worst.1.abs() {
            worst = (i, h);
        }
    }
    // Stance phases: runs of frames where a foot is the lower one; slide = horizontal travel
    // of its contact point (the sole point lowest in the previous frame) over the phase.
    let mut slide_worst = (0usize, 0.0f32);
    for foot in 0..2 {
        let mut run: Vec<usize> = Vec::new();
        for i in 0..=soles.len() {
            let stance = i < soles.len() && low(&soles[i], foot) <= low(&soles[i], 1 - foot);
            if stance {
                run.push(i);
                continue;
            }
            let mut slide = 0.0f32;
            for w in run.windows(2) {
                let f0 = &soles[w[0]][foot];
                let k = (0..3)
                    .min_by(|&a, &b| f0[a].y.total_cmp(&f0[b].y))
                    .unwrap_or(0);
                let (p0, p1) = (f0[k], soles[w[1]][foot][k]);
                slide += Vec3::new(p1.x - p0.x, 0.0, p1.z - p0.z).length();
            }
            if let Some(&first) = run.first() {
                if slide > slide_worst.1 {
                    slide_worst = (first, slide);
                }
            }
            run.clear();
        }
    }
    let rig = build_rig();
    let root = rig.bones[rig.bone("Root").unwrap()].joint;
    let g0 = global_transforms(&rig.skeleton, &frames[0]).unwrap();
    let g1 = global_transforms(&rig.skeleton, frames.last().unwrap()).unwrap();
    let d = Vec3::from(g1[root].translation) - Vec3::from(g0[root].translation);
    let travel = Vec3::new(d.x, 0.0, d.z).length();
    println!(
        "{label}: lower foot height worst {:+.2} cm (frame {}); stance-foot slide worst {:.2} cm (step starting at frame {}); root travel {:.2} m over {} frames",
        worst.1 * 100.0, worst.0, slide_worst.1 * 100.0, slide_worst.0, travel, frames.len()
    );
    (worst, slide_worst, travel)
}

#[test]
fn cmu_walk_on_studio_skeleton_keeps_feet_on_the_floor_without_sliding() {
    let path = cmu_walk();
    let clip = bvh::read_bvh(&path, bvh::CMU_CGSPEED_M_PER_UNIT).unwrap();
    let source = SourceClip::from_bvh(&path.display().to_string(), &clip).unwrap();
    let l = landmarks();
    let mut contacts = Vec::new();
    for (side, m) in [("Left", 1.0f32), ("Right", -1.0)] {
        for (bone, p) in [("Ankle", l.ankle), ("Toe", l.toe), ("Toe", l.toe_tip)] {
            contacts.push(Contact {
                bone: format!("{side}{bone}"),
                point: Vec3::new(p.x * m, 0.0, p.z),
            });
        }
    }
    let options = RetargetOptions {
        fps: Some(30.0),
        centre: true,
        feet: true,
        contacts,
        ..Default::default()
    };
    let rig = build_rig();
    let out = retarget(&source, &rig.skeleton, &options).unwrap();
    let r = &out.report;
    println!(
        "map {}; scale {:.4}; rotation error mean {:.4} max {:.4} rad; unmapped source {:?}; undriven target {:?}; clamped {:?}",
        r.map, r.scale, r.rotation_error_mean, r.rotation_error_max, r.unmapped_source, r.undriven_target, r.clamped
    );
    let (height, slide, travel) = foot_figures(&out.motion.frames, "with ground contact");
    let plain = retarget(
        &source,
        &rig.skeleton,
        &RetargetOptions {
            feet: false,
            ..options.clone()
        },
    )
    .unwrap();
    foot_figures(
        &plain.motion.frames,
        "without ground contact (rotations, scaled root, floor plane only)",
    );
    // The source root's travel, scaled: the walk must still go as far (within 15 %).
    let src = &source.frames;
    let hips = source.names.iter().position(|n| n == "Hips").unwrap();
    let d = src.last().unwrap()[hips].position - src[0][hips].position;
    let want = Vec3::new(d.x, 0.0, d.z).length() * r.scale;
    assert!(
        height.1.abs() <= 0.02,
        "frame {}: lower foot at {} m",
        height.0,
        height.1
    );
    assert!(
        slide.1 <= 0.03,
        "step from frame {}: stance foot slid {} m",
        slide.0,
        slide.1
    );
    assert!(
        (travel - want).abs() <= 0.15 * want,
        "root travel {travel} m, scaled source {want} m"
    );
    assert!(
        r.unmapped_source.is_empty() && r.undriven_target.is_empty(),
        "{r:?}"
    );
}
