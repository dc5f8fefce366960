//! A character written by `ddc_formats::skeletool::write_character`, loaded back with
//! `Character::load` and posed by its own rest pose, reproduces the template.

mod common;

use common::{cylinder, dof, joint, twist_rig};
use ddc_character::{Character, CharacterError, LoadOptions, Skinning};
use ddc_core::{JointKind, Motion};
use ddc_formats::obj::{write_obj_scaled, SKELETOOL_OBJ_SCALE};
use ddc_formats::skeletool::{write_character, CharacterFiles};
use ddc_testkit::{assert_vec3s_close, Tol};
use glam::Vec3;

#[test]
fn written_character_posed_at_its_rest_pose_reproduces_the_template() {
    let mesh = cylinder(0.3, 2.0, 16, 21);
    let (mut skeleton, skin) = twist_rig(&mesh, 2.0);
    // Put a prismatic root translation (DOF in metres, weight 1) in front of the chain so the
    // writer's millimetre conversion of offsets and prismatic weights is exercised too.
    skeleton.joints.insert(
        0,
        joint(
            "root_tx",
            JointKind::Prismatic,
            None,
            Vec3::new(0.0, 0.1, 0.0),
            Vec3::X,
        ),
    );
    for jt in skeleton.joints.iter_mut().skip(1) {
        jt.parent = Some(jt.parent.map_or(0, |p| p + 1));
    }
    for d in &mut skeleton.dofs {
        d.joints.iter_mut().for_each(|e| e.0 += 1);
    }
    skeleton.dofs.insert(0, dof("root_tx", &[(0, 1.0)]));
    let rest = vec![0.2, 0.5, -0.3];
    let labels: Vec<u8> = mesh
        .positions
        .iter()
        .map(|p| if p.y > 1.0 { 12 } else { 14 })
        .collect();
    let files = CharacterFiles {
        skeleton,
        mesh: mesh.clone(),
        skin,
        pose: Some(Motion {
            fps: 25.0,
            frame_ids: vec![0],
            frames: vec![rest.clone()],
            dof_names: vec![],
        }),
        segmentation: Some(labels),
        ..Default::default()
    };
    let dir = tempfile::tempdir().unwrap();
    write_character(dir.path(), "actor", &files).unwrap();
    let c = Character::load(dir.path().join("actor.character")).unwrap();
    assert_vec3s_close(
        "template read back",
        &c.mesh.positions,
        &mesh.positions,
        Tol::abs(1e-5),
    );
    assert_eq!(c.rest_pose.len(), 3);
    for (d, (a, b)) in c.rest_pose.iter().zip(&rest).enumerate() {
        assert!((a - b).abs() < 1e-5, "rest dof {d}: {a} vs {b}");
    }
    for m in [Skinning::Dqs, Skinning::Lbs] {
        let v = c.pose(&c.rest_pose, m).unwrap();
        assert_vec3s_close(
            &format!("{m:?} rest pose"),
            &v,
            &c.mesh.positions,
            Tol::abs(1e-5),
        );
    }
    assert!(
        c.rigidity.iter().any(|s| *s < 0.5),
        "skirt labels should give soft vertices"
    );
    assert_eq!(
        c.graph.node_count(),
        c.vertex_count() / 10,
        "default node count"
    );
    // A graph OBJ in millimetres beside it: its vertices become the nodes.
    let coarse = cylinder(0.3, 2.0, 6, 5);
    let graph_path = dir.path().join("actor_graph.obj");
    write_obj_scaled(&graph_path, &coarse, SKELETOOL_OBJ_SCALE).unwrap();
    let options = LoadOptions {
        graph_obj: Some(graph_path),
        graph_params: None,
    };
    let cg = Character::load_with(dir.path().join("actor.character"), &options).unwrap();
    assert_eq!(cg.graph.node_count(), coarse.vertex_count());
    assert_eq!(cg.graph.edges, coarse.edges());
    assert_vec3s_close(
        "graph nodes read back",
        &cg.graph.positions,
        &coarse.positions,
        Tol::abs(1e-5),
    );
    let (nodes, _) = cg.pose_nodes(&cg.rest_pose, Skinning::Dqs).unwrap();
    assert_vec3s_close(
        "rest-posed nodes",
        &nodes,
        &cg.graph.positions,
        Tol::abs(1e-5),
    );
    // Posing away from rest moves it, and an unknown extension is a typed error.
    let moved = c.pose(&[0.2, 1.5, 0.7], Skinning::Dqs).unwrap();
    assert!(moved
        .iter()
        .zip(&c.mesh.positions)
        .any(|(a, b)| a.distance(*b) > 0.1));
    let bad = Character::load_with(dir.path().join("actor.skin"), &LoadOptions::default());
    assert!(matches!(bad, Err(CharacterError::UnsupportedFile(_))));
    assert!(Character::load(dir.path().join("missing.character")).is_err());
}
