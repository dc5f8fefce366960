//! Rasterizer tests against analytic geometry computed independently here (in f64).

use ddc_core::Camera;
use ddc_render::procedural::{cube, look_at, orbit_cameras, uv_sphere};
use ddc_render::raster::rasterize_naive;
use ddc_render::{rasterize, CullMode, RasterOptions, BACKGROUND};
use glam::{DVec2, DVec3, Mat3, Mat4, Vec3};

/// Identity extrinsic, focal `f`, principal point at the image centre.
fn simple_camera(w: u32, h: u32, f: f32) -> Camera {
    Camera {
        name: "test".into(),
        sensor: [36.0, 24.0],
        width: w,
        height: h,
        intrinsic: Mat3::from_cols(
            Vec3::new(f, 0.0, 0.0),
            Vec3::new(0.0, f, 0.0),
            Vec3::new(w as f32 / 2.0, h as f32 / 2.0, 1.0),
        ),
        extrinsic: Mat4::IDENTITY,
    }
}

/// Pixel-centre ray direction (camera = world here) in f64.
fn ray(cam: &Camera, x: u32, y: u32) -> DVec3 {
    let (fx, fy, cx, cy, _) = cam.focal_center();
    DVec3::new(
        (x as f64 + 0.5 - cx as f64) / fx as f64,
        (y as f64 + 0.5 - cy as f64) / fy as f64,
        1.0,
    )
}

/// Ray–triangle intersection from the origin: (t, barycentrics) in f64, t = camera z.
fn intersect(d: DVec3, tri: [DVec3; 3]) -> Option<(f64, [f64; 3])> {
    let [a, b, c] = tri;
    let n = (b - a).cross(c - a);
    let denom = n.dot(d);
    if denom.abs() < 1e-15 {
        return None;
    }
    let t = n.dot(a) / denom;
    let p = d * t;
    let area = n.length_squared();
    let wa = (c - b).cross(p - b).dot(n) / area;
    let wb = (a - c).cross(p - c).dot(n) / area;
    let wc = 1.0 - wa - wb;
    Some((t, [wa, wb, wc]))
}

fn to_d(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

#[test]
fn single_triangle_coverage_and_barycentrics_match_analytic() {
    let cam = simple_camera(40, 30, 20.0);
    let pos = [
        Vec3::new(-0.8, -0.5, 2.0),
        Vec3::new(0.9, -0.3, 2.0),
        Vec3::new(0.1, 0.7, 2.0),
    ];
    let r = rasterize(&cam, &pos, &[[0, 1, 2]], &RasterOptions::default());
    let tri = pos.map(to_d);
    let mut covered = 0;
    for y in 0..30 {
        for x in 0..40 {
            let i = (y * 40 + x) as usize;
            let (t, w) = intersect(ray(&cam, x, y), tri).unwrap();
            let min_w = w.iter().cloned().fold(f64::INFINITY, f64::min);
            let inside = min_w > 0.0;
            if min_w.abs() < 1e-5 {
                continue; // on an edge: either answer is fine
            }
            assert_eq!(
                r.tri_id[i] == 0,
                inside,
                "coverage at ({x},{y}), min bary {min_w}"
            );
            if inside {
                covered += 1;
                assert!(
                    (r.depth[i] as f64 - t).abs() < 1e-5,
                    "depth at {i}: {} vs {t}",
                    r.depth[i]
                );
                for (k, (&got, &want)) in r.bary[i].iter().zip(&w).enumerate() {
                    let d = (got as f64 - want).abs();
                    assert!(d < 1e-5, "bary[{k}] at ({x},{y}): diff {d}");
                }
            } else {
                assert_eq!(r.tri_id[i], BACKGROUND);
                assert!(r.depth[i].is_infinite());
                assert_eq!(r.bary[i], [0.0; 3]);
            }
        }
    }
    assert!(covered > 50, "covered {covered}");
}

#[test]
fn perspective_correct_barycentrics_on_tilted_triangle() {
    let cam = look_at(
        "c",
        64,
        48,
        0.9,
        Vec3::new(0.3, 0.2, -3.0),
        Vec3::ZERO,
        Vec3::Y,
    );
    // A strongly tilted triangle (depth range ~1.5 m) so affine barycentrics would be off.
    let pos = [
        Vec3::new(-1.0, -0.8, -0.8),
        Vec3::new(1.2, -0.5, 0.9),
        Vec3::new(0.0, 1.0, 0.2),
    ];
    let r = rasterize(&cam, &pos, &[[0, 1, 2]], &RasterOptions::default());
    let r_inv = cam.extrinsic.inverse();
    let eye = to_d(cam.center());
    let mut checked = 0;
    for y in 0..48 {
        for x in 0..64 {
            let i = (y * 64 + x) as usize;
            if r.tri_id[i] != 0 {
                continue;
            }
            // World-space ray through the pixel centre, intersected with the triangle.
            let dc = ray(&cam, x, y);
            let dw = to_d(r_inv.transform_vector3(dc.as_vec3()));
            let tri = pos.map(|p| to_d(p) - eye);
            let (_, w) = intersect(dw, tri).unwrap();
            for (k, (&got, &want)) in r.bary[i].iter().zip(&w).enumerate() {
                let d = (got as f64 - want).abs();
                assert!(d < 2e-4, "bary[{k}] at ({x},{y}): diff {d}");
            }
            let p: Vec3 = (0..3).map(|k| pos[k] * r.bary[i][k]).sum();
            let z = cam.to_camera(p).z;
            assert!(
                (z - r.depth[i]).abs() < 1e-4 * z,
                "depth at {i}: {z} vs {}",
                r.depth[i]
            );
            checked += 1;
        }
    }
    assert!(checked > 200, "checked {checked}");
}

/// Pixel centre strictly inside the convex polygon `poly` (counter-clockwise or not), with
/// the distance to the boundary.
fn inside_convex(poly: &[DVec2], p: DVec2) -> (bool, f64) {
    let mut sign = 0.0;
    let mut dmin = f64::INFINITY;
    let mut inside = true;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let e = b - a;
        let c = e.perp_dot(p - a) / e.length();
        dmin = dmin.min(c.abs());
        if sign == 0.0 {
            sign = c.signum();
        } else if c.signum() != sign {
            inside = false;
        }
    }
    (inside, dmin)
}

/// Convex hull (monotone chain) of 2D points.
fn hull(mut pts: Vec<DVec2>) -> Vec<DVec2> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let mut h: Vec<DVec2> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        for &p in &pts {
            while h.len() >= start + 2
                && (h[h.len() - 1] - h[h.len() - 2]).perp_dot(p - h[h.len() - 2]) <= 0.0
            {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
        if pass == 0 {
            pts.reverse();
        }
    }
    h
}

#[test]
fn cube_mask_matches_analytic_projection() {
    let mesh = cube(Vec3::new(0.1, -0.05, 0.0), 1.0);
    for (k, eye) in [
        Vec3::new(2.0, 1.5, 2.5),
        Vec3::new(-3.0, 0.4, 1.0),
        Vec3::new(0.2, -2.5, -2.0),
    ]
    .into_iter()
    .enumerate()
    {
        let cam = look_at("c", 80, 60, 0.8, eye, Vec3::ZERO, Vec3::Y);
        let r = rasterize(
            &cam,
            &mesh.positions,
            &mesh.faces,
            &RasterOptions::default(),
        );
        let proj: Vec<DVec2> = mesh
            .positions
            .iter()
            .map(|&p| cam.project(p).truncate().as_dvec2())
            .collect();
        let poly = hull(proj);
        let mut inside_count = 0;
        for y in 0..60u32 {
            for x in 0..80u32 {
                let (inside, d) = inside_convex(&poly, DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
                if d < 1e-3 {
                    continue; // boundary pixel
                }
                let got = r.tri_id[(y * 80 + x) as usize] != BACKGROUND;
                assert_eq!(
                    got, inside,
                    "view {k}, pixel ({x},{y}), distance to edge {d}"
                );
                inside_count += inside as usize;
            }
        }
        assert!(inside_count > 300, "view {k}: {inside_count}");
    }
}

#[test]
fn banded_equals_naive_reference() {
    let mesh = uv_sphere(0.8, 24, 32);
    let mut cams = orbit_cameras(5, 96, 72, 0.9, Vec3::ZERO, 2.5, 0.7);
    // One camera so close that triangles cross the near plane.
    cams.push(look_at(
        "near",
        50,
        40,
        1.2,
        Vec3::new(0.0, 0.0, 0.85),
        Vec3::ZERO,
        Vec3::Y,
    ));
    for cull in [CullMode::None, CullMode::Back, CullMode::Front] {
        let opts = RasterOptions { cull, near: 0.1 };
        for cam in &cams {
            let a = rasterize(cam, &mesh.positions, &mesh.faces, &opts);
            let b = rasterize_naive(cam, &mesh.positions, &mesh.faces, &opts);
            assert_eq!(a, b, "camera {} cull {cull:?}", cam.name);
        }
    }
}

#[test]
fn closed_sphere_mask_is_independent_of_culling_and_hole_free() {
    let mesh = uv_sphere(1.0, 30, 40);
    let cam = look_at(
        "c",
        100,
        100,
        0.9,
        Vec3::new(0.4, 0.6, 3.5),
        Vec3::ZERO,
        Vec3::Y,
    );
    let none = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    let back = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions {
            cull: CullMode::Back,
            ..Default::default()
        },
    );
    let front = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions {
            cull: CullMode::Front,
            ..Default::default()
        },
    );
    assert_eq!(none.mask(), back.mask());
    assert_eq!(none.mask(), front.mask());
    for i in 0..none.depth.len() {
        let (a, b) = (none.depth[i], back.depth[i]);
        assert!(
            a == b || (a - b).abs() < 1e-6,
            "front surface not nearest at {i}: {a} vs {b}, tri {} vs {}",
            none.tri_id[i],
            back.tri_id[i]
        );
    }
    for i in 0..none.depth.len() {
        if none.tri_id[i] != BACKGROUND {
            assert!(front.depth[i] >= none.depth[i], "back side nearer at {i}");
        }
    }
    // Watertight: every pixel whose ray passes well inside the tessellated silhouette is hit.
    // The polygonal silhouette lies within [r cos(π/rings)…, r] of the sphere's; test the
    // inscribed disc shrunk by a pixel.
    let c = cam.project(Vec3::ZERO);
    let dist = cam.center().length();
    let (fx, ..) = cam.focal_center();
    let r_pix = fx * (1.0 / (dist * dist - 1.0).sqrt()) * 0.97 - 1.5;
    for y in 0..100 {
        for x in 0..100 {
            let d = ((x as f32 + 0.5 - c.x).powi(2) + (y as f32 + 0.5 - c.y).powi(2)).sqrt();
            if d < r_pix {
                assert_ne!(none.tri_id[y * 100 + x], BACKGROUND, "hole at ({x},{y})");
            }
        }
    }
}

#[test]
fn triangles_crossing_the_near_plane_are_cut_exactly() {
    let cam = simple_camera(60, 40, 30.0);
    // A floor-like triangle reaching behind the camera.
    let pos = [
        Vec3::new(-3.0, 0.5, -2.0),
        Vec3::new(3.0, 0.5, -2.0),
        Vec3::new(0.0, 0.5, 6.0),
    ];
    let near = 0.5;
    let r = rasterize(
        &cam,
        &pos,
        &[[0, 1, 2]],
        &RasterOptions {
            near,
            ..Default::default()
        },
    );
    let tri = pos.map(to_d);
    let mut hits = 0;
    for y in 0..40 {
        for x in 0..60 {
            let i = (y * 60 + x) as usize;
            let (t, w) = intersect(ray(&cam, x, y), tri).unwrap();
            let min_w = w.iter().cloned().fold(f64::INFINITY, f64::min);
            if min_w.abs() < 1e-4 {
                continue; // on an edge
            }
            let hit = (t > 0.0 && min_w > 0.0).then_some(t);
            match hit {
                Some(t) if (t - near as f64).abs() > 1e-3 => {
                    assert_eq!(r.tri_id[i] == 0, t >= near as f64, "pixel ({x},{y}) t {t}");
                    if t >= near as f64 {
                        hits += 1;
                        assert!(
                            (r.depth[i] as f64 - t).abs() < 1e-4 * t,
                            "depth at ({x},{y})"
                        );
                    }
                }
                Some(_) => {}
                None => assert_eq!(
                    r.tri_id[i], BACKGROUND,
                    "pixel ({x},{y}) is not on the triangle"
                ),
            }
        }
    }
    assert!(hits > 50, "hits {hits}");
}

#[test]
fn camera_inside_a_cube_sees_all_around_and_culls_to_nothing() {
    let mesh = cube(Vec3::ZERO, 2.0);
    let cam = look_at(
        "in",
        32,
        32,
        1.5,
        Vec3::new(0.1, 0.05, 0.0),
        Vec3::new(0.1, 0.05, 1.0),
        Vec3::Y,
    );
    let r = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    assert_eq!(r.covered_count(), 32 * 32);
    assert!(r.depth.iter().all(|&d| d > 0.0 && d.is_finite()));
    let culled = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions {
            cull: CullMode::Back,
            ..Default::default()
        },
    );
    assert_eq!(
        culled.covered_count(),
        0,
        "inside a closed mesh every face is a back face"
    );
}

#[test]
fn bad_input_is_skipped_not_a_panic() {
    let cam = simple_camera(16, 16, 10.0);
    let pos = [
        Vec3::new(-1.0, -1.0, 2.0),
        Vec3::new(1.0, -1.0, 2.0),
        Vec3::new(0.0, 1.0, 2.0),
        Vec3::NAN,
    ];
    let r = rasterize(
        &cam,
        &pos,
        &[[0, 1, 7], [0, 1, 3], [0, 0, 1]],
        &RasterOptions::default(),
    );
    assert_eq!(r.covered_count(), 0);
    let empty = rasterize(
        &simple_camera(0, 5, 1.0),
        &pos,
        &[[0, 1, 2]],
        &RasterOptions::default(),
    );
    assert_eq!(empty.tri_id.len(), 0);
    let odd = rasterize(
        &cam,
        &pos,
        &[[0, 1, 2]],
        &RasterOptions {
            near: f32::NAN,
            ..Default::default()
        },
    );
    assert!(odd.covered_count() > 0);
}

#[test]
fn result_does_not_depend_on_thread_count() {
    let mesh = uv_sphere(1.0, 20, 30);
    let cam = look_at(
        "c",
        128,
        96,
        0.8,
        Vec3::new(1.0, 0.5, 3.0),
        Vec3::ZERO,
        Vec3::Y,
    );
    let many = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let one = pool.install(|| {
        rasterize(
            &cam,
            &mesh.positions,
            &mesh.faces,
            &RasterOptions::default(),
        )
    });
    assert_eq!(many, one);
}

#[test]
fn documented_barycentric_formula_reproduces_the_raster() {
    // The formula in the module docs, evaluated independently in f64.
    let mesh = uv_sphere(1.0, 10, 14);
    let cam = look_at(
        "c",
        40,
        30,
        0.9,
        Vec3::new(0.7, 0.3, 2.6),
        Vec3::ZERO,
        Vec3::Y,
    );
    let r = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    let k = cam.intrinsic.as_dmat3();
    let m = cam.extrinsic.as_dmat4();
    for y in 0..30u32 {
        for x in 0..40u32 {
            let i = (y * 40 + x) as usize;
            let Some(f) = mesh.faces.get(r.tri_id[i] as usize) else {
                continue;
            };
            let [pa, pb, pc] =
                f.map(|v| k * m.transform_point3(mesh.positions[v as usize].as_dvec3()));
            let p = DVec3::new(x as f64 + 0.5, y as f64 + 0.5, 1.0);
            let e = [
                pb.cross(pc).dot(p),
                pc.cross(pa).dot(p),
                pa.cross(pb).dot(p),
            ];
            let sum = e[0] + e[1] + e[2];
            for (c, &ec) in e.iter().enumerate() {
                let d = (ec / sum - r.bary[i][c] as f64).abs();
                assert!(d < 1e-5, "pixel ({x},{y}) bary[{c}] diff {d}");
            }
            let depth = pa.dot(pb.cross(pc)) / sum;
            assert!(
                (depth - r.depth[i] as f64).abs() < 1e-5,
                "pixel ({x},{y}) depth {depth} vs {}",
                r.depth[i]
            );
        }
    }
}
