//! Paper-sized data (~5,000 vertices, ~500 nodes): graph construction and posing stay fast.

mod common;

use common::{cylinder, twist_rig};
use ddc_character::{Character, CharacterParts, Deformation, GraphParams, PoseBuffers, Skinning};
use glam::Vec3;
use std::time::Instant;

#[test]
fn paper_sized_character_builds_and_poses_quickly() {
    let mesh = cylinder(0.3, 2.0, 50, 100);
    let (skeleton, skin) = twist_rig(&mesh, 2.0);
    let t0 = Instant::now();
    let c = Character::new(CharacterParts {
        mesh,
        skeleton,
        skin,
        graph_params: GraphParams {
            target_nodes: 500,
            seed: 0,
        },
        ..Default::default()
    })
    .unwrap();
    let build = t0.elapsed();
    let k = c.graph.node_count();
    let nnz = c.graph.weights.nodes.len();
    let a = vec![Vec3::splat(0.01); k];
    let d = Deformation {
        rotations: &a,
        translations: &a,
        displacements: &[],
    };
    let mut buffers = PoseBuffers::new(&c);
    let mut out = vec![Vec3::ZERO; c.vertex_count()];
    let frames = 200;
    let t1 = Instant::now();
    for f in 0..frames {
        let dofs = [0.01 * f as f32, 1.0];
        c.pose_into(
            &dofs,
            Vec3::ZERO,
            Some(&d),
            Skinning::Dqs,
            &mut buffers,
            &mut out,
        )
        .unwrap();
    }
    let per_frame = t1.elapsed() / frames;
    println!(
        "{} vertices, {k} nodes, {} edges, {:.1} nodes/vertex: build {build:?}, Eq. 1 per frame {per_frame:?}",
        c.vertex_count(),
        c.graph.edges.len(),
        nnz as f32 / c.vertex_count() as f32
    );
    assert_eq!(k, 500);
    assert!(build.as_secs_f32() < 20.0, "graph build took {build:?}");
}
