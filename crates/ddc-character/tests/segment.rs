//! Segmentation from skin-bone names (`ddc_character::segment`) on the two shared glTF rigs,
//! whose names no built-in rig table knows (greenman: `hip-L`, `leg-R`, `hand-L`, `body-up`, its head moving with the chest;
//! RiggedFigure: `leg_joint_L_2`, `arm_joint_R_1`, `neck_joint_1`), and on a name-table rig.

use ddc_character::segment::{segment_from_bones, BodyPart, BoneLabel, LabelSource};
use ddc_formats::gltf_import::import;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data")
        .join(rel)
}

/// Per part: the vertex count and the mean position of its vertices.
fn parts(labels: &[u8], positions: &[glam::Vec3]) -> BTreeMap<u8, (usize, glam::Vec3)> {
    let mut m: BTreeMap<u8, (usize, glam::Vec3)> = BTreeMap::new();
    for (l, p) in labels.iter().zip(positions) {
        let e = m.entry(*l).or_insert((0, glam::Vec3::ZERO));
        e.0 += 1;
        e.1 += *p;
    }
    for e in m.values_mut() {
        e.1 /= e.0 as f32;
    }
    m
}

#[test]
fn both_shared_rigs_get_torso_arms_and_legs_on_the_right_sides_and_a_head_bones_head() {
    // greenman's head is its body (one block; its raised hands reach above it): no head.
    for (file, head) in [
        ("greenman/greenman.glb", false),
        ("rigged_figure/RiggedFigure.glb", true),
    ] {
        let g = import(asset(file)).unwrap();
        let seg = segment_from_bones(&g.mesh, &g.skeleton, &g.skin, &BTreeMap::new()).unwrap();
        assert_eq!(seg.labels.len(), g.mesh.vertex_count(), "{file}");
        for b in &seg.bones {
            println!(
                "{file}: {:>16} → {:>9} ({:?})",
                b.bone,
                b.part.map_or("-", |p| p.name()),
                b.source
            );
        }
        let by = parts(&seg.labels, &g.mesh.positions);
        println!("{file}: {:?}", seg.histogram());
        let need = [
            BodyPart::Torso,
            BodyPart::LeftArm,
            BodyPart::RightArm,
            BodyPart::LeftLeg,
            BodyPart::RightLeg,
        ];
        for p in need {
            assert!(
                by.get(&p.label()).is_some_and(|(n, _)| *n > 0),
                "{file}: no vertex labelled {}",
                p.name()
            );
        }
        let y = |p: BodyPart| by[&p.label()].1.y;
        let x = |p: BodyPart| by[&p.label()].1.x;
        assert_eq!(
            by.contains_key(&BodyPart::Head.label()),
            head,
            "{file}: head"
        );
        if head {
            assert!(
                y(BodyPart::Head) > y(BodyPart::Torso),
                "{file}: head below the torso"
            );
        }
        assert!(
            y(BodyPart::Torso) > y(BodyPart::LeftLeg),
            "{file}: legs above the torso"
        );
        // The character's left is +x: the left limbs' vertices lie on the +x side.
        assert!(
            x(BodyPart::LeftArm) > x(BodyPart::RightArm),
            "{file}: arms swapped"
        );
        assert!(
            x(BodyPart::LeftLeg) > x(BodyPart::RightLeg),
            "{file}: legs swapped"
        );
        assert!(
            seg.bones.iter().all(|b| b.source != LabelSource::Default),
            "{file}: a bone fell back to the default"
        );
    }
}

#[test]
fn overrides_win_and_an_unknown_bone_in_them_is_an_error_naming_it() {
    let g = import(asset("greenman/greenman.glb")).unwrap();
    let overrides = BTreeMap::from([
        ("leg-L".to_string(), BoneLabel::Label(12)),
        ("body-up".to_string(), BoneLabel::Part(BodyPart::Head)),
    ]);
    let seg = segment_from_bones(&g.mesh, &g.skeleton, &g.skin, &overrides).unwrap();
    let bone = |n: &str| seg.bones.iter().find(|b| b.bone == n).unwrap();
    assert_eq!(
        (bone("leg-L").label, bone("leg-L").source),
        (12, LabelSource::Override)
    );
    assert_eq!(bone("body-up").part, Some(BodyPart::Head));
    let bad = BTreeMap::from([("tail".to_string(), BoneLabel::Part(BodyPart::Torso))]);
    let e = segment_from_bones(&g.mesh, &g.skeleton, &g.skin, &bad).unwrap_err();
    assert!(e.to_string().contains("tail"), "{e}");
}
