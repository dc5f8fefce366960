//! Camera Jacobian against finite differences, supersampled cameras, and the SH basis
//! against its direct formulae.

use ddc_render::procedural::look_at;
use ddc_render::sh::{
    sh_basis, sh_basis_unit, ShLighting, SH_C0, SH_COUNT, SH_IDENTITY_L0, SH_QUADRATIC_FEATURES,
    SH_QUADRATIC_TO_BASIS,
};
use ddc_render::{project_with_jacobian, supersampled};
use ddc_testkit::{assert_close, assert_gradient, assert_slices_close, TestRng, Tol};
use glam::{DVec3, Mat3, Vec3};
use std::f64::consts::PI;

#[test]
fn projection_jacobian_matches_finite_differences() {
    let mut cam = look_at(
        "c",
        640,
        480,
        0.8,
        Vec3::new(1.0, 1.2, 3.0),
        Vec3::new(0.1, 0.9, 0.0),
        Vec3::Y,
    );
    cam.intrinsic.y_axis.x = 2.5; // a skew term, so s enters the derivative too
    let mut rng = TestRng::new(0x9e3779b97f4a7c15);
    for k in 0..50 {
        let p = Vec3::new(
            rng.unit() as f32 - 0.5,
            2.0 * rng.unit() as f32,
            rng.unit() as f32 - 0.5,
        );
        let pr = project_with_jacobian(&cam, p).expect("in front");
        let q = cam.project(p);
        assert!(
            (pr.uv - q.truncate()).length() < 1e-3,
            "uv differs from Camera::project at {k}"
        );
        assert!((pr.depth - q.z).abs() < 1e-5);
        // Central differences of an f64 re-implementation of the projection.
        let proj = |x: DVec3| -> [f64; 2] {
            let m = cam.extrinsic.as_dmat4();
            let c = m.transform_point3(x);
            let k = cam.intrinsic.as_dmat3();
            let h = k * c;
            [h.x / h.z, h.y / h.z]
        };
        for row in 0..2 {
            let analytic = pr.jacobian[row].to_array();
            assert_gradient(
                &format!("point {k}: d{}/dp", ["u", "v"][row]),
                &p.as_dvec3().to_array(),
                &analytic,
                1e-6,
                Tol::new(1e-3, 1e-3),
                |x| proj(DVec3::from_slice(x))[row],
            );
        }
    }
    // Behind the camera: no projection.
    let behind = cam.center() + (cam.center() - Vec3::new(0.1, 0.9, 0.0));
    assert!(project_with_jacobian(&cam, behind).is_none());
}

#[test]
fn supersampled_camera_maps_pixel_blocks() {
    let cam = look_at(
        "c",
        64,
        48,
        0.9,
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        Vec3::Y,
    );
    let big = supersampled(&cam, 4);
    assert_eq!((big.width, big.height), (256, 192));
    for p in [Vec3::new(0.3, -0.2, 0.1), Vec3::new(-0.7, 0.5, -0.4)] {
        let (a, b) = (cam.project(p), big.project(p));
        assert!(
            (b.x - 4.0 * a.x).abs() < 1e-3 && (b.y - 4.0 * a.y).abs() < 1e-3,
            "{a} vs {b}"
        );
    }
    assert_eq!(supersampled(&cam, 0), cam);
}

#[test]
fn sh_basis_matches_direct_formulae() {
    let mut rng = TestRng::new(12345);
    for k in 0..100 {
        let d = DVec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5).normalize();
        let (x, y, z) = (d.x, d.y, d.z);
        let direct = [
            0.5 * (1.0 / PI).sqrt(),
            (3.0 / (4.0 * PI)).sqrt() * y,
            (3.0 / (4.0 * PI)).sqrt() * z,
            (3.0 / (4.0 * PI)).sqrt() * x,
            0.5 * (15.0 / PI).sqrt() * x * y,
            0.5 * (15.0 / PI).sqrt() * y * z,
            0.25 * (5.0 / PI).sqrt() * (3.0 * z * z - 1.0),
            0.5 * (15.0 / PI).sqrt() * x * z,
            0.25 * (15.0 / PI).sqrt() * (x * x - y * y),
        ];
        // Unnormalised input: the basis normalises first.
        let got = sh_basis(d.as_vec3() * 2.5).map(f64::from);
        assert_slices_close(&format!("direction {k}"), &got, &direct, Tol::abs(1e-6));
    }
}

#[test]
fn quadratic_feature_map_gives_the_basis_of_unit_normals() {
    let mut rng = TestRng::new(4242);
    for k in 0..100 {
        let n = rng.unit_vec3();
        let [x, y, z] = n.to_array();
        let q = [
            1.0,
            x,
            y,
            z,
            x * x,
            x * y,
            x * z,
            y * x,
            y * y,
            y * z,
            z * x,
            z * y,
            z * z,
        ];
        let via_map: Vec<f32> = (0..SH_COUNT)
            .map(|j| {
                (0..SH_QUADRATIC_FEATURES)
                    .map(|f| q[f] * SH_QUADRATIC_TO_BASIS[f][j])
                    .sum()
            })
            .collect();
        assert_slices_close(
            &format!("normal {k}"),
            &via_map,
            &sh_basis_unit(n.to_array()),
            Tol::abs(1e-6),
        );
        assert_slices_close(
            &format!("normal {k}, unit vs normalising"),
            &sh_basis_unit(n.to_array()),
            &sh_basis(n),
            Tol::abs(1e-6),
        );
    }
    assert_close(
        "C0 · SH_IDENTITY_L0",
        SH_C0 * SH_IDENTITY_L0,
        1.0,
        Tol::abs(1e-7),
    );
}

#[test]
fn sh_basis_is_orthonormal_on_the_sphere() {
    // Fibonacci-sphere quadrature (equal-area points) of ∫ Y_i Y_j dω.
    let n = 20_000;
    let mut gram = [[0.0f64; 9]; 9];
    let golden = PI * (3.0 - 5f64.sqrt());
    for k in 0..n {
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let phi = golden * k as f64;
        let y = sh_basis(Vec3::new(
            (r * phi.cos()) as f32,
            (r * phi.sin()) as f32,
            z as f32,
        ));
        for i in 0..9 {
            for j in 0..9 {
                gram[i][j] += y[i] as f64 * y[j] as f64 * 4.0 * PI / n as f64;
            }
        }
    }
    for (i, row) in gram.iter().enumerate() {
        for (j, &g) in row.iter().enumerate() {
            let want = if i == j { 1.0 } else { 0.0 };
            assert!((g - want).abs() < 2e-3, "<Y{i}, Y{j}> = {g}");
        }
    }
}

#[test]
fn sh_lighting_identity_and_layout() {
    let id = ShLighting::identity();
    for n in [Vec3::X, Vec3::new(0.3, -0.8, 0.2), Vec3::NEG_Z] {
        for (c, e) in id.irradiance(n).iter().enumerate() {
            assert!((e - 1.0).abs() < 1e-6, "channel {c}: {e}");
        }
    }
    let flat: [f32; 27] = std::array::from_fn(|i| i as f32 * 0.1);
    let l = ShLighting::from_flat(&flat);
    assert_eq!(l.coeffs[4][2], flat[14]);
    assert_eq!(l.to_flat(), flat);
    // E_c(n) = Σ_j l_{j,c} Y_j(n), checked by hand for one channel.
    let n = Vec3::new(0.6, 0.0, 0.8);
    let y = sh_basis(n);
    let want: f32 = (0..9).map(|j| flat[j * 3 + 1] * y[j]).sum();
    assert!((l.irradiance(n)[1] - want).abs() < 1e-5);
    let _ = Mat3::IDENTITY;
}
