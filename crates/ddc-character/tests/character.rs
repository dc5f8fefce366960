//! The assembled Character: rest pose, Eq. 1 (`eq:character`) end to end, allocation-free paths.

mod common;

use common::{cylinder, twist_rig};
use ddc_character::{Character, CharacterParts, Deformation, GraphParams, PoseBuffers, Skinning};
use ddc_testkit::{assert_vec3s_close, Tol};
use glam::{Affine3A, Vec3};

fn character(rest: Vec<f32>) -> Character {
    let mesh = cylinder(0.3, 2.0, 16, 21);
    let (skeleton, skin) = twist_rig(&mesh, 2.0);
    Character::new(CharacterParts {
        mesh,
        skeleton,
        skin,
        rest_pose: rest,
        graph_params: GraphParams {
            target_nodes: 12,
            seed: 1,
        },
        ..Default::default()
    })
    .unwrap()
}

#[test]
fn character_rest_pose_reproduces_the_template() {
    let c = character(vec![0.5, -0.3]);
    for m in [Skinning::Dqs, Skinning::Lbs] {
        let v = c.pose(&c.rest_pose, m).unwrap();
        assert_vec3s_close(
            &format!("{m:?} rest pose"),
            &v,
            &c.mesh.positions,
            Tol::abs(1e-5),
        );
    }
    let (nodes, xf) = c.pose_nodes(&c.rest_pose, Skinning::Dqs).unwrap();
    assert_vec3s_close("rest nodes", &nodes, &c.graph.positions, Tol::abs(1e-5));
    assert!(xf.iter().all(|t| t.abs_diff_eq(Affine3A::IDENTITY, 1e-5)));
}

#[test]
fn eq1_equals_eq2_then_skinning_plus_translation() {
    let c = character(vec![]);
    let k = c.graph.node_count();
    let rots: Vec<Vec3> = (0..k)
        .map(|i| Vec3::new(0.01 * i as f32, -0.02, 0.03))
        .collect();
    let trans: Vec<Vec3> = (0..k)
        .map(|i| Vec3::new(0.0, 0.001 * i as f32, 0.0))
        .collect();
    let disp = vec![Vec3::new(0.001, 0.0, -0.002); c.vertex_count()];
    let d = Deformation {
        rotations: &rots,
        translations: &trans,
        displacements: &disp,
    };
    let dofs = [0.7, 1.1];
    let z = Vec3::new(1.0, 2.0, 3.0);
    let v = c.pose_deformed(&dofs, z, &d, Skinning::Dqs).unwrap();
    let y = ddc_character::embedded_deformation(&c.mesh.positions, &c.graph, &d).unwrap();
    let pose = c.skinning_pose(&dofs).unwrap();
    let mut want =
        ddc_character::skinning::skin_points(&c.skin_weights, &pose, Skinning::Dqs, &y).unwrap();
    want.iter_mut().for_each(|p| *p += z);
    assert_vec3s_close("Eq. 1", &v, &want, Tol::abs(1e-5));
    // The allocation-free path, reusing buffers across frames, agrees.
    let mut buffers = PoseBuffers::new(&c);
    let mut out = vec![Vec3::ZERO; c.vertex_count()];
    for _ in 0..2 {
        c.pose_into(&dofs, z, Some(&d), Skinning::Dqs, &mut buffers, &mut out)
            .unwrap();
        assert_vec3s_close("pose_into", &out, &v, Tol::abs(1e-6));
    }
}

#[test]
fn bad_character_inputs_are_errors() {
    let c = character(vec![]);
    assert!(c.pose(&[0.0; 3], Skinning::Dqs).is_err(), "too many dofs");
    let mut parts = CharacterParts {
        mesh: c.mesh.clone(),
        skeleton: c.skeleton.clone(),
        skin: c.skin.clone(),
        ..Default::default()
    };
    parts.skin.influences.pop();
    assert!(
        Character::new(parts.clone()).is_err(),
        "skin shorter than mesh"
    );
    parts.skin = c.skin.clone();
    parts.segmentation = Some(vec![99; c.vertex_count()]);
    assert!(Character::new(parts).is_err(), "bad label");
    let k = c.graph.node_count();
    let short = vec![Vec3::ZERO; k - 1];
    let ok = vec![Vec3::ZERO; k];
    let d = Deformation {
        rotations: &short,
        translations: &ok,
        displacements: &[],
    };
    assert!(c.pose_deformed(&[], Vec3::ZERO, &d, Skinning::Dqs).is_err());
}
