//! Texture sampling, interpolation, shading, supersampling, boundary vertices and the golden
//! render.

use ddc_render::boundary::{
    boundary_vertices, boundary_vertices_on_rim, BoundaryOptions, RimFinder,
};
use ddc_render::interp::{interpolate_normals, interpolate_uvs, interpolate_vertex};
use ddc_render::io::{read_rgb, write_rgb_png};
use ddc_render::procedural::{checker_texture, look_at, uv_sphere};
use ddc_render::sh::ShLighting;
use ddc_render::texture::{sample_gray, sample_texture};
use ddc_render::{
    rasterize, render_rgb, shade, Albedo, GrayImage, RasterOptions, RenderOptions, RgbImage,
    ShadeOptions, Shaded, Surface,
};
use glam::{Vec2, Vec3};
use std::path::PathBuf;

#[test]
fn texture_uv_origin_is_bottom_left() {
    // Row 0 (top): red, green; row 1 (bottom): blue, white.
    let tex = RgbImage::from_vec(
        2,
        2,
        vec![
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
        ],
    )
    .unwrap();
    assert_eq!(
        sample_texture(&tex, Vec2::new(0.25, 0.25)),
        [0.0, 0.0, 1.0],
        "uv (0.25, 0.25) is the bottom-left texel"
    );
    assert_eq!(
        sample_texture(&tex, Vec2::new(0.25, 0.75)),
        [1.0, 0.0, 0.0],
        "top-left"
    );
    assert_eq!(
        sample_texture(&tex, Vec2::new(0.75, 0.25)),
        [1.0, 1.0, 1.0],
        "bottom-right"
    );
    assert_eq!(
        sample_texture(&tex, Vec2::new(0.5, 0.5)),
        [0.5, 0.5, 0.5],
        "bilinear centre"
    );
    assert_eq!(
        sample_texture(&tex, Vec2::new(-3.0, 9.0)),
        [1.0, 0.0, 0.0],
        "clamped to the edge"
    );
    assert_eq!(sample_texture(&tex, Vec2::NAN), [0.0; 3]);
    let g = GrayImage::from_vec(2, 1, vec![0.0, 4.0]).unwrap();
    assert_eq!(sample_gray(&g, 1.0, 0.5), 2.0, "pixel centres at +0.5");
    assert_eq!(sample_gray(&g, 0.5, 0.5), 0.0);
}

#[test]
fn interpolated_positions_project_back_to_the_pixel_centre() {
    let mesh = uv_sphere(1.0, 16, 24);
    let cam = look_at(
        "c",
        60,
        50,
        0.9,
        Vec3::new(0.5, 0.4, 2.8),
        Vec3::ZERO,
        Vec3::Y,
    );
    let r = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    let pos = interpolate_vertex(&r, &mesh.faces, &mesh.positions);
    let nrm = interpolate_normals(&r, &mesh.faces, &mesh.normals);
    let uv = interpolate_uvs(&r, &mesh.face_uvs, &mesh.uvs);
    let mut n = 0;
    for y in 0..50u32 {
        for x in 0..60u32 {
            let i = (y * 60 + x) as usize;
            if r.tri_id[i] == u32::MAX {
                assert_eq!(pos.data[i], Vec3::ZERO);
                continue;
            }
            let p = cam.project(pos.data[i]);
            let d = ((p.x - x as f32 - 0.5).powi(2) + (p.y - y as f32 - 0.5).powi(2)).sqrt();
            assert!(d < 1e-3, "pixel ({x},{y}): reprojection off by {d}");
            assert!((p.z - r.depth[i]).abs() < 1e-4, "depth at ({x},{y})");
            assert!((nrm.data[i].length() - 1.0).abs() < 1e-5);
            let u = uv.data[i];
            assert!(
                (0.0..=1.0).contains(&u.x) && (0.0..=1.0).contains(&u.y),
                "uv {u}"
            );
            n += 1;
        }
    }
    assert!(n > 500);
}

#[test]
fn uv_raster_covers_the_layout_and_interpolates_uvs() {
    let mesh = uv_sphere(1.0, 10, 12);
    let r = ddc_render::raster::rasterize_uv(&mesh.face_uvs, &mesh.uvs, 32, 40);
    let uv = interpolate_uvs(&r, &mesh.face_uvs, &mesh.uvs);
    for y in 0..40u32 {
        for x in 0..32u32 {
            let i = (y * 32 + x) as usize;
            // Between the pole caps (one ring = 4 texel rows) the layout fills the square.
            if (4..36).contains(&y) {
                assert_ne!(r.tri_id[i], u32::MAX, "texel ({x},{y}) uncovered");
            } else if r.tri_id[i] == u32::MAX {
                continue;
            }
            let got = uv.data[i];
            let want = Vec2::new((x as f32 + 0.5) / 32.0, 1.0 - (y as f32 + 0.5) / 40.0);
            assert!(
                (got - want).length() < 1e-5,
                "texel ({x},{y}): uv {got} vs {want}"
            );
        }
    }
    // Normals in uv space: unit length everywhere.
    let n = interpolate_normals(&r, &mesh.faces, &mesh.normals);
    let covered = r.mask();
    assert!(n
        .data
        .iter()
        .zip(&covered.data)
        .all(|(v, &m)| !m || (v.length() - 1.0).abs() < 1e-5));
}

#[test]
fn identity_lighting_shows_the_albedo() {
    let mesh = uv_sphere(1.0, 12, 16);
    let cam = look_at(
        "c",
        40,
        40,
        0.9,
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        Vec3::Y,
    );
    let r = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    let colors: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|p| p * 0.5 + Vec3::splat(0.5))
        .collect();
    for (albedo, name) in [
        (Albedo::Constant([0.2, 0.4, 0.6]), "constant"),
        (Albedo::Vertex(&colors), "vertex"),
    ] {
        let s = Surface {
            positions: &mesh.positions,
            faces: &mesh.faces,
            normals: &mesh.normals,
            albedo,
        };
        let opts = ShadeOptions {
            background: [0.1, 0.0, 0.0],
            ..Default::default()
        };
        let out = shade(&r, &cam, &s, &ShLighting::identity(), &opts);
        let want = interpolate_vertex(&r, &mesh.faces, &colors);
        for i in 0..out.rgb.data.len() {
            let px = out.rgb.data[i];
            if !out.mask.data[i] {
                assert_eq!(px, [0.1, 0.0, 0.0], "{name}: background at {i}");
                continue;
            }
            let expect = match albedo {
                Albedo::Constant(c) => c,
                _ => want.data[i].to_array(),
            };
            for c in 0..3 {
                assert!(
                    (px[c] - expect[c]).abs() < 1e-5,
                    "{name}: pixel {i} channel {c}: {} vs {}",
                    px[c],
                    expect[c]
                );
            }
        }
    }
}

#[test]
fn sh_shading_is_albedo_times_irradiance_of_the_normal() {
    let mesh = uv_sphere(1.0, 20, 28);
    let cam = look_at(
        "c",
        48,
        48,
        0.9,
        Vec3::new(0.3, 0.2, 3.0),
        Vec3::ZERO,
        Vec3::Y,
    );
    let r = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    let light = test_light();
    let s = Surface {
        positions: &mesh.positions,
        faces: &mesh.faces,
        normals: &mesh.normals,
        albedo: Albedo::Constant([0.5, 0.8, 1.0]),
    };
    let out = shade(&r, &cam, &s, &light, &ShadeOptions::default());
    let n = interpolate_normals(&r, &mesh.faces, &mesh.normals);
    for i in 0..out.rgb.data.len() {
        if out.mask.data[i] {
            let e = light.irradiance(n.data[i]);
            for c in 0..3 {
                let want = [0.5, 0.8, 1.0][c] * e[c];
                assert!(
                    (out.rgb.data[i][c] - want).abs() < 1e-5,
                    "pixel {i} channel {c}"
                );
            }
        }
    }
}

#[test]
fn supersampling_averages_coverage_and_colour() {
    // A large quad whose right edge lies at pixel x = 10.5: column 10 is half covered.
    let cam = look_at(
        "c",
        20,
        8,
        0.9,
        Vec3::new(0.0, 0.0, -2.0),
        Vec3::ZERO,
        Vec3::Y,
    );
    let (fx, ..) = cam.focal_center();
    let xr = (10.5 - 10.0) / fx * 2.0; // camera x at depth 2 of pixel x = 10.5
                                       // Camera looks along +z from z = −2; its x axis is world −x (right = fwd × up).
    let pos = [
        Vec3::new(-xr, -5.0, 0.0),
        Vec3::new(-xr, 5.0, 0.0),
        Vec3::new(10.0, 5.0, 0.0),
        Vec3::new(10.0, -5.0, 0.0),
    ];
    assert!((cam.project(pos[0]).x - 10.5).abs() < 1e-4);
    let faces = [[0, 1, 2], [0, 2, 3]];
    let normals = [Vec3::NEG_Z; 4];
    let s = Surface {
        positions: &pos,
        faces: &faces,
        normals: &normals,
        albedo: Albedo::Constant([1.0, 0.5, 0.25]),
    };
    let opts = RenderOptions {
        supersample: 2,
        ..Default::default()
    };
    let out = render_rgb(&cam, &s, &ShLighting::identity(), &opts);
    for y in 0..8usize {
        for x in 0..20usize {
            let i = y * 20 + x;
            let want = if x < 10 {
                1.0
            } else if x == 10 {
                0.5
            } else {
                0.0
            };
            assert_eq!(out.coverage.data[i], want, "coverage at ({x},{y})");
            assert_eq!(out.mask.data[i], want >= 0.5);
            assert!(
                (out.rgb.data[i][1] - 0.5 * want).abs() < 1e-6,
                "colour at ({x},{y})"
            );
        }
    }
}

#[test]
fn boundary_vertices_of_a_sphere_lie_on_its_silhouette() {
    let mesh = uv_sphere(1.0, 40, 60);
    let d = 3.5f32;
    let cam = look_at(
        "c",
        128,
        128,
        0.8,
        Vec3::new(0.0, 0.0, d),
        Vec3::ZERO,
        Vec3::Y,
    );
    let r = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    let b = boundary_vertices(&cam, &mesh.positions, &r, &BoundaryOptions::default());
    let (fx, _, cx, cy, _) = cam.focal_center();
    let r_sil = fx / (d * d - 1.0).sqrt(); // f·tan(asin(R/d)) for R = 1
    assert!(b.len() >= 40, "only {} boundary vertices", b.len());
    let mut angles = Vec::new();
    for &i in &b {
        let p = cam.project(mesh.positions[i as usize]);
        let rr = ((p.x - cx).powi(2) + (p.y - cy).powi(2)).sqrt();
        assert!(
            (rr - r_sil).abs() < 2.0,
            "vertex {i} projects {rr} px from the centre, silhouette radius {r_sil}"
        );
        angles.push((p.y - cy).atan2(p.x - cx));
    }
    // All around the rim: no gap larger than 30° between consecutive boundary vertices.
    angles.sort_by(f32::total_cmp);
    let mut gap = angles[0] + std::f32::consts::TAU - angles[angles.len() - 1];
    for w in angles.windows(2) {
        gap = gap.max(w[1] - w[0]);
    }
    assert!(gap < 0.5, "largest angular gap {gap}");
    // A vertex on the far side projecting inside the disc is never a boundary vertex.
    let back = mesh.positions.iter().position(|p| p.z < -0.9).unwrap() as u32;
    assert!(!b.contains(&back));
}

#[test]
fn rim_vertices_of_a_sphere_face_sideways() {
    let mesh = uv_sphere(1.0, 40, 60);
    let d = 3.5f32;
    let eye = Vec3::new(0.3, 0.4, d);
    let cam = look_at("c", 48, 48, 0.8, eye, Vec3::ZERO, Vec3::Y);
    let rim = RimFinder::new(&mesh.faces, mesh.positions.len()).rim(&cam, &mesh.positions);
    let n = rim.iter().filter(|&&r| r).count();
    assert!(n >= 60, "only {n} rim vertices");
    // On a sphere the contour generator is where the normal ⟂ the ray: cos ≈ R/|eye|… the
    // 1-ring straddles it, so every rim vertex is within one ring spacing (4.5°) of it.
    for (i, p) in mesh.positions.iter().enumerate() {
        let ray = (*p - eye).normalize();
        let cos = p.normalize().dot(ray);
        if rim[i] {
            assert!(cos.abs() < 0.16, "rim vertex {i}: cos(normal, ray) = {cos}");
        } else if cos.abs() < 0.01 {
            panic!("vertex {i} on the contour generator (cos {cos}) is not a rim vertex");
        }
    }
    // At 48², the 3×3 window alone keeps camera-facing vertices; the rim filter drops them.
    let r = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    let all = boundary_vertices(&cam, &mesh.positions, &r, &BoundaryOptions::default());
    let on_rim =
        boundary_vertices_on_rim(&cam, &mesh.positions, &r, &rim, &BoundaryOptions::default());
    assert!(on_rim.iter().all(|i| all.contains(i) && rim[*i as usize]));
    assert!(
        on_rim.len() >= 30 && on_rim.len() < all.len(),
        "{} of {}",
        on_rim.len(),
        all.len()
    );
    // A wrong-length rim yields nothing rather than indexing out of bounds.
    assert!(boundary_vertices_on_rim(
        &cam,
        &mesh.positions,
        &r,
        &rim[1..],
        &BoundaryOptions::default()
    )
    .is_empty());
}

#[test]
fn rim_includes_open_borders() {
    // Two triangles of a square facing the camera: no fold, but every vertex is on the border.
    let faces = [[0u32, 1, 2], [0, 2, 3]];
    let p = [
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let cam = look_at(
        "c",
        32,
        32,
        0.8,
        Vec3::new(0.0, 0.0, 4.0),
        Vec3::ZERO,
        Vec3::Y,
    );
    let finder = RimFinder::new(&faces, 5);
    let mut q = p.to_vec();
    q.push(Vec3::ZERO); // a fifth, unreferenced vertex
    assert_eq!(finder.rim(&cam, &q), vec![true, true, true, true, false]);
    assert_eq!(finder.rim(&cam, &p), vec![false; 4], "wrong vertex count");
}

fn test_light() -> ShLighting {
    let mut l = ShLighting::identity();
    l.coeffs[0] = [2.6, 2.5, 2.3];
    l.coeffs[1] = [0.9, 0.8, 0.7]; // brighter from above (y)
    l.coeffs[2] = [0.4, 0.4, 0.5]; // and from +z
    l.coeffs[3] = [0.3, 0.0, -0.2];
    l.coeffs[6] = [0.2, 0.1, 0.1];
    l.coeffs[8] = [-0.1, 0.05, 0.1];
    l
}

fn golden_render() -> Shaded {
    let mesh = uv_sphere(1.0, 24, 32);
    let tex = checker_texture(64, 8, [0.9, 0.25, 0.1], [0.1, 0.35, 0.85]);
    let cam = look_at(
        "golden",
        64,
        64,
        0.8,
        Vec3::new(0.6, 0.9, 3.2),
        Vec3::ZERO,
        Vec3::Y,
    );
    let s = Surface::of_mesh(&mesh, Some(&tex));
    assert!(matches!(s.albedo, Albedo::Texture { .. }));
    let opts = RenderOptions {
        supersample: 3,
        ..Default::default()
    };
    render_rgb(&cam, &s, &test_light(), &opts)
}

#[test]
fn golden_textured_sh_sphere() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/sphere_checker_sh.png");
    let out = golden_render();
    if std::env::var("DDC_REGENERATE_GOLDEN").is_ok_and(|v| v == "1") {
        write_rgb_png(&path, &out.rgb).unwrap();
        eprintln!("regenerated {}", path.display());
    }
    let golden = read_rgb(&path)
        .unwrap_or_else(|e| panic!("{e}; run with DDC_REGENERATE_GOLDEN=1 to create it"));
    assert_eq!(golden.size(), (64, 64));
    let mut worst = (0.0f32, 0usize);
    for (i, (g, o)) in golden.data.iter().zip(&out.rgb.data).enumerate() {
        for c in 0..3 {
            // The golden file is 8-bit: compare on the 0–255 scale after quantising ours.
            let ours = (o[c].clamp(0.0, 1.0) * 255.0).round();
            let d = (ours - g[c] * 255.0).abs();
            if d > worst.0 {
                worst = (d, i);
            }
        }
    }
    assert!(
        worst.0 <= 2.0,
        "golden mismatch: {} levels at pixel {} (x {}, y {})",
        worst.0,
        worst.1,
        worst.1 % 64,
        worst.1 / 64
    );
    // The scene really is textured and lit: both checker colours and a range of shading.
    let lum: Vec<f32> = out
        .rgb
        .data
        .iter()
        .zip(&out.mask.data)
        .filter(|(_, &m)| m)
        .map(|(p, _)| p[0] + p[1] + p[2])
        .collect();
    assert!(lum.len() > 800);
    let reds = out
        .rgb
        .data
        .iter()
        .filter(|p| p[0] > 2.0 * p[2] && p[0] > 0.3)
        .count();
    let blues = out
        .rgb
        .data
        .iter()
        .filter(|p| p[2] > 2.0 * p[0] && p[2] > 0.3)
        .count();
    assert!(reds > 100 && blues > 100, "reds {reds}, blues {blues}");
}

#[test]
fn boundary_vertices_hidden_behind_another_part_are_excluded() {
    // Sphere A in front, sphere B behind and to the side, partly hidden by A.
    let a = uv_sphere(1.0, 30, 40);
    let b = uv_sphere(0.6, 30, 40);
    let offset = Vec3::new(1.1, 0.2, -1.5);
    let mut positions = a.positions.clone();
    positions.extend(b.positions.iter().map(|p| *p + offset));
    let n = a.positions.len() as u32;
    let mut faces = a.faces.clone();
    faces.extend(b.faces.iter().map(|f| f.map(|i| i + n)));
    let d = 3.5f32;
    let cam = look_at(
        "c",
        160,
        160,
        0.9,
        Vec3::new(0.0, 0.0, d),
        Vec3::ZERO,
        Vec3::Y,
    );
    let r = rasterize(&cam, &positions, &faces, &RasterOptions::default());
    let bv = boundary_vertices(&cam, &positions, &r, &BoundaryOptions::default());
    let (fx, _, cx, cy, _) = cam.focal_center();
    let r_a = fx / (d * d - 1.0).sqrt();
    let mut visible_b = 0;
    for &i in bv.iter().filter(|&&i| i >= n) {
        let p = cam.project(positions[i as usize]);
        let ra = ((p.x - cx).powi(2) + (p.y - cy).powi(2)).sqrt();
        assert!(ra > r_a - 2.0, "vertex {i} of the far sphere is {ra} px from A's centre, inside A's silhouette ({r_a} px)");
        visible_b += 1;
    }
    assert!(
        visible_b > 10,
        "the visible part of B's rim has boundary vertices: {visible_b}"
    );
}

#[test]
fn boundary_depth_test_rejects_a_rim_vertex_behind_an_occluder() {
    let mesh = uv_sphere(1.0, 30, 40);
    let cam = look_at(
        "c",
        128,
        128,
        0.8,
        Vec3::new(0.0, 0.0, 3.5),
        Vec3::ZERO,
        Vec3::Y,
    );
    let r = rasterize(
        &cam,
        &mesh.positions,
        &mesh.faces,
        &RasterOptions::default(),
    );
    let before = boundary_vertices(&cam, &mesh.positions, &r, &BoundaryOptions::default());
    let v = before[before.len() / 2];
    // A tiny triangle 2 m from the camera covering only the centre of v's pixel.
    let q = cam.project(mesh.positions[v as usize]);
    let (fx, fy, cx, cy, _) = cam.focal_center();
    let (px, py, z) = (q.x.floor() + 0.5, q.y.floor() + 0.5, 2.0);
    let to_world = cam.extrinsic.inverse();
    let at = |dx: f32, dy: f32| {
        to_world.transform_point3(Vec3::new(
            (px + dx - cx) / fx * z,
            (py + dy - cy) / fy * z,
            z,
        ))
    };
    let mut positions = mesh.positions.clone();
    let n = positions.len() as u32;
    positions.extend([at(-0.3, -0.3), at(0.3, -0.3), at(0.0, 0.3)]);
    let mut faces = mesh.faces.clone();
    let n_faces = faces.len() as u32;
    faces.push([n, n + 1, n + 2]);
    let r2 = rasterize(&cam, &positions, &faces, &RasterOptions::default());
    let pix = (q.y.floor() as usize) * 128 + q.x.floor() as usize;
    assert_eq!(
        r2.tri_id[pix], n_faces,
        "the occluder covers the vertex's pixel"
    );
    let after = boundary_vertices(
        &cam,
        &positions[..n as usize],
        &r2,
        &BoundaryOptions::default(),
    );
    assert!(
        !after.contains(&v),
        "vertex {v} is hidden behind the occluder at 2 m"
    );
    let lenient = BoundaryOptions {
        depth_eps: 1e6,
        ..Default::default()
    };
    assert!(
        boundary_vertices(&cam, &positions[..n as usize], &r2, &lenient).contains(&v),
        "without the depth test it counts"
    );
}

#[test]
fn inconsistent_inputs_do_not_panic() {
    let cam = look_at(
        "c",
        8,
        8,
        0.9,
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        Vec3::Y,
    );
    let mut r = ddc_render::Raster::empty(8, 8);
    r.tri_id[3] = 0;
    r.bary.truncate(5);
    let pos = [Vec3::ZERO; 3];
    let s = Surface {
        positions: &pos,
        faces: &[[0, 1, 9]],
        normals: &[],
        albedo: Albedo::Vertex(&[]),
    };
    let out = shade(
        &r,
        &cam,
        &s,
        &ShLighting::identity(),
        &ShadeOptions::default(),
    );
    assert_eq!(out.mask.count(), 0);
    assert!(boundary_vertices(&cam, &pos, &r, &BoundaryOptions::default()).is_empty());
    // A consistent raster over missing attributes shades black.
    let mut r = ddc_render::Raster::empty(8, 8);
    r.tri_id[3] = 0;
    let out = shade(
        &r,
        &cam,
        &s,
        &ShLighting::identity(),
        &ShadeOptions::default(),
    );
    assert_eq!(out.rgb.data[3], [0.0; 3]);
    assert_eq!(out.mask.count(), 1);
    let bad = ddc_render::Mask {
        width: 4,
        height: 4,
        data: vec![true; 3],
    };
    assert_eq!(bad.contour().count(), 0);
    assert!(ddc_render::dt::contour_distance(&bad)
        .data
        .iter()
        .all(|v| v.is_infinite()));
}
