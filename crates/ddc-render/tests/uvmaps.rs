//! TexNet's uv-space inputs: the atlas's coverage against a naive point-in-triangle test, the
//! camera map and the normal map against hand-computed values.

use ddc_core::rng::SplitMix64;
use ddc_render::uvmaps::{
    anchor, input_channels, planar_to_rgb, rgb_to_planar, texnet_input_into, UvAtlas,
    CAMERA_CHANNELS, CAMERA_MAP_METRES,
};
use glam::{Vec2, Vec3};

/// A jittered grid of `nx × ny` quads (two triangles each) spanning `lo..hi` in uv, its
/// vertices numbered from `base`.
fn chart(
    lo: Vec2,
    hi: Vec2,
    nx: usize,
    ny: usize,
    base: u32,
    rng: &mut SplitMix64,
) -> (Vec<Vec2>, Vec<[u32; 3]>) {
    let mut uvs = Vec::new();
    let step = (hi - lo) / Vec2::new(nx as f32, ny as f32);
    for j in 0..=ny {
        for i in 0..=nx {
            let mut p = lo + step * Vec2::new(i as f32, j as f32);
            if i > 0 && i < nx && j > 0 && j < ny {
                let r = Vec2::new(rng.unit_f32() - 0.5, rng.unit_f32() - 0.5);
                p += r * step * 0.6;
            }
            uvs.push(p);
        }
    }
    let at = |i: usize, j: usize| base + (j * (nx + 1) + i) as u32;
    let mut faces = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            // Alternate the winding too: uv charts of real meshes mix both.
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            if (i + j) % 2 == 0 {
                faces.push([a, b, c]);
                faces.push([a, c, d]);
            } else {
                faces.push([a, d, b]);
                faces.push([b, d, c]);
            }
        }
    }
    (uvs, faces)
}

/// Twice the signed area of (a, b, p).
fn edge(a: Vec2, b: Vec2, p: Vec2) -> f64 {
    let (a, b, p) = (a.as_dvec2(), b.as_dvec2(), p.as_dvec2());
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

/// Whether `p` lies in the closed triangle.
fn inside(t: [Vec2; 3], p: Vec2) -> bool {
    let e = [
        edge(t[0], t[1], p),
        edge(t[1], t[2], p),
        edge(t[2], t[0], p),
    ];
    e.iter().all(|&x| x >= 0.0) || e.iter().all(|&x| x <= 0.0)
}

#[test]
fn uv_atlas_covers_every_texel_inside_the_charts_exactly_once_and_none_outside() {
    let mut rng = SplitMix64::new(7);
    let (mut uvs, mut faces) = chart(
        Vec2::new(0.031, 0.047),
        Vec2::new(0.47, 0.93),
        7,
        11,
        0,
        &mut rng,
    );
    let (u2, f2) = chart(
        Vec2::new(0.53, 0.11),
        Vec2::new(0.97, 0.61),
        5,
        4,
        uvs.len() as u32,
        &mut rng,
    );
    uvs.extend(u2);
    faces.extend(f2);
    for size in [37u32, 64, 128] {
        let atlas = UvAtlas::new(&faces, &uvs, size);
        let coverage = atlas.coverage();
        let mut faces_of_texel = vec![Vec::new(); atlas.plane()];
        for (t, f, b) in atlas.texels() {
            faces_of_texel[t].push((f, b));
        }
        let mut inside_count = 0;
        for y in 0..size {
            for x in 0..size {
                let t = (y * size + x) as usize;
                let uv = Vec2::new(
                    (x as f32 + 0.5) / size as f32,
                    1.0 - (y as f32 + 0.5) / size as f32,
                );
                let containing: Vec<usize> = (faces.iter().enumerate())
                    .filter(|(_, f)| inside(f.map(|i| uvs[i as usize]), uv))
                    .map(|(i, _)| i)
                    .collect();
                let want = !containing.is_empty();
                inside_count += want as usize;
                assert_eq!(
                    coverage[t], want,
                    "size {size} texel ({x}, {y}) uv {uv}: covered {} want {want}",
                    coverage[t]
                );
                assert!(
                    faces_of_texel[t].len() <= 1,
                    "size {size} texel ({x}, {y}) listed {} times",
                    faces_of_texel[t].len()
                );
                if let Some(&(f, b)) = faces_of_texel[t].first() {
                    assert!(containing.contains(&(f as usize)), "size {size} texel ({x}, {y}): face {f} does not contain it ({containing:?})");
                    let c = faces[f as usize].map(|i| uvs[i as usize]);
                    let back = c[0] * b[0] + c[1] * b[1] + c[2] * b[2];
                    let d = (back - uv).length();
                    assert!(d < 1e-5, "size {size} texel ({x}, {y}): barycentrics give uv {back}, want {uv} (diff {d:e})");
                }
            }
        }
        assert_eq!(atlas.covered(), inside_count, "size {size}");
        assert!(inside_count > 0);
    }
}

/// One triangle whose positions equal its uvs (z = 0), unit normals +z, at 4 × 4 texels.
fn unit_triangle() -> (Vec<Vec2>, Vec<[u32; 3]>, Vec<Vec3>) {
    let uvs = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 1.0),
    ];
    let positions = uvs.iter().map(|u| u.extend(0.0)).collect();
    (uvs, vec![[0, 1, 2]], positions)
}

#[test]
fn camera_map_of_a_known_camera_matches_hand_computed_values() {
    let (uvs, faces, positions) = unit_triangle();
    let atlas = UvAtlas::new(&faces, &uvs, 4);
    let camera = Vec3::new(0.125, 0.125, 2.0);
    let a = anchor(&positions);
    assert!((a - Vec3::new(1.0 / 3.0, 1.0 / 3.0, 0.0)).length() < 1e-7);
    let mut map = vec![f32::NAN; CAMERA_CHANNELS * 16];
    atlas
        .camera_map_into(&faces, &positions, camera, a, &mut map)
        .unwrap();
    let at = |c: usize, x: usize, y: usize| map[c * 16 + y * 4 + x];
    // Texel (0, 3) is uv (0.125, 0.125): its surface point is right below the camera.
    let rel = [
        (0.125 - 1.0 / 3.0) / CAMERA_MAP_METRES,
        (0.125 - 1.0 / 3.0) / CAMERA_MAP_METRES,
        2.0 / CAMERA_MAP_METRES,
    ];
    let view_03 = [0.0, 0.0, 1.0];
    // Texel (1, 2) is uv (0.375, 0.375): the camera is (−0.25, −0.25, 2) away.
    let len = (0.25f32 * 0.25 * 2.0 + 4.0).sqrt();
    let view_12 = [-0.25 / len, -0.25 / len, 2.0 / len];
    for c in 0..3 {
        for (x, y) in [(0, 3), (1, 2)] {
            assert!(
                (at(c, x, y) - rel[c]).abs() < 1e-6,
                "position channel {c} texel ({x}, {y}): {} want {}",
                at(c, x, y),
                rel[c]
            );
        }
        assert!(
            (at(3 + c, 0, 3) - view_03[c]).abs() < 1e-6,
            "view channel {c} texel (0, 3): {}",
            at(3 + c, 0, 3)
        );
        assert!(
            (at(3 + c, 1, 2) - view_12[c]).abs() < 1e-6,
            "view channel {c} texel (1, 2): {} want {}",
            at(3 + c, 1, 2),
            view_12[c]
        );
    }
    // Texel (3, 0) is uv (0.875, 0.875), outside the triangle: zero in every channel.
    for c in 0..CAMERA_CHANNELS {
        assert_eq!(at(c, 3, 0), 0.0, "channel {c} outside the chart");
    }
}

#[test]
fn texnet_input_stacks_the_window_normals_then_the_camera_map() {
    let (uvs, faces, positions) = unit_triangle();
    let atlas = UvAtlas::new(&faces, &uvs, 4);
    let up = vec![Vec3::Z; 3];
    // Unnormalised, tilted normals: the map holds the interpolated, renormalised normal.
    let tilted = vec![
        Vec3::new(0.0, 2.0, 2.0),
        Vec3::new(0.0, 3.0, 3.0),
        Vec3::new(0.0, 1.0, 1.0),
    ];
    let mut out = vec![f32::NAN; input_channels(1) * 16];
    texnet_input_into(
        &atlas,
        &faces,
        &[&tilted, &up],
        &positions,
        Vec3::new(0.0, 0.0, 3.0),
        &mut out,
    )
    .unwrap();
    let covered = atlas.coverage();
    let h = std::f32::consts::FRAC_1_SQRT_2;
    for (t, &cov) in covered.iter().enumerate() {
        let want: [f32; 6] = if cov {
            [0.0, h, h, 0.0, 0.0, 1.0]
        } else {
            [0.0; 6]
        };
        for (c, w) in want.iter().enumerate() {
            let got = out[c * 16 + t];
            assert!(
                (got - w).abs() < 1e-6,
                "normal channel {c} texel {t}: {got} want {w}"
            );
        }
    }
    let mut cam = vec![0.0; CAMERA_CHANNELS * 16];
    atlas
        .camera_map_into(
            &faces,
            &positions,
            Vec3::new(0.0, 0.0, 3.0),
            anchor(&positions),
            &mut cam,
        )
        .unwrap();
    assert_eq!(
        &out[6 * 16..],
        &cam[..],
        "the camera map follows the normal maps"
    );
    let short = &mut vec![0.0; input_channels(1) * 16 - 1];
    assert!(texnet_input_into(
        &atlas,
        &faces,
        &[&tilted, &up],
        &positions,
        Vec3::ZERO,
        short
    )
    .is_err());
}

#[test]
fn planar_and_interleaved_textures_round_trip() {
    let mut rng = SplitMix64::new(3);
    let img = ddc_render::RgbImage {
        width: 5,
        height: 5,
        data: (0..25)
            .map(|_| [rng.unit_f32(), rng.unit_f32(), rng.unit_f32()])
            .collect(),
    };
    let planar = rgb_to_planar(&img);
    assert_eq!(planar[25 + 7], img.data[7][1], "channel 1 of texel 7");
    assert_eq!(planar_to_rgb(&planar, 5).unwrap(), img);
    assert!(planar_to_rgb(&planar[1..], 5).is_err());
}
