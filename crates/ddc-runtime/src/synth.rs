//! A procedural character of any size, public for the tests (here and in the crates that compare
//! with the runtime) and the paper-scale benchmark (`ddc bench geometry`): a closed tube
//! (`rings × segments` vertices plus two caps) on an 11-DOF skeleton whose root chain is
//! tx, ty, tz (prismatic), ry, rz, rx (revolute), with a two-joint spine and a leg, a
//! synthetic walk, and small EGNet / DeltaNet plain weights drawn at random (no training, no
//! tensor framework) with the [`Bundle`](crate::Bundle) of the three.

use ddc_character::{Character, CharacterParts, GraphParams};
use ddc_core::rng::SplitMix64;
use ddc_core::{Dof, Joint, JointKind, Mesh, Skeleton, Skin};
use ddc_sagc::{BatchNormWeights, BlockWeights, DenseWeights, LayerWeights, SagcnWeights};
use glam::Vec3;

use crate::Result;

/// Size of a synthetic character.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SynthSpec {
    /// Rings of vertices along the tube (≥ 2).
    pub rings: usize,
    /// Vertices per ring (≥ 3).
    pub segments: usize,
    /// Target embedded-graph nodes K.
    pub nodes: usize,
    /// How the vertices are numbered: `None` ring by ring (every ring's vertices consecutive),
    /// `Some(seed)` in a random order drawn with `seed`, as a template from a file may come
    /// (its order carries no locality that a kernel could count on).
    pub shuffle: Option<u64>,
}

impl SynthSpec {
    /// The paper's scale: 74 × 75 + 2 = 5,552 vertices, ~500 graph nodes.
    pub fn paper() -> Self {
        Self {
            rings: 74,
            segments: 75,
            nodes: 500,
            shuffle: None,
        }
    }

    /// A test character: 8 × 8 + 2 = 66 vertices, 10 nodes.
    pub fn tiny() -> Self {
        Self {
            rings: 8,
            segments: 8,
            nodes: 10,
            shuffle: None,
        }
    }
}

/// DOFs of the synthetic skeleton.
pub const SYNTH_DOFS: usize = 11;

fn joint(name: &str, kind: JointKind, parent: Option<usize>, offset: Vec3, axis: Vec3) -> Joint {
    Joint {
        name: name.into(),
        kind,
        parent,
        offset,
        axis,
        scale: 1.0,
    }
}

fn skeleton() -> Skeleton {
    use JointKind::{Prismatic as P, Revolute as R};
    let up = Vec3::new(0.0, 0.3, 0.0);
    let joints = vec![
        joint("root_tx", P, None, Vec3::new(0.0, 1.0, 0.0), Vec3::X),
        joint("root_ty", P, Some(0), Vec3::ZERO, Vec3::Y),
        joint("root_tz", P, Some(1), Vec3::ZERO, Vec3::Z),
        joint("root_ry", R, Some(2), Vec3::ZERO, Vec3::Y),
        joint("root_rz", R, Some(3), Vec3::ZERO, Vec3::Z),
        joint("root_rx", R, Some(4), Vec3::ZERO, Vec3::X),
        joint("spine1_rx", R, Some(5), Vec3::new(0.0, 0.1, 0.0), Vec3::X),
        joint("spine1_rz", R, Some(6), Vec3::ZERO, Vec3::Z),
        joint("spine2_rx", R, Some(7), up, Vec3::X),
        joint("spine2_rz", R, Some(8), Vec3::ZERO, Vec3::Z),
        joint("leg_rx", R, Some(5), Vec3::new(0.1, -0.2, 0.0), Vec3::X),
    ];
    let dofs = joints
        .iter()
        .enumerate()
        .map(|(j, jt)| Dof {
            name: jt.name.clone(),
            limits: None,
            joints: vec![(j, 1.0)],
        })
        .collect();
    Skeleton {
        joints,
        dofs,
        ..Default::default()
    }
}

/// The tube from y = 0.6 to 1.6, radius 0.15, with its two cap centres last.
fn tube(rings: usize, seg: usize) -> Mesh {
    let r = 0.15f32;
    let mut positions = Vec::with_capacity(rings * seg + 2);
    for k in 0..rings {
        let y = 0.6 + k as f32 / (rings - 1) as f32;
        for s in 0..seg {
            let a = std::f32::consts::TAU * s as f32 / seg as f32;
            positions.push(Vec3::new(r * a.cos(), y, r * a.sin()));
        }
    }
    let bottom = positions.len() as u32;
    positions.push(Vec3::new(0.0, 0.6, 0.0));
    let top = bottom + 1;
    positions.push(Vec3::new(0.0, 1.6, 0.0));
    let id = |k: usize, s: usize| (k * seg + s % seg) as u32;
    let mut faces = Vec::with_capacity(2 * rings * seg);
    for k in 0..rings - 1 {
        for s in 0..seg {
            let (a, b, c, d) = (id(k, s), id(k, s + 1), id(k + 1, s + 1), id(k + 1, s));
            faces.push([a, d, b]);
            faces.push([b, d, c]);
        }
    }
    for s in 0..seg {
        faces.push([bottom, id(0, s), id(0, s + 1)]);
        faces.push([top, id(rings - 1, s + 1), id(rings - 1, s)]);
    }
    Mesh {
        positions,
        faces,
        ..Default::default()
    }
}

/// Renumbers the vertices of `mesh` by a random permutation drawn with `seed` (Fisher–Yates),
/// the faces following.
fn shuffle_vertices(mesh: &mut Mesh, seed: u64) {
    let n = mesh.positions.len();
    let mut rng = SplitMix64::new(seed);
    // order[new] = old
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let mut new_id = vec![0u32; n];
    for (new, &old) in order.iter().enumerate() {
        new_id[old] = new as u32;
    }
    mesh.positions = order.iter().map(|&old| mesh.positions[old]).collect();
    for f in &mut mesh.faces {
        *f = f.map(|v| new_id[v as usize]);
    }
}

fn smoothstep(x: f32) -> f32 {
    let t = x.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The synthetic character of `spec` (graph sampled with seed 1).
pub fn character(spec: SynthSpec) -> Result<Character> {
    if spec.rings < 2 || spec.segments < 3 {
        return Err(crate::RuntimeError::Config(format!(
            "a tube needs ≥ 2 rings of ≥ 3 vertices, got {} × {}",
            spec.rings, spec.segments
        )));
    }
    let mut mesh = tube(spec.rings, spec.segments);
    if let Some(seed) = spec.shuffle {
        shuffle_vertices(&mut mesh, seed);
    }
    let influences = mesh
        .positions
        .iter()
        .map(|p| {
            let s1 = smoothstep((p.y - 1.05) / 0.2);
            let s2 = smoothstep((p.y - 1.35) / 0.2);
            let leg = smoothstep((0.95 - p.y) / 0.3) * if p.x > 0.0 { 1.0 } else { 0.3 };
            vec![(0u16, 1.0), (1u16, 2.0 * s1), (2u16, 3.0 * s2), (3u16, leg)]
        })
        .collect();
    let skin = Skin {
        bones: vec![
            "root".into(),
            "spine1".into(),
            "spine2".into(),
            "leg".into(),
        ],
        bone_joints: vec![5, 7, 9, 10],
        influences,
        inverse_bind: vec![],
    };
    Ok(Character::new(CharacterParts {
        mesh,
        skeleton: skeleton(),
        skin,
        graph_params: GraphParams {
            target_nodes: spec.nodes,
            seed: 1,
        },
        ..Default::default()
    })?)
}

/// A walk of `frames` frames `[T][SYNTH_DOFS]`: the root moves and turns, spine and leg swing.
pub fn walk(frames: usize) -> Vec<Vec<f32>> {
    (0..frames)
        .map(|i| {
            let s = i as f32 * 0.2;
            vec![
                0.2 * s + 0.1,
                0.03 * (3.0 * s).sin(),
                0.5 * s.sin() - 0.2,
                0.7 + 0.3 * s,
                0.1 * s.sin(),
                0.15 * (2.0 * s).cos(),
                0.3 * s.sin(),
                0.2 * s.cos(),
                0.25 * (1.3 * s).sin(),
                0.15 * (0.7 * s).cos(),
                0.6 * (1.5 * s).sin(),
            ]
        })
        .collect()
}

/// A layer `fin → fout` over `nodes` with kernels uniform in ±`scale`/√fin and biases in
/// ±`scale`/10.
fn random_layer(
    rng: &mut SplitMix64,
    nodes: usize,
    fin: usize,
    fout: usize,
    scale: f32,
) -> LayerWeights {
    let a = scale / (fin as f32).sqrt();
    LayerWeights {
        fin,
        fout,
        kernels: (0..nodes * fin * fout)
            .map(|_| rng.range_f32(-a, a))
            .collect(),
        bias: (0..nodes * fout)
            .map(|_| rng.range_f32(-0.1 * scale, 0.1 * scale))
            .collect(),
    }
}

/// A batch norm over `h` features with running statistics near the identity.
fn random_norm(rng: &mut SplitMix64, h: usize) -> Option<BatchNormWeights> {
    let mut draw = |lo: f32, hi: f32| (0..h).map(|_| rng.range_f32(lo, hi)).collect();
    Some(BatchNormWeights {
        gamma: draw(0.8, 1.2),
        beta: draw(-0.1, 0.1),
        running_mean: draw(-0.1, 0.1),
        running_var: draw(0.5, 1.5),
        epsilon: 1e-5,
    })
}

/// A SAGCN `input → hidden 8 → output` over `nodes` (2-ring): one residual block before and
/// after a dense block, batch norm, an output layer scaled so that the result stays
/// millimetres to centimetres.
fn random_net(rng: &mut SplitMix64, nodes: usize, input: usize, output: usize) -> SagcnWeights {
    let h = 8;
    let block = |rng: &mut SplitMix64| BlockWeights {
        bn1: random_norm(rng, h),
        conv1: random_layer(rng, nodes, h, h, 1.0),
        bn2: random_norm(rng, h),
        conv2: random_layer(rng, nodes, h, h, 1.0),
    };
    let input_layer = random_layer(rng, nodes, input, h, 1.0);
    let before = vec![block(rng)];
    let dense = Some(DenseWeights {
        bn: random_norm(rng, h),
        conv: random_layer(rng, nodes, h, h, 0.2),
    });
    let after = vec![block(rng)];
    SagcnWeights {
        nodes,
        rings: 2,
        input,
        hidden: h,
        output,
        dense_skip: true,
        elu_alpha: 1.0,
        input_layer,
        before,
        dense,
        after,
        output_layer: random_layer(rng, nodes, h, output, 0.02),
    }
}

/// EGNet (`[K, 6(F+1)]` → `[K, 6]`) and DeltaNet (`[N, 3(F+1)]` → `[N, 3]`) for `character`
/// with F = 2, weights drawn from `seed`: what the runtime evaluates, without training.
pub fn plain_networks(character: &Character, seed: u64) -> (SagcnWeights, SagcnWeights) {
    let f1 = ddc_motion::DEFAULT_FRAMES_BEFORE + 1;
    let mut rng = SplitMix64::new(seed);
    let eg = random_net(&mut rng, character.graph.node_count(), 6 * f1, 6);
    let delta = random_net(&mut rng, character.vertex_count(), 3 * f1, 3);
    (eg, delta)
}

/// The synthetic character of `spec` with [`plain_networks`] of `seed` as a
/// [`Bundle`](crate::Bundle) (default runtime options, 25 fps, no cameras).
pub fn bundle(spec: SynthSpec, seed: u64) -> Result<crate::Bundle> {
    let character = character(spec)?;
    let (egnet, deltanet) = plain_networks(&character, seed);
    Ok(crate::Bundle {
        name: format!("synthetic tube {}×{}", spec.rings, spec.segments),
        character,
        egnet,
        deltanet: Some(deltanet),
        texnet: None,
        options: crate::RuntimeOptions::default(),
        fps: 25.0,
        cameras: Vec::new(),
        lighting: None,
        standardisation: crate::bundle::Standardisation::default(),
        config: None,
    })
}
