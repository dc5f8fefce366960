//! Smooth skinning weights: inverse-distance falloff to the bone segments a vertex's part may
//! use, at most six influences, dominant first. The skirt gets a pelvis-to-thigh blend, as
//! automatic riggers give loose garments (this is the "pure skinning" baseline the cloth
//! simulation departs from).

use crate::body::{Template, HEM_Y, WAIST_Y};
use crate::rig::Rig;
use crate::tube::Part;
use ddc_core::Skin;
use glam::Vec3;

fn seg_dist(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

/// The bones a part's vertices may follow.
fn allowed(rig: &Rig, part: Part, p: Vec3) -> Vec<usize> {
    let names: &[&str] = match part {
        Part::Trunk if p.y > 1.50 => &["Neck", "Head"],
        Part::Trunk if p.y > 1.12 => &[
            "Spine2",
            "Spine3",
            "Neck",
            "LeftClavicle",
            "RightClavicle",
            "LeftShoulder",
            "RightShoulder",
        ],
        Part::Trunk => &["Root", "Spine1", "Spine2", "LeftHip", "RightHip"],
        Part::ArmL => &[
            "Spine3",
            "LeftClavicle",
            "LeftShoulder",
            "LeftElbow",
            "LeftWrist",
        ],
        Part::ArmR => &[
            "Spine3",
            "RightClavicle",
            "RightShoulder",
            "RightElbow",
            "RightWrist",
        ],
        Part::LegL => &["Root", "LeftHip", "LeftKnee", "LeftAnkle", "LeftToe"],
        Part::LegR => &["Root", "RightHip", "RightKnee", "RightAnkle", "RightToe"],
        Part::Skirt => &["Root", "LeftHip", "RightHip"],
    };
    names.iter().filter_map(|n| rig.bone(n)).collect()
}

/// Sorts, truncates to 6, drops tiny weights and normalises.
fn finish(mut w: Vec<(u16, f32)>) -> Vec<(u16, f32)> {
    w.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    w.truncate(6);
    let total: f32 = w.iter().map(|x| x.1).sum();
    w.retain(|x| x.1 >= 0.01 * total);
    let total: f32 = w.iter().map(|x| x.1).sum::<f32>().max(1e-12);
    w.iter().map(|&(b, x)| (b, x / total)).collect()
}

/// Skin weights of the template over the rig's bones.
pub fn skin_template(t: &Template, rig: &Rig) -> Skin {
    let influences = t
        .positions
        .iter()
        .zip(&t.vertex_part)
        .map(|(&p, &part)| {
            if part == Part::Skirt {
                return finish(skirt_weights(rig, p));
            }
            let w = allowed(rig, part, p)
                .into_iter()
                .map(|b| {
                    let bone = &rig.bones[b];
                    let d = seg_dist(p, bone.start, bone.end).max(0.01);
                    (b as u16, 1.0 / (d * d * d * d))
                })
                .collect();
            finish(w)
        })
        .collect();
    Skin {
        bones: rig.bones.iter().map(|b| b.name.clone()).collect(),
        bone_joints: rig.bones.iter().map(|b| b.joint).collect(),
        influences,
        inverse_bind: Vec::new(),
    }
}

fn skirt_weights(rig: &Rig, p: Vec3) -> Vec<(u16, f32)> {
    let s = ((WAIST_Y - p.y) / (WAIST_Y - HEM_Y)).clamp(0.0, 1.0);
    let legs = 0.7 * s;
    let left = 1.0 / (1.0 + (-p.x / 0.06).exp());
    let mut w = Vec::new();
    if let Some(b) = rig.bone("Root") {
        w.push((b as u16, 1.0 - legs));
    }
    if let Some(b) = rig.bone("LeftHip") {
        w.push((b as u16, legs * left));
    }
    if let Some(b) = rig.bone("RightHip") {
        w.push((b as u16, legs * (1.0 - left)));
    }
    w
}
