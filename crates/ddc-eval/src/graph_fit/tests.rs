use super::*;
use ddc_character::euler_to_matrix;
use ddc_runtime::synth::{character, walk, SynthSpec};

fn tube() -> Character {
    character(SynthSpec {
        rings: 24,
        segments: 12,
        nodes: 30,
        shuffle: None,
    })
    .unwrap()
}

/// A smooth deformation of the graph: rotations up to ~0.5 rad, translations up to 4 cm.
fn known_deformation(c: &Character) -> (Vec<Vec3>, Vec<Vec3>) {
    let a = c
        .graph
        .positions
        .iter()
        .map(|g| {
            Vec3::new(
                0.4 * (3.0 * g.y).sin(),
                0.3 * (2.0 * g.y + 1.0).cos(),
                0.5 * (4.0 * g.x + g.y).sin(),
            )
        })
        .collect();
    let t = c
        .graph
        .positions
        .iter()
        .map(|g| {
            Vec3::new(
                0.04 * (2.0 * g.y).sin(),
                0.02 * g.x,
                0.03 * (5.0 * g.y).cos(),
            )
        })
        .collect();
    (a, t)
}

#[test]
fn euler_angles_round_trip_through_the_repository_convention() {
    for (i, a) in [
        Vec3::new(0.3, -0.2, 1.1),
        Vec3::new(-2.5, 1.2, 0.4),
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(3.0, -1.5, -3.0),
    ]
    .into_iter()
    .enumerate()
    {
        let m = euler_to_matrix(a).as_dmat3();
        let back = euler_from_matrix(m).as_vec3();
        let m2 = euler_to_matrix(back);
        let d = (m2 - euler_to_matrix(a)).to_cols_array();
        let worst = d.iter().fold(0.0f32, |w, x| w.max(x.abs()));
        assert!(
            worst < 1e-5,
            "case {i}: {a} → {back}, matrix difference {worst}"
        );
    }
}

#[test]
fn procrustes_rotation_recovers_a_rotation() {
    let q = DQuat::from_euler(ddc_core::glam::EulerRot::XYZ, 0.7, -1.9, 2.4);
    let r = DMat3::from_quat(q);
    // A = R · S for a symmetric positive S: the polar rotation is R.
    let s = DMat3::from_cols(
        DVec3::new(2.0, 0.3, 0.0),
        DVec3::new(0.3, 1.0, 0.1),
        DVec3::new(0.0, 0.1, 0.5),
    );
    let got = DMat3::from_quat(rotation_of(r * s));
    let d = (got - r).to_cols_array();
    let worst = d.iter().fold(0.0f64, |w, x| w.max(x.abs()));
    assert!(worst < 1e-9, "rotation differs by {worst}");
}

/// A mesh deformed by known graph parameters and posed by DQS is fitted back to ≈ 0 error,
/// with the parameters themselves recovered.
#[test]
fn graph_fit_recovers_a_known_deformation() {
    let c = tube();
    let (a, t) = known_deformation(&c);
    let motion = walk(12);
    let dofs = &motion[9];
    let truth = c
        .pose_deformed(
            dofs,
            Vec3::ZERO,
            &Deformation {
                rotations: &a,
                translations: &t,
                displacements: &[],
            },
            Skinning::Dqs,
        )
        .unwrap();
    for regularisation in [0.0, GraphFitOptions::default().regularisation] {
        let options = GraphFitOptions {
            regularisation,
            ..GraphFitOptions::default()
        };
        let fitter = GraphFitter::new(&c, options).unwrap();
        let fit = fitter.fit(dofs, &truth).unwrap();
        let posed = fitter.pose(dofs, &fit).unwrap();
        let (mut worst, mut at) = (0.0f32, 0);
        for (i, (p, q)) in posed.iter().zip(&truth).enumerate() {
            if p.distance(*q) > worst {
                (worst, at) = (p.distance(*q), i);
            }
        }
        // Exact without the graph term; the tiny graph term moves it by under 0.1 mm.
        let bound = if regularisation == 0.0 { 2e-5 } else { 1e-4 };
        assert!(
            worst < bound,
            "λ {regularisation}: vertex {at} off by {worst} m (fit rms {} m, {} steps)",
            fit.rms_m,
            fit.iterations
        );
        if regularisation == 0.0 {
            for (k, ((fa, ta), (ft, tt))) in fit
                .rotations
                .iter()
                .zip(&a)
                .zip(fit.translations.iter().zip(&t))
                .enumerate()
            {
                let dr = (euler_to_matrix(*fa) - euler_to_matrix(*ta)).to_cols_array();
                let dr = dr.iter().fold(0.0f32, |w, x| w.max(x.abs()));
                assert!(dr < 1e-3, "node {k}: rotation off by {dr}");
                assert!(
                    ft.distance(*tt) < 1e-4,
                    "node {k}: translation {ft} vs {tt}"
                );
            }
        }
    }
}

/// Skinning alone (A = T = 0) is fitted by a near-zero deformation.
#[test]
fn graph_fit_of_the_skinned_template_is_the_identity() {
    let c = tube();
    let motion = walk(6);
    let truth = c.pose(&motion[4], Skinning::Dqs).unwrap();
    let fitter = GraphFitter::new(&c, GraphFitOptions::default()).unwrap();
    let fit = fitter.fit(&motion[4], &truth).unwrap();
    assert!(fit.rms_m < 1e-6, "rms {}", fit.rms_m);
    for (k, (a, t)) in fit.rotations.iter().zip(&fit.translations).enumerate() {
        assert!(
            a.length() < 1e-4 && t.length() < 1e-5,
            "node {k}: A {a}, T {t}"
        );
    }
}

#[test]
fn graph_fit_rejects_a_mesh_of_another_size() {
    let c = tube();
    let fitter = GraphFitter::new(&c, GraphFitOptions::default()).unwrap();
    let dofs = &walk(1)[0];
    let short = vec![Vec3::ZERO; c.vertex_count() - 1];
    assert!(matches!(
        fitter.fit(dofs, &short),
        Err(EvalError::VertexCount { .. })
    ));
    let mut bad = c.pose(dofs, Skinning::Dqs).unwrap();
    bad[3] = Vec3::NAN;
    assert!(matches!(fitter.fit(dofs, &bad), Err(EvalError::Invalid(_))));
}
