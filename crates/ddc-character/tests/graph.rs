//! The embedded graph, Eq. 2 (`eq:vnr`), rings and rigidity on tiny meshes.

mod common;

use common::{cylinder, grid, union};
use ddc_character::deform::{embedded_deformation, euler_to_matrix, Deformation};
use ddc_character::rigidity::{edge_rigidity, node_rigidity, vertex_rigidity, RIGID, SOFT};
use ddc_character::{Adjacency, EmbeddedGraph, GraphParams, Rings};
use ddc_testkit::{assert_vec3s_close, Tol};
use glam::{Mat3, Vec3};
use std::collections::{HashMap, VecDeque};

fn sampled(mesh: &ddc_core::Mesh, k: usize) -> EmbeddedGraph {
    EmbeddedGraph::sample(
        mesh,
        &GraphParams {
            target_nodes: k,
            seed: 7,
        },
    )
    .unwrap()
}

fn assert_weights_sum_to_one(g: &EmbeddedGraph, n: usize) {
    assert_eq!(g.weights.len(), n);
    for i in 0..n {
        let (nodes, ws) = g.weights.row(i);
        assert!(!nodes.is_empty(), "vertex {i} has no node");
        let s: f32 = ws.iter().sum();
        assert!(
            (s - 1.0).abs() < 1e-5,
            "vertex {i}: weights sum to {s} (diff {})",
            s - 1.0
        );
        assert!(
            ws.iter().all(|w| *w > 0.0 && w.is_finite()),
            "vertex {i}: weights {ws:?}"
        );
    }
}

#[test]
fn sampled_graph_weights_sum_to_one_and_blend_neighbours() {
    let mesh = cylinder(0.3, 2.0, 16, 21);
    let g = sampled(&mesh, 20);
    assert_eq!(g.node_count(), 20);
    assert_weights_sum_to_one(&g, mesh.vertex_count());
    assert!(!g.edges.is_empty());
    assert!(g.radius.iter().all(|r| *r > 0.0), "radii {:?}", g.radius);
    let multi = (0..mesh.vertex_count())
        .filter(|&i| g.weights.row(i).0.len() > 1)
        .count();
    println!(
        "20 nodes on {} vertices: {} edges, {multi} vertices blend ≥ 2 nodes",
        mesh.vertex_count(),
        g.edges.len()
    );
    assert!(
        multi > mesh.vertex_count() / 2,
        "only {multi} vertices blend several nodes"
    );
    // Every node sits on its snapped vertex, and sampling is deterministic.
    for (k, &v) in g.node_vertex.iter().enumerate() {
        assert_eq!(g.positions[k], mesh.positions[v as usize], "node {k}");
    }
    assert_eq!(g, sampled(&mesh, 20));
}

#[test]
fn every_connected_component_gets_a_node() {
    let big = grid(12, 12, 0.1);
    let mut small = grid(2, 2, 0.1);
    small
        .positions
        .iter_mut()
        .for_each(|p| *p += Vec3::new(5.0, 0.0, 0.0));
    let mesh = union(&big, &small);
    let g = sampled(&mesh, 10);
    let n_big = big.vertex_count() as u32;
    let on_small = g.node_vertex.iter().filter(|&&v| v >= n_big).count();
    assert!(on_small >= 1, "no node on the small component");
    assert!(g.node_vertex.iter().filter(|&&v| v < n_big).count() >= 8);
    assert_weights_sum_to_one(&g, mesh.vertex_count());
    // No vertex is weighted by a node on the other component, nor any edge crosses.
    for i in 0..mesh.vertex_count() {
        for &k in g.weights.row(i).0 {
            let same = (g.node_vertex[k as usize] >= n_big) == (i as u32 >= n_big);
            assert!(
                same,
                "vertex {i} weighted by node {k} of the other component"
            );
        }
    }
    for &(a, b) in &g.edges {
        assert_eq!(
            g.node_vertex[a as usize] >= n_big,
            g.node_vertex[b as usize] >= n_big
        );
    }
}

#[test]
fn graph_from_nodes_snaps_to_the_nearest_vertex() {
    let mesh = grid(10, 10, 0.1);
    let nodes = [
        Vec3::new(0.01, 0.02, 0.0),
        Vec3::new(0.46, 0.0, 0.44),
        Vec3::new(0.9, 0.1, 0.9),
    ];
    let g = EmbeddedGraph::from_nodes(&mesh, &nodes, &[(0, 1), (1, 2)]).unwrap();
    assert_eq!(g.node_vertex, vec![0, 45, 99]);
    assert_eq!(g.edges, vec![(0, 1), (1, 2)]);
    assert_eq!(g.neighbors.neighbors(1), &[0, 2]);
    assert_weights_sum_to_one(&g, mesh.vertex_count());
    assert!(EmbeddedGraph::from_nodes(&mesh, &nodes, &[(0, 5)]).is_err());
    assert!(EmbeddedGraph::from_nodes(&mesh, &[Vec3::NAN], &[]).is_err());
}

#[test]
fn zero_graph_parameters_leave_the_mesh_unchanged() {
    let mesh = cylinder(0.3, 2.0, 16, 21);
    let g = sampled(&mesh, 15);
    let zero = vec![Vec3::ZERO; g.node_count()];
    let d = Deformation {
        rotations: &zero,
        translations: &zero,
        displacements: &[],
    };
    let y = embedded_deformation(&mesh.positions, &g, &d).unwrap();
    assert_vec3s_close("zero deformation", &y, &mesh.positions, Tol::abs(1e-6));
    let disp: Vec<Vec3> = (0..mesh.vertex_count())
        .map(|i| Vec3::splat(i as f32 * 1e-3))
        .collect();
    let d = Deformation {
        displacements: &disp,
        ..d
    };
    let y = embedded_deformation(&mesh.positions, &g, &d).unwrap();
    let want: Vec<Vec3> = mesh
        .positions
        .iter()
        .zip(&disp)
        .map(|(p, d)| *p + *d)
        .collect();
    assert_vec3s_close("displacements only", &y, &want, Tol::abs(1e-6));
}

#[test]
fn one_rigid_transform_on_all_nodes_moves_the_mesh_rigidly() {
    let mesh = cylinder(0.3, 2.0, 16, 21);
    let g = sampled(&mesh, 15);
    // Node k rotated by R about g_k and moved by t_k = R g_k + c − g_k gives v ↦ R v + c.
    let a = Vec3::new(0.4, -0.9, 1.3);
    let r = euler_to_matrix(a);
    let c = Vec3::new(0.2, -0.1, 0.5);
    let rots = vec![a; g.node_count()];
    let trans: Vec<Vec3> = g.positions.iter().map(|&gk| r * gk + c - gk).collect();
    let d = Deformation {
        rotations: &rots,
        translations: &trans,
        displacements: &[],
    };
    let y = embedded_deformation(&mesh.positions, &g, &d).unwrap();
    let want: Vec<Vec3> = mesh.positions.iter().map(|&v| r * v + c).collect();
    assert_vec3s_close("rigid graph motion", &y, &want, Tol::abs(1e-5));
}

#[test]
fn euler_order_is_rz_ry_rx() {
    let a = Vec3::new(0.3, -0.5, 1.1);
    let (cx, sx, cy, sy, cz, sz) = (
        a.x.cos(),
        a.x.sin(),
        a.y.cos(),
        a.y.sin(),
        a.z.cos(),
        a.z.sin(),
    );
    let rx = Mat3::from_cols_array(&[1.0, 0.0, 0.0, 0.0, cx, sx, 0.0, -sx, cx]);
    let ry = Mat3::from_cols_array(&[cy, 0.0, -sy, 0.0, 1.0, 0.0, sy, 0.0, cy]);
    let rz = Mat3::from_cols_array(&[cz, sz, 0.0, -sz, cz, 0.0, 0.0, 0.0, 1.0]);
    let want = rz * ry * rx;
    let got = euler_to_matrix(a);
    assert!(got.abs_diff_eq(want, 1e-6), "got {got:?}, want {want:?}");
}

/// Hop distances from k by a plain BFS over edge lists.
fn bfs_hops(lists: &[Vec<u32>], k: usize) -> HashMap<u32, u32> {
    let mut hops = HashMap::from([(k as u32, 0)]);
    let mut q = VecDeque::from([k as u32]);
    while let Some(v) = q.pop_front() {
        let h = hops[&v];
        for &u in &lists[v as usize] {
            hops.entry(u).or_insert_with(|| {
                q.push_back(u);
                h + 1
            });
        }
    }
    hops
}

fn check_rings_against_bfs(lists: &[Vec<u32>], r: u32) {
    let rings = Rings::new(&Adjacency::from_lists(lists).unwrap(), r).unwrap();
    for k in 0..lists.len() {
        let mut want: Vec<(u32, u32)> = bfs_hops(lists, k)
            .into_iter()
            .filter(|&(_, h)| h < r)
            .map(|(l, h)| (l, r - h))
            .collect();
        want.sort_unstable();
        let total: u32 = want.iter().map(|e| e.1).sum();
        let (nb, ring, w) = rings.row(k);
        let got: Vec<(u32, u32)> = nb.iter().copied().zip(ring.iter().copied()).collect();
        assert_eq!(got, want, "R={r}, node {k}");
        for (j, (&wj, &(_, rv))) in w.iter().zip(&want).enumerate() {
            let e = rv as f32 / total as f32;
            assert!(
                (wj - e).abs() < 1e-6,
                "R={r}, node {k}, entry {j}: a={wj}, want {e}"
            );
        }
    }
}

#[test]
fn rings_on_path_and_grid_match_naive_bfs() {
    let path: Vec<Vec<u32>> = (0..7u32)
        .map(|i| {
            [i.checked_sub(1), (i < 6).then_some(i + 1)]
                .into_iter()
                .flatten()
                .collect()
        })
        .collect();
    let mesh = grid(5, 4, 1.0);
    let grid_lists = mesh.adjacency();
    for r in 1..=4 {
        check_rings_against_bfs(&path, r);
        check_rings_against_bfs(&grid_lists, r);
    }
    // Path node 3 with R=3: {1:1, 2:2, 3:3, 4:2, 5:1} / 9.
    let rings = Rings::new(&Adjacency::from_lists(&path).unwrap(), 3).unwrap();
    assert_eq!(rings.row(3).0, &[1, 2, 3, 4, 5]);
    assert_eq!(rings.row(3).1, &[1, 2, 3, 2, 1]);
    assert!(Rings::new(&Adjacency::from_lists(&path).unwrap(), 0).is_err());
}

#[test]
fn rigidity_follows_labels_and_averages_on_nodes() {
    let mesh = grid(10, 10, 0.1);
    // Left half skin (14), right half skirt (12).
    let labels: Vec<u8> = mesh
        .positions
        .iter()
        .map(|p| if p.x < 0.45 { 14 } else { 12 })
        .collect();
    let s = vertex_rigidity(Some(&labels), mesh.vertex_count()).unwrap();
    assert_eq!(s[0], RIGID);
    assert_eq!(s[9], SOFT);
    assert!(vertex_rigidity(Some(&[21]), 1).is_err());
    assert!(vertex_rigidity(Some(&labels[1..]), mesh.vertex_count()).is_err());
    let nodes = [Vec3::new(0.0, 0.0, 0.45), Vec3::new(0.9, 0.0, 0.45)];
    let g = EmbeddedGraph::from_nodes(&mesh, &nodes, &[(0, 1)]).unwrap();
    let nr = node_rigidity(&g, &s).unwrap();
    let er = edge_rigidity(&g, &s).unwrap();
    println!("node rigidity {nr:?}, edge {er:?}");
    assert!(
        nr[0] > nr[1],
        "skin node {} should be stiffer than skirt node {}",
        nr[0],
        nr[1]
    );
    assert!(er[0] < nr[0] && er[0] > nr[1]);
    assert_eq!(vertex_rigidity(None, 3).unwrap(), vec![1.0; 3]);
}

#[test]
fn hand_edited_graphs_are_rejected_not_indexed() {
    let mesh = grid(6, 6, 0.1);
    let g = sampled(&mesh, 4);
    let zero = vec![Vec3::ZERO; g.node_count()];
    let d = Deformation {
        rotations: &zero,
        translations: &zero,
        displacements: &[],
    };
    let mut bad = g.clone();
    bad.weights.nodes[0] = 99;
    assert!(embedded_deformation(&mesh.positions, &bad, &d).is_err());
    let mut bad = g.clone();
    bad.weights.offsets.pop();
    assert!(embedded_deformation(&mesh.positions, &bad, &d).is_err());
    let mut bad = g.clone();
    bad.neighbors.indices.push(0);
    assert!(bad.validate().is_err());
    assert!(node_rigidity(&bad, &vec![1.0; mesh.vertex_count()]).is_err());
    let mut bad = g;
    bad.node_vertex[0] = 1000;
    assert!(bad.validate().is_err());
}
