//! The tensor character (Eq. 1–3: `eq:character`, `eq:vnr`, `eq:vi`) against `ddc_character`
//! on plain f32, and its gradients against central differences.
//!
//! Tolerances: positions max abs 1e-5 m (f32, a few dozen terms per vertex); gradients of
//! the linear functional L = Σ c ⊙ v with random c: central differences in f32 with step
//! 1e-2 (angles: truncation error ~eps²·|L'''|/6 ≈ 1e-5; translations and displacements: L is
//! linear, so only rounding, ~1e-6·|L|/eps), accepted within 1e-2 relative of
//! max(|fd|, 0.1 · max |fd|).

mod model_common;

use burn::tensor::Tensor;
use ddc_character::{euler_to_matrix, Deformation, Skinning};
use ddc_core::glam::Vec3;
use ddc_learn::losses::euler_matrices;
use ddc_learn::model::{ModelError, PoseTransforms, TensorCharacter};
use model_common::*;

/// Max abs difference and its flat index.
fn worst(got: &[f32], want: &[f32]) -> (f32, usize) {
    got.iter()
        .zip(want)
        .map(|(a, b)| (a - b).abs())
        .enumerate()
        .fold(
            (0.0, 0),
            |(m, at), (i, d)| if d > m { (d, i) } else { (m, at) },
        )
}

#[test]
fn euler_matrices_match_euler_to_matrix() {
    let dev = device();
    let mut rng = Lcg(11);
    let a = rng.points(64, 3.0);
    let got = values(euler_matrices(t_points(std::slice::from_ref(&a), &dev)));
    let want: Vec<f32> = a
        .iter()
        .flat_map(|&x| {
            let m = euler_to_matrix(x);
            [0, 1, 2].map(|r| [m.x_axis[r], m.y_axis[r], m.z_axis[r]])
        })
        .flatten()
        .collect();
    let (d, i) = worst(&got, &want);
    println!("euler_matrices vs euler_to_matrix: max abs diff {d:.3e} at entry {i}");
    assert!(
        d < 1e-6,
        "entry {i}: {} vs {} (diff {d:e})",
        got[i],
        want[i]
    );
}

/// Random A, T, D, DOFs and z for `b` frames.
struct Case {
    a: Vec<Vec<Vec3>>,
    t: Vec<Vec<Vec3>>,
    d: Vec<Vec<Vec3>>,
    dofs: Vec<Vec<f32>>,
    z: Vec<Vec3>,
}

fn case(rng: &mut Lcg, b: usize, k: usize, n: usize) -> Case {
    Case {
        a: (0..b).map(|_| rng.points(k, 0.4)).collect(),
        t: (0..b).map(|_| rng.points(k, 0.05)).collect(),
        d: (0..b).map(|_| rng.points(n, 0.02)).collect(),
        dofs: (0..b)
            .map(|_| {
                vec![
                    rng.range(-0.3, 0.3),
                    rng.range(-1.5, 1.5),
                    rng.range(-0.8, 0.8),
                ]
            })
            .collect(),
        z: rng.points(b, 0.5),
    }
}

#[test]
fn forward_matches_pose_deformed() {
    let dev = device();
    let ch = tiny_character(12, 9, 14);
    let tc = TensorCharacter::new(&ch, &dev).unwrap();
    let (n, k) = (ch.vertex_count(), ch.graph.node_count());
    assert_eq!((tc.vertex_count(), tc.node_count()), (n, k));
    println!(
        "N = {n}, K = {k}, slots per vertex M = {}",
        tc.slots_per_vertex()
    );
    let mut rng = Lcg(5);
    let c = case(&mut rng, 3, k, n);
    for method in [Skinning::Dqs, Skinning::Lbs] {
        let dofs: Vec<&[f32]> = c.dofs.iter().map(Vec::as_slice).collect();
        let pose = PoseTransforms::from_dofs(&ch, &dofs, &c.z, method, &dev).unwrap();
        assert_eq!(pose.frame_count(), 3);
        let v = tc
            .forward(
                t_points(&c.a, &dev),
                t_points(&c.t, &dev),
                Some(t_points(&c.d, &dev)),
                &pose,
            )
            .unwrap();
        let got = values(v);
        let mut want = Vec::new();
        for f in 0..3 {
            let def = Deformation {
                rotations: &c.a[f],
                translations: &c.t[f],
                displacements: &c.d[f],
            };
            let p = ch.pose_deformed(&c.dofs[f], c.z[f], &def, method).unwrap();
            want.extend(p.iter().flat_map(|q| q.to_array()));
        }
        let (d, i) = worst(&got, &want);
        println!(
            "{method:?}: max abs diff {d:.3e} at frame {}, vertex {}, axis {}",
            i / (3 * n),
            (i / 3) % n,
            i % 3
        );
        assert!(
            d < 1e-5,
            "{method:?}: frame {} vertex {} axis {}: {} vs {} (diff {d:e})",
            i / (3 * n),
            (i / 3) % n,
            i % 3,
            got[i],
            want[i]
        );
    }
}

#[test]
fn forward_without_displacements_is_zero_displacement() {
    let dev = device();
    let ch = tiny_character(10, 6, 8);
    let tc = TensorCharacter::new(&ch, &dev).unwrap();
    let (n, k) = (ch.vertex_count(), ch.graph.node_count());
    let mut rng = Lcg(9);
    let c = case(&mut rng, 1, k, n);
    let (a, t) = (t_points(&c.a, &dev), t_points(&c.t, &dev));
    let none = values(tc.deform(a.clone(), t.clone(), None).unwrap());
    let zero = values(
        tc.deform(a, t, Some(Tensor::zeros([1, n, 3], &dev)))
            .unwrap(),
    );
    let (d, i) = worst(&none, &zero);
    assert!(d == 0.0, "entry {i}: {} vs {}", none[i], zero[i]);
    // Identity deformation leaves the template in place.
    let rest = values(
        tc.deform(
            Tensor::zeros([1, k, 3], &dev),
            Tensor::zeros([1, k, 3], &dev),
            None,
        )
        .unwrap(),
    );
    let want: Vec<f32> = ch
        .mesh
        .positions
        .iter()
        .flat_map(|p| p.to_array())
        .collect();
    let (d, i) = worst(&rest, &want);
    println!("identity deformation: max abs diff {d:.3e} at entry {i}");
    assert!(
        d < 1e-6,
        "entry {i}: {} vs {} (diff {d:e})",
        rest[i],
        want[i]
    );
}

#[test]
fn bad_shapes_are_errors() {
    let dev = device();
    let ch = tiny_character(10, 6, 8);
    let tc = TensorCharacter::new(&ch, &dev).unwrap();
    let (n, k) = (ch.vertex_count(), ch.graph.node_count());
    let ok = || Tensor::<3>::zeros([2, k, 3], &dev);
    let bad = Tensor::<3>::zeros([2, k + 1, 3], &dev);
    assert!(matches!(
        tc.deform(bad.clone(), ok(), None),
        Err(ModelError::Shape { .. })
    ));
    assert!(tc.deform(ok(), bad, None).is_err());
    assert!(tc
        .deform(ok(), ok(), Some(Tensor::zeros([1, n, 3], &dev)))
        .is_err());
    let pose =
        PoseTransforms::from_dofs(&ch, &[&[0.0; 3]], &[Vec3::ZERO], Skinning::Dqs, &dev).unwrap();
    let y = tc.deform(ok(), ok(), None).unwrap();
    assert!(matches!(tc.pose(y, &pose), Err(ModelError::Shape { .. })));
    assert!(PoseTransforms::from_dofs(&ch, &[&[0.0; 3]], &[], Skinning::Dqs, &dev).is_err());
    let too_many = [0.0f32; 9];
    assert!(matches!(
        PoseTransforms::from_dofs(&ch, &[&too_many], &[Vec3::ZERO], Skinning::Dqs, &dev),
        Err(ModelError::Character(_))
    ));
}

#[test]
fn gradients_match_central_differences() {
    let dev = device();
    let ch = tiny_character(10, 6, 8);
    let tc = TensorCharacter::new(&ch, &dev).unwrap();
    let (n, k) = (ch.vertex_count(), ch.graph.node_count());
    let mut rng = Lcg(21);
    let c = case(&mut rng, 2, k, n);
    let dofs: Vec<&[f32]> = c.dofs.iter().map(Vec::as_slice).collect();
    let pose = PoseTransforms::from_dofs(&ch, &dofs, &c.z, Skinning::Dqs, &dev).unwrap();
    let weights = t_points(&[rng.points(n, 1.0), rng.points(n, 1.0)], &dev);
    let flat =
        |p: &[Vec<Vec3>]| -> Vec<f32> { p.iter().flatten().flat_map(|q| q.to_array()).collect() };
    let (a0, t0, d0) = (flat(&c.a), flat(&c.t), flat(&c.d));
    let loss = |a: Tensor<3>, t: Tensor<3>, d: Tensor<3>| -> Tensor<1> {
        (tc.forward(a, t, Some(d), &pose).unwrap() * weights.clone()).sum()
    };
    let mk = |v: &[f32], rows: usize| {
        Tensor::<3>::from_data(
            burn::tensor::TensorData::new(v.to_vec(), [2, rows, 3]),
            &dev,
        )
    };
    let (a, t, d) = (
        mk(&a0, k).require_grad(),
        mk(&t0, k).require_grad(),
        mk(&d0, n).require_grad(),
    );
    let g = loss(a.clone(), t.clone(), d.clone()).backward();
    let grads = [
        ("A", values(a.grad(&g).unwrap()), 0usize),
        ("T", values(t.grad(&g).unwrap()), 1),
        ("D", values(d.grad(&g).unwrap()), 2),
    ];
    let eval = |which: usize, x: &[f32]| -> f64 {
        let (a, t, d) = match which {
            0 => (mk(x, k), mk(&t0, k), mk(&d0, n)),
            1 => (mk(&a0, k), mk(x, k), mk(&d0, n)),
            _ => (mk(&a0, k), mk(&t0, k), mk(x, n)),
        };
        values(loss(a, t, d))[0] as f64
    };
    let eps = 1e-2f32;
    for (name, ad, which) in grads {
        let x0 = [&a0, &t0, &d0][which];
        let idx: Vec<usize> = (0..24).map(|_| rng.index(x0.len())).collect();
        let fd: Vec<f64> = idx
            .iter()
            .map(|&i| {
                let mut p = x0.clone();
                p[i] = x0[i] + eps;
                let fp = eval(which, &p);
                p[i] = x0[i] - eps;
                (fp - eval(which, &p)) / (2.0 * eps as f64)
            })
            .collect();
        let big = fd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(big > 1e-3, "{name}: every checked gradient is ~0 ({big:e})");
        let mut worst_rel = 0.0f64;
        for (j, &i) in idx.iter().enumerate() {
            let scale = fd[j].abs().max(0.1 * big);
            let err = (ad[i] as f64 - fd[j]).abs();
            worst_rel = worst_rel.max(err / scale);
            assert!(
                err <= 1e-2 * scale,
                "{name}: entry {i}: autodiff {:.6e} vs finite differences {:.6e} (diff {err:.3e})",
                ad[i],
                fd[j]
            );
        }
        println!(
            "{name}: {} entries, worst relative error {worst_rel:.3e}",
            idx.len()
        );
    }
}
