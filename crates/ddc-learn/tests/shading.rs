//! Differentiable shading against ddc-render's plain-f32 renderer and finite differences.
//!
//! Tolerances (f32 throughout): values against ddc-render 1e-4 – 2e-3 absolute (stated per
//! test); gradients against central differences with eps 1e-3 (positions, metres) or 1e-2
//! (linear inputs), relative 1e-2 of `max(|fd|, 0.1 · max |fd|)`, on random subsets.

mod shading_common;

use burn::tensor::{Int, Tensor, TensorData};
use ddc_core::glam::Vec3;
use ddc_learn::shading::{
    sample_bilinear, sh_basis, shade, PixelSet, ShadeError, ShadeInputs, Texture, ViewCameras,
    ViewRaster,
};
use ddc_render::{Albedo, GrayImage, RgbImage, ShLighting, ShadeOptions, Surface};
use ddc_testkit::{assert_gradient_scaled, central_differences_at};
use shading_common::*;

/// Random lighting near white: `[V · 27]`.
fn lighting(views: usize, rng: &mut Lcg) -> Vec<f32> {
    (0..views * 27)
        .map(|i| {
            if i % 27 < 3 {
                3.0
            } else {
                rng.range(-0.4, 0.4)
            }
        })
        .collect()
}

/// A texture that is a bilinear polynomial of the texel position (so bilinear sampling is
/// exact and smooth across texel cells): `[S · S · 3]`.
fn smooth_texture(s: usize) -> Vec<f32> {
    let mut v = Vec::with_capacity(s * s * 3);
    for y in 0..s {
        for x in 0..s {
            let (fx, fy) = (x as f32 / s as f32, y as f32 / s as f32);
            v.extend([
                0.2 + 0.5 * fx + 0.2 * fy,
                0.7 - 0.3 * fx * fy,
                0.3 + 0.4 * fy - 0.1 * fx,
            ]);
        }
    }
    v
}

#[test]
fn projection_matches_camera_project() {
    let dev = device();
    let (mesh, cams, _) = scene(32, 3, 6);
    let frames = [0u32, 1, 0];
    let cameras = ViewCameras::new(&cams, &frames, &dev).unwrap();
    let moved: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|p| *p + Vec3::new(0.1, -0.2, 0.05))
        .collect();
    let verts = Tensor::cat(
        vec![t_points(&mesh.positions, &dev), t_points(&moved, &dev)],
        0,
    );
    let got = values(cameras.project(verts));
    let n = mesh.vertex_count();
    for (v, cam) in cams.iter().enumerate() {
        let pts = if frames[v] == 0 {
            &mesh.positions
        } else {
            &moved
        };
        for (i, p) in pts.iter().enumerate() {
            let want = cam.project(*p);
            let g = &got[(v * n + i) * 3..(v * n + i) * 3 + 3];
            for c in 0..3 {
                let err = (g[c] - want[c]).abs();
                assert!(
                    err <= 1e-4 * want[c].abs().max(1.0),
                    "view {v} vertex {i} axis {c}: {} vs {}",
                    g[c],
                    want[c]
                );
            }
        }
    }
}

#[test]
fn barycentrics_match_rasterizer() {
    let dev = device();
    let (mesh, cams, rasters) = scene(40, 2, 8);
    let views: Vec<ViewRaster<'_>> = rasters.iter().map(ViewRaster::from).collect();
    let pixels = PixelSet::from_mesh(&mesh, &views, &[0, 0], &dev).unwrap();
    let cameras = ViewCameras::new(&cams, &[0, 0], &dev).unwrap();
    let proj = cameras.project(t_points(&mesh.positions, &dev));
    let bary = values(ddc_learn::shading::barycentrics(proj, &pixels));
    assert!(pixels.len() > 200, "scene covers {} pixels", pixels.len());
    for (k, &row) in pixels.pixel_rows().iter().enumerate() {
        let (v, i) = (row as usize / (40 * 40), row as usize % (40 * 40));
        let want = rasters[v].bary[i];
        for c in 0..3 {
            let err = (bary[3 * k + c] - want[c]).abs();
            assert!(
                err < 2e-4,
                "pixel {k} (view {v}, index {i}) corner {c}: {} vs {}",
                bary[3 * k + c],
                want[c]
            );
        }
    }
}

#[test]
fn sh_basis_matches_render() {
    let dev = device();
    let mut rng = Lcg(3);
    let normals: Vec<Vec3> = (0..50)
        .map(|_| {
            Vec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            )
            .normalize()
        })
        .collect();
    let flat: Vec<f32> = normals.iter().flat_map(|n| n.to_array()).collect();
    let got = values(sh_basis(t2(flat, [50, 3], &dev)));
    for (k, n) in normals.iter().enumerate() {
        let want = ddc_render::sh_basis(*n);
        for j in 0..9 {
            assert!(
                (got[9 * k + j] - want[j]).abs() < 1e-6,
                "normal {k} basis {j}"
            );
        }
    }
}

#[test]
fn bilinear_sampling_matches_render() {
    let dev = device();
    let mut rng = Lcg(11);
    let (w, h) = (7usize, 5usize);
    let img: Vec<f32> = (0..2 * w * h).map(|_| rng.next()).collect();
    let pts: Vec<[f32; 2]> = (0..60)
        .map(|_| [rng.range(-1.0, 8.0), rng.range(-1.0, 6.0)])
        .collect();
    let layer: Vec<i64> = (0..60).map(|k| (k % 2) as i64).collect();
    let xy: Vec<f32> = pts.iter().flatten().copied().collect();
    let got = values(sample_bilinear(
        t2(img.clone(), [2 * w * h, 1], &dev),
        w,
        h,
        Tensor::<1, Int>::from_data(TensorData::new(layer.clone(), [60]), &dev),
        t2(xy, [60, 2], &dev),
    ));
    for (k, p) in pts.iter().enumerate() {
        let l = layer[k] as usize;
        let gray =
            GrayImage::from_vec(w as u32, h as u32, img[l * w * h..(l + 1) * w * h].to_vec())
                .unwrap();
        let want = ddc_render::texture::sample_gray(&gray, p[0], p[1]);
        assert!(
            (got[k] - want).abs() < 1e-5,
            "sample {k} at {p:?}: {} vs {want}",
            got[k]
        );
    }
}

#[test]
fn shade_matches_render() {
    let dev = device();
    let (mesh, cams, rasters) = scene(40, 2, 8);
    let s = 16usize;
    let tex = smooth_texture(s);
    let mut rng = Lcg(5);
    let light = lighting(2, &mut rng);
    let views: Vec<ViewRaster<'_>> = rasters.iter().map(ViewRaster::from).collect();
    let pixels = PixelSet::from_mesh(&mesh, &views, &[0, 0], &dev).unwrap();
    let cameras = ViewCameras::new(&cams, &[0, 0], &dev).unwrap();
    let texture = Texture::from_rows(t2(tex.clone(), [s * s, 3], &dev), s, s).unwrap();
    let out = shade(ShadeInputs {
        verts: t_points(&mesh.positions, &dev),
        cameras: &cameras,
        pixels: &pixels,
        texture: &texture,
        lighting: t2(light.clone(), [2, 27], &dev),
    })
    .unwrap();
    let got = values(out.to_images(&pixels));
    let rgb = RgbImage::from_vec(
        s as u32,
        s as u32,
        tex.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
    )
    .unwrap();
    let normals = mesh.vertex_normals(&mesh.positions);
    let surface = Surface {
        positions: &mesh.positions,
        faces: &mesh.faces,
        normals: &normals,
        albedo: Albedo::Texture {
            uvs: &mesh.uvs,
            face_uvs: &mesh.face_uvs,
            texture: &rgb,
        },
    };
    for v in 0..2 {
        let l = ShLighting::from_flat(light[v * 27..(v + 1) * 27].try_into().unwrap());
        let want = ddc_render::shade(
            &rasters[v],
            &cams[v],
            &surface,
            &l,
            &ShadeOptions::default(),
        );
        for (i, px) in want.rgb.data.iter().enumerate() {
            for c in 0..3 {
                let g = got[(v * 1600 + i) * 3 + c];
                assert!(
                    (g - px[c]).abs() < 2e-3,
                    "view {v} pixel {i} channel {c}: {g} vs {}",
                    px[c]
                );
            }
        }
    }
}

#[test]
fn shade_batches_frames_and_texture_layers() {
    // View 1 shows frame 1 (the mesh moved and squashed) with texture layer 1.
    let dev = device();
    let (mesh, cams, _) = scene(32, 2, 8);
    let moved: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|p| Vec3::new(p.x + 0.1, 0.8 * p.y, p.z))
        .collect();
    let frames = [&mesh.positions, &moved];
    let rasters: Vec<_> = (0..2)
        .map(|v| ddc_render::rasterize(&cams[v], frames[v], &mesh.faces, &Default::default()))
        .collect();
    let s = 8usize;
    let tex0 = smooth_texture(s);
    let tex1: Vec<f32> = tex0.iter().map(|t| 1.0 - t).collect();
    let mut rng = Lcg(6);
    let light = lighting(2, &mut rng);
    let views: Vec<ViewRaster<'_>> = rasters.iter().map(ViewRaster::from).collect();
    let pixels = PixelSet::from_mesh(&mesh, &views, &[0, 1], &dev)
        .unwrap()
        .with_texture_layers(&[0, 1])
        .unwrap();
    let cameras = ViewCameras::new(&cams, &[0, 1], &dev).unwrap();
    let both: Vec<f32> = tex0.iter().chain(&tex1).copied().collect();
    let texture = Texture::from_rows(t2(both, [2 * s * s, 3], &dev), s, s).unwrap();
    let verts = Tensor::cat(
        vec![t_points(&mesh.positions, &dev), t_points(&moved, &dev)],
        0,
    );
    let out = shade(ShadeInputs {
        verts,
        cameras: &cameras,
        pixels: &pixels,
        texture: &texture,
        lighting: t2(light.clone(), [2, 27], &dev),
    })
    .unwrap();
    let got = values(out.to_images(&pixels));
    for v in 0..2 {
        let tex = if v == 0 { &tex0 } else { &tex1 };
        let rgb = RgbImage::from_vec(
            s as u32,
            s as u32,
            tex.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
        )
        .unwrap();
        let normals = mesh.vertex_normals(frames[v]);
        let surface = Surface {
            positions: frames[v],
            faces: &mesh.faces,
            normals: &normals,
            albedo: Albedo::Texture {
                uvs: &mesh.uvs,
                face_uvs: &mesh.face_uvs,
                texture: &rgb,
            },
        };
        let l = ShLighting::from_flat(light[v * 27..(v + 1) * 27].try_into().unwrap());
        let want = ddc_render::shade(
            &rasters[v],
            &cams[v],
            &surface,
            &l,
            &ShadeOptions::default(),
        );
        for (i, px) in want.rgb.data.iter().enumerate() {
            for c in 0..3 {
                let g = got[(v * 1024 + i) * 3 + c];
                assert!(
                    (g - px[c]).abs() < 2e-3,
                    "view {v} pixel {i} channel {c}: {g} vs {}",
                    px[c]
                );
            }
        }
    }
}

#[test]
fn shade_gradients_match_finite_differences() {
    let dev = device();
    let (mesh, cams, rasters) = scene(24, 2, 6);
    let s = 8usize;
    let tex = smooth_texture(s);
    let mut rng = Lcg(9);
    let light = lighting(2, &mut rng);
    let views: Vec<ViewRaster<'_>> = rasters.iter().map(ViewRaster::from).collect();
    let pixels = PixelSet::from_mesh(&mesh, &views, &[0, 0], &dev).unwrap();
    let cameras = ViewCameras::new(&cams, &[0, 0], &dev).unwrap();
    let n = mesh.vertex_count();
    let pos: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
    let weights: Vec<f32> = (0..pixels.len() * 3)
        .map(|_| rng.range(-1.0, 1.0))
        .collect();
    let run = |pos: &[f32], tex: &[f32], light: &[f32], grad: bool| {
        let mk = |v: Vec<f32>, shape: [usize; 2]| {
            let t = t2(v, shape, &dev);
            if grad {
                t.require_grad()
            } else {
                t
            }
        };
        let verts3 = mk(pos.to_vec(), [n, 3]);
        let tex_t = mk(tex.to_vec(), [s * s, 3]);
        let light_t = mk(light.to_vec(), [2, 27]);
        let texture = Texture::from_rows(tex_t.clone(), s, s).unwrap();
        let out = shade(ShadeInputs {
            verts: verts3.clone().reshape([1, n, 3]),
            cameras: &cameras,
            pixels: &pixels,
            texture: &texture,
            lighting: light_t.clone(),
        })
        .unwrap();
        (out.color, verts3, tex_t, light_t)
    };
    let loss_host = |c: Tensor<2>| -> f64 {
        values(c)
            .iter()
            .zip(&weights)
            .map(|(a, b)| *a as f64 * *b as f64)
            .sum()
    };
    let (color, v_t, tex_t, l_t) = run(&pos, &tex, &light, true);
    let w_t = t2(weights.clone(), [pixels.len(), 3], &dev);
    let grads = (color * w_t).sum().backward();
    let g_pos = values(v_t.grad(&grads).unwrap());
    let g_tex = values(tex_t.grad(&grads).unwrap());
    let g_light = values(l_t.grad(&grads).unwrap());
    // Vertex coordinates of vertices that some covered pixel uses.
    let mut used: Vec<usize> = pixels
        .pixel_faces()
        .iter()
        .flat_map(|&f| mesh.faces[f as usize])
        .map(|v| v as usize)
        .collect();
    used.sort_unstable();
    used.dedup();
    let idx: Vec<usize> = (0..12)
        .map(|_| 3 * used[rng.index(used.len())] + rng.index(3))
        .collect();
    let fd = central_differences_at(&pos, &idx, 1e-3, |p| {
        loss_host(run(p, &tex, &light, false).0)
    });
    assert_gradient_scaled("d loss / d vertex", &g_pos, &fd, &idx, 1e-2, 1e-3);
    let tidx: Vec<usize> = (0..10).map(|_| rng.index(s * s * 3)).collect();
    let fd = central_differences_at(&tex, &tidx, 1e-2, |t| {
        loss_host(run(&pos, t, &light, false).0)
    });
    assert_gradient_scaled("d loss / d texel", &g_tex, &fd, &tidx, 1e-2, 1e-3);
    let lidx: Vec<usize> = (0..54).step_by(5).collect();
    let fd = central_differences_at(&light, &lidx, 1e-2, |l| {
        loss_host(run(&pos, &tex, l, false).0)
    });
    assert_gradient_scaled("d loss / d lighting", &g_light, &fd, &lidx, 1e-2, 1e-3);
}

#[test]
fn bilinear_gradients_match_finite_differences() {
    let dev = device();
    let mut rng = Lcg(21);
    let (w, h) = (6usize, 4usize);
    let img: Vec<f32> = (0..w * h * 2).map(|_| rng.next()).collect();
    // Sample positions well inside texel cells, so ±eps never crosses a cell edge.
    let xy: Vec<f32> = (0..20)
        .flat_map(|_| {
            [
                rng.index(w - 1) as f32 + 0.5 + rng.range(0.2, 0.8),
                rng.index(h - 1) as f32 + 0.5 + rng.range(0.2, 0.8),
            ]
        })
        .collect();
    let wts: Vec<f32> = (0..40).map(|_| rng.range(-1.0, 1.0)).collect();
    let layer = || Tensor::<1, Int>::from_data(TensorData::new(vec![0i64; 20], [20]), &dev);
    let eval = |img: &[f32], xy: &[f32], grad: bool| {
        let (i, p) = (
            t2(img.to_vec(), [w * h, 2], &dev),
            t2(xy.to_vec(), [20, 2], &dev),
        );
        let (i, p) = if grad {
            (i.require_grad(), p.require_grad())
        } else {
            (i, p)
        };
        (sample_bilinear(i.clone(), w, h, layer(), p.clone()), i, p)
    };
    let host = |t: Tensor<2>| -> f64 {
        values(t)
            .iter()
            .zip(&wts)
            .map(|(a, b)| (*a * *b) as f64)
            .sum()
    };
    let (out, i_t, p_t) = eval(&img, &xy, true);
    let grads = (out * t2(wts.clone(), [20, 2], &dev)).sum().backward();
    let (g_img, g_xy) = (
        values(i_t.grad(&grads).unwrap()),
        values(p_t.grad(&grads).unwrap()),
    );
    let idx: Vec<usize> = (0..40).collect();
    let fd = central_differences_at(&xy, &idx, 1e-3, |p| host(eval(&img, p, false).0));
    assert_gradient_scaled("d sample / d xy", &g_xy, &fd, &idx, 1e-2, 1e-3);
    let iidx: Vec<usize> = (0..w * h * 2).collect();
    let fd = central_differences_at(&img, &iidx, 1e-2, |i| host(eval(i, &xy, false).0));
    assert_gradient_scaled("d sample / d image", &g_img, &fd, &iidx, 1e-2, 1e-3);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let dev = device();
    let (mesh, cams, rasters) = scene(16, 1, 4);
    let ids = vec![mesh.faces.len() as u32; 16 * 16];
    let bad = [ViewRaster {
        width: 16,
        height: 16,
        tri_id: &ids,
    }];
    assert!(matches!(
        PixelSet::from_mesh(&mesh, &bad, &[0], &dev),
        Err(ShadeError::Index { .. })
    ));
    let short = [ViewRaster {
        width: 16,
        height: 16,
        tri_id: &ids[..10],
    }];
    assert!(matches!(
        PixelSet::from_mesh(&mesh, &short, &[0], &dev),
        Err(ShadeError::Size { .. })
    ));
    let mut cam = cams[0].clone();
    cam.width = 0;
    assert!(matches!(
        ViewCameras::new(&[cam], &[0], &dev),
        Err(ShadeError::Camera { .. })
    ));
    let views: Vec<ViewRaster<'_>> = rasters.iter().map(ViewRaster::from).collect();
    let pixels = PixelSet::from_mesh(&mesh, &views, &[0], &dev).unwrap();
    let cameras = ViewCameras::new(&cams, &[0], &dev).unwrap();
    let texture = Texture::from_rows(t2(vec![0.5; 12], [4, 3], &dev), 2, 2).unwrap();
    let r = shade(ShadeInputs {
        verts: t_points(&mesh.positions, &dev),
        cameras: &cameras,
        pixels: &pixels,
        texture: &texture,
        lighting: t2(vec![0.0; 9], [1, 9], &dev),
    });
    assert!(matches!(r, Err(ShadeError::Size { .. })));
    assert!(Texture::from_rows(t2(vec![0.5; 15], [5, 3], &dev), 2, 2).is_err());
    assert!(pixels.clone().with_texture_layers(&[0, 1]).is_err());
}
