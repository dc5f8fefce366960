//! Loss values against plain-Rust (f64) computations and gradients against central
//! differences on the autodiff flex backend.
//!
//! Tolerances: values relative 1e-4 (f32 sums of a few hundred terms); gradients relative
//! 1e-2 of `max(|fd|, 0.1 · max |fd|)` with eps 1e-3 (positions, angles) or 1e-2 (linear
//! inputs), on random subsets of entries.

mod shading_common;

use burn::tensor::Tensor;
use ddc_core::glam::Vec3;
use ddc_learn::losses::{
    boundary_edges, chroma_loss, erode_mask, lighting_loss, photometric_loss, rgb_to_uv,
    silhouette_loss, Arap, Laplacian, LossError, SilhouetteImage, SilhouetteOptions,
    SilhouetteStep, SilhouetteView, BT601_UV,
};
use ddc_render::procedural::look_at;
use ddc_render::{
    boundary_vertices, boundary_vertices_on_rim, BoundaryOptions, GrayImage, Mask, RimFinder,
};
use ddc_testkit::{assert_gradient_scaled, central_differences_at};
use shading_common::*;

fn scalar(t: Tensor<1>) -> f64 {
    values(t)[0] as f64
}

fn rel_close(name: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs().max(1e-6),
        "{name}: {got} vs naive {want}"
    );
}

#[test]
fn image_losses_match_naive() {
    let dev = device();
    let mut rng = Lcg(1);
    let m = 300;
    let a: Vec<f32> = (0..m * 3).map(|_| rng.next()).collect();
    let b: Vec<f32> = (0..m * 3).map(|_| rng.next()).collect();
    let mask: Vec<f32> = (0..m).map(|i| (i % 3 != 0) as u8 as f32).collect();
    let (ta, tb) = (t2(a.clone(), [m, 3], &dev), t2(b.clone(), [m, 3], &dev));
    let uv = |p: &[f32]| -> [f64; 2] {
        std::array::from_fn(|r| (0..3).map(|c| BT601_UV[r][c] as f64 * p[c] as f64).sum())
    };
    let (mut light, mut chroma, mut photo) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..m {
        let (p, q) = (&a[3 * i..3 * i + 3], &b[3 * i..3 * i + 3]);
        let (up, uq) = (uv(p), uv(q));
        chroma += (up[0] - uq[0]).powi(2) + (up[1] - uq[1]).powi(2);
        for c in 0..3 {
            let d = p[c] as f64 - q[c] as f64;
            light += d * d;
            photo += mask[i] as f64 * d.abs();
        }
    }
    rel_close(
        "lighting",
        scalar(lighting_loss(ta.clone(), tb.clone()).unwrap()),
        light,
        1e-4,
    );
    rel_close(
        "chroma",
        scalar(chroma_loss(ta.clone(), tb.clone()).unwrap()),
        chroma,
        1e-4,
    );
    let tm = t2(mask, [m, 1], &dev);
    rel_close(
        "photometric",
        scalar(photometric_loss(ta.clone(), tb.clone(), tm).unwrap()),
        photo,
        1e-4,
    );
    let bad = t2(vec![0.0; 6], [2, 3], &dev);
    assert!(matches!(
        lighting_loss(ta.clone(), bad.clone()),
        Err(LossError::Shape { .. })
    ));
    assert!(photometric_loss(ta, tb, bad).is_err());
}

#[test]
fn chroma_of_greys_is_zero() {
    let dev = device();
    let uv = values(rgb_to_uv(t2(
        vec![0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0],
        [4, 3],
        &dev,
    )));
    for v in &uv[..6] {
        assert!(v.abs() < 1e-5, "grey has chroma {uv:?}");
    }
    // Pure red: U = −0.147, V = 0.615 (BT.601).
    assert!(
        (uv[6] + 0.1471).abs() < 1e-3 && (uv[7] - 0.6148).abs() < 1e-3,
        "{uv:?}"
    );
}

#[test]
fn image_loss_gradients_match_finite_differences() {
    let dev = device();
    let mut rng = Lcg(2);
    let m = 40;
    let a: Vec<f32> = (0..m * 3).map(|_| rng.next()).collect();
    let b: Vec<f32> = (0..m * 3).map(|_| rng.next()).collect();
    let mask: Vec<f32> = (0..m).map(|i| (i % 4 != 0) as u8 as f32).collect();
    let idx: Vec<usize> = (0..15).map(|_| rng.index(m * 3)).collect();
    type LossFn = fn(Tensor<2>, Tensor<2>, Tensor<2>) -> Tensor<1>;
    let cases: [(&str, LossFn); 3] = [
        ("lighting", |x, y, _| lighting_loss(x, y).unwrap()),
        ("chroma", |x, y, _| chroma_loss(x, y).unwrap()),
        ("photometric", |x, y, w| photometric_loss(x, y, w).unwrap()),
    ];
    for (name, f) in cases {
        let eval = |x: &[f32]| {
            scalar(f(
                t2(x.to_vec(), [m, 3], &dev),
                t2(b.clone(), [m, 3], &dev),
                t2(mask.clone(), [m, 1], &dev),
            ))
        };
        let x = t2(a.clone(), [m, 3], &dev).require_grad();
        let g = f(
            x.clone(),
            t2(b.clone(), [m, 3], &dev),
            t2(mask.clone(), [m, 1], &dev),
        )
        .backward();
        let ad = values(x.grad(&g).unwrap());
        let fd = central_differences_at(&a, &idx, 1e-3, |x| eval(x));
        assert_gradient_scaled(name, &ad, &fd, &idx, 1e-2, 1e-3);
    }
}

#[test]
fn erosion_shrinks_a_square() {
    let (w, h) = (9, 9);
    let mask: Vec<bool> = (0..w * h)
        .map(|i| (2..7).contains(&(i % w)) && (2..7).contains(&(i / w)))
        .collect();
    let e = erode_mask(&mask, w, h, 1).unwrap();
    let kept: Vec<usize> = (0..w * h).filter(|&i| e[i]).collect();
    let want: Vec<usize> = (0..w * h)
        .filter(|&i| (3..6).contains(&(i % w)) && (3..6).contains(&(i / w)))
        .collect();
    assert_eq!(kept, want);
    assert_eq!(erode_mask(&mask, w, h, 0).unwrap(), mask);
    assert!(erode_mask(&mask, w, h + 1, 1).is_err());
}

/// Image silhouettes of the scene's sphere scaled by 0.92 (so the model is too large).
fn silhouettes(
    size: u32,
) -> (
    ddc_core::Mesh,
    Vec<ddc_core::Camera>,
    Vec<ddc_render::Raster>,
    Vec<SilhouetteImage>,
) {
    let (mesh, cams, rasters) = scene(size, 3, 8);
    let small: Vec<Vec3> = mesh.positions.iter().map(|p| *p * 0.92).collect();
    let images = cams
        .iter()
        .map(|c| {
            let r = ddc_render::rasterize(c, &small, &mesh.faces, &Default::default());
            SilhouetteImage::from_mask(&r.mask())
        })
        .collect();
    (mesh, cams, rasters, images)
}

#[test]
fn silhouette_matches_naive() {
    let dev = device();
    let (mesh, cams, rasters, images) = silhouettes(48);
    let normals = mesh.vertex_normals(&mesh.positions);
    let boundary: Vec<Vec<u32>> = cams
        .iter()
        .zip(&rasters)
        .map(|(c, r)| boundary_vertices(c, &mesh.positions, r, &BoundaryOptions::default()))
        .collect();
    let mesh_edges = mesh.edges();
    let segments: Vec<Vec<[u32; 2]>> = boundary
        .iter()
        .map(|b| boundary_edges(&mesh_edges, b))
        .collect();
    assert!(segments.iter().all(|s| s.len() > 10), "boundary segments");
    let views: Vec<SilhouetteView<'_>> = (0..3)
        .map(|v| SilhouetteView {
            camera: &cams[v],
            frame: 0,
            image: &images[v],
            boundary: &boundary[v],
            edges: &segments[v],
            model: None,
        })
        .collect();
    let n = mesh.vertex_count();
    let step = SilhouetteStep::new(
        &views,
        &mesh.positions,
        &normals,
        n,
        &SilhouetteOptions::default(),
        &dev,
    )
    .unwrap();
    assert!(step.model_to_data_count() > 30 && step.data_to_model_count() > 30);
    // Most boundary normals agree with the image normals for a shrunk copy of the model.
    let agree = step.rho.iter().filter(|&&r| r == 1.0).count();
    assert!(
        agree * 10 >= step.rho.len() * 8,
        "ρ = 1 for only {agree} of {}",
        step.rho.len()
    );
    let loss = silhouette_loss(t_points(&mesh.positions, &dev), &step).unwrap();
    let (mut m2d, mut d2m, mut k) = (0.0f64, 0.0f64, 0usize);
    for v in 0..3 {
        for &i in &boundary[v] {
            let p = cams[v].project(mesh.positions[i as usize]);
            let d = ddc_render::texture::sample_gray(&images[v].signed, p.x, p.y) as f64;
            m2d += step.rho[k] as f64 * d * d;
            k += 1;
        }
        // Nearest point over boundary vertices and boundary segments, in f64.
        let uv = |i: u32| {
            let p = cams[v].project(mesh.positions[i as usize]);
            (p.x as f64, p.y as f64)
        };
        for c in &images[v].contour {
            let (cx, cy) = (c.x as f64, c.y as f64);
            let mut best = boundary[v]
                .iter()
                .map(|&i| {
                    let (x, y) = uv(i);
                    (x - cx).powi(2) + (y - cy).powi(2)
                })
                .fold(f64::INFINITY, f64::min);
            for &[a, b] in &segments[v] {
                let ((ax, ay), (bx, by)) = (uv(a), uv(b));
                let (ex, ey) = (bx - ax, by - ay);
                let t = (((cx - ax) * ex + (cy - ay) * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
                best = best.min((ax + t * ex - cx).powi(2) + (ay + t * ey - cy).powi(2));
            }
            d2m += best;
        }
    }
    rel_close(
        "model → data",
        scalar(loss.model_to_data.clone()),
        m2d,
        1e-4,
    );
    rel_close(
        "data → model",
        scalar(loss.data_to_model.clone()),
        d2m,
        1e-4,
    );
    rel_close("total", scalar(loss.total()), m2d + d2m, 1e-4);
}

/// Regression (the silhouette fit shrank the model at low resolution): with the model's
/// scale `s` as the only unknown, the silhouette loss is lowest at the scale the image was
/// rendered with. Measuring to contour-pixel centres (D_c = 0 half a pixel inside the edge)
/// and pulling contour pixels to vertices only put the minimum several percent low at 40².
#[test]
fn regression_silhouette_minimum_is_not_biased_inwards() {
    let dev = device();
    let (mesh, cams, _) = scene(40, 4, 12);
    let truth = 0.92f32;
    let scaled = |s: f32| -> Vec<Vec3> { mesh.positions.iter().map(|p| *p * s).collect() };
    let raster = |c: &ddc_core::Camera, p: &[Vec3]| {
        ddc_render::rasterize(c, p, &mesh.faces, &Default::default())
    };
    let images: Vec<SilhouetteImage> = (cams.iter())
        .map(|c| SilhouetteImage::from_mask(&raster(c, &scaled(truth)).mask()))
        .collect();
    let rims = RimFinder::new(&mesh.faces, mesh.vertex_count());
    let mesh_edges = mesh.edges();
    let loss_at = |s: f32| -> f64 {
        let pos = scaled(s);
        let normals = mesh.vertex_normals(&pos);
        let rasters: Vec<_> = cams.iter().map(|c| raster(c, &pos)).collect();
        let own: Vec<GrayImage> = (rasters.iter())
            .map(|r| SilhouetteImage::from_mask(&r.mask()).signed)
            .collect();
        let boundary: Vec<Vec<u32>> = (cams.iter().zip(&rasters))
            .map(|(c, r)| {
                let rim = rims.rim(c, &pos);
                boundary_vertices_on_rim(c, &pos, r, &rim, &Default::default())
            })
            .collect();
        let segments: Vec<Vec<[u32; 2]>> = boundary
            .iter()
            .map(|b| boundary_edges(&mesh_edges, b))
            .collect();
        let views: Vec<SilhouetteView<'_>> = (0..cams.len())
            .map(|v| SilhouetteView {
                camera: &cams[v],
                frame: 0,
                image: &images[v],
                boundary: &boundary[v],
                edges: &segments[v],
                model: Some(&own[v]),
            })
            .collect();
        let n = mesh.vertex_count();
        let opts = SilhouetteOptions::default();
        let step = SilhouetteStep::new(&views, &pos, &normals, n, &opts, &dev).unwrap();
        scalar(
            silhouette_loss(t_points(&pos, &dev), &step)
                .unwrap()
                .total(),
        )
    };
    let grid: Vec<f32> = (0..=60).map(|i| 0.85 + 0.0025 * i as f32).collect();
    let losses: Vec<f64> = grid.iter().map(|&s| loss_at(s)).collect();
    let best = (0..grid.len())
        .min_by(|&a, &b| losses[a].total_cmp(&losses[b]))
        .unwrap();
    assert!(
        (grid[best] - truth).abs() <= 0.01,
        "loss is lowest at scale {} (loss {:.2}), the image's scale is {truth} (loss {:.2})",
        grid[best],
        losses[best],
        loss_at(truth)
    );
}

#[test]
fn rho_follows_normal_agreement() {
    let dev = device();
    // A disc silhouette seen by a camera on +z; a vertex right of the disc.
    let cam = look_at(
        "c",
        64,
        64,
        50f32.to_radians(),
        Vec3::new(0.0, 0.0, 3.0),
        Vec3::ZERO,
        Vec3::Y,
    );
    let mask = Mask::from_fn(64, 64, |x, y| {
        (x as f32 - 31.5).powi(2) + (y as f32 - 31.5).powi(2) < 100.0
    });
    let img = SilhouetteImage::from_mask(&mask);
    let p = [Vec3::new(0.7, 0.0, 0.0), Vec3::new(0.7, 0.0, 0.0)];
    let nrm = [Vec3::X, Vec3::NEG_X];
    let mut rho = Vec::new();
    for i in 0..2 {
        let b = [0u32];
        let views = [SilhouetteView {
            camera: &cam,
            frame: 0,
            image: &img,
            boundary: &b,
            edges: &[],
            model: None,
        }];
        let step = SilhouetteStep::new(
            &views,
            &p[i..i + 1],
            &nrm[i..i + 1],
            1,
            &SilhouetteOptions::default(),
            &dev,
        )
        .unwrap();
        rho.push(step.rho[0]);
    }
    assert_eq!(rho, vec![1.0, 0.0], "outward normal kept, inward rejected");
    let n = img.normal(50.0, 32.0).unwrap();
    assert!(
        n.x > 0.99,
        "image normal right of the disc points right: {n:?}"
    );
}

#[test]
fn silhouette_gradients_match_finite_differences() {
    let dev = device();
    let (mesh, cams, rasters, mut images) = silhouettes(32);
    // A distance image that is a bilinear polynomial of the pixel position: bilinear sampling
    // reproduces it exactly, so the loss is smooth across pixel cells and FD is meaningful.
    for img in &mut images {
        img.signed = GrayImage::from_fn(32, 32, |x, y| {
            let (x, y) = (x as f32 + 0.5, y as f32 + 0.5);
            2.0 + 0.3 * x - 0.2 * y + 0.01 * x * y
        });
    }
    let normals = mesh.vertex_normals(&mesh.positions);
    let boundary: Vec<Vec<u32>> = cams
        .iter()
        .zip(&rasters)
        .map(|(c, r)| boundary_vertices(c, &mesh.positions, r, &BoundaryOptions::default()))
        .collect();
    let mesh_edges = mesh.edges();
    let segments: Vec<Vec<[u32; 2]>> = boundary
        .iter()
        .map(|b| boundary_edges(&mesh_edges, b))
        .collect();
    let views: Vec<SilhouetteView<'_>> = (0..3)
        .map(|v| SilhouetteView {
            camera: &cams[v],
            frame: 0,
            image: &images[v],
            boundary: &boundary[v],
            edges: &segments[v],
            model: None,
        })
        .collect();
    let n = mesh.vertex_count();
    let step = SilhouetteStep::new(
        &views,
        &mesh.positions,
        &normals,
        n,
        &SilhouetteOptions::default(),
        &dev,
    )
    .unwrap();
    let pos: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
    let eval = |p: &[f32], grad: bool| {
        let t = t2(p.to_vec(), [n, 3], &dev);
        let t = if grad { t.require_grad() } else { t };
        (
            silhouette_loss(t.clone().reshape([1, n, 3]), &step).unwrap(),
            t,
        )
    };
    let mut rng = Lcg(4);
    let b0: Vec<u32> = boundary.iter().flatten().copied().collect();
    let idx: Vec<usize> = (0..12)
        .map(|_| 3 * b0[rng.index(b0.len())] as usize + rng.index(3))
        .collect();
    for half in 0..2 {
        let pick = |l: ddc_learn::losses::SilhouetteLoss| {
            if half == 0 {
                l.model_to_data
            } else {
                l.data_to_model
            }
        };
        let (l, t) = eval(&pos, true);
        let g = pick(l).backward();
        let ad = values(t.grad(&g).unwrap());
        let fd = central_differences_at(&pos, &idx, 1e-3, |p| scalar(pick(eval(p, false).0)));
        assert_gradient_scaled(
            if half == 0 {
                "model → data"
            } else {
                "data → model"
            },
            &ad,
            &fd,
            &idx,
            1e-2,
            1e-2,
        );
    }
}

#[test]
fn laplacian_matches_naive_and_finite_differences() {
    let dev = device();
    let (mesh, _, _) = scene(8, 1, 5);
    let n = mesh.vertex_count();
    let adj = mesh.adjacency();
    let mut rng = Lcg(8);
    let s: Vec<f32> = (0..n).map(|_| rng.range(0.5, 2.0)).collect();
    let lap = Laplacian::new(&adj, &s, &dev).unwrap();
    let coarse: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
    let fine: Vec<f32> = coarse.iter().map(|c| c + rng.range(-0.05, 0.05)).collect();
    let naive = |f: &[f32]| -> f64 {
        let d = |i: usize, c: usize| (f[3 * i + c] - coarse[3 * i + c]) as f64;
        (0..n)
            .map(|i| {
                let r: f64 = (0..3)
                    .map(|c| {
                        (adj[i].len() as f64 * d(i, c)
                            - adj[i].iter().map(|&j| d(j as usize, c)).sum::<f64>())
                        .powi(2)
                    })
                    .sum();
                s[i] as f64 * r
            })
            .sum()
    };
    let eval = |f: &[f32], grad: bool| {
        let t = t2(f.to_vec(), [n, 3], &dev);
        let t = if grad { t.require_grad() } else { t };
        (
            lap.loss(
                t.clone().reshape([1, n, 3]),
                t2(coarse.clone(), [n, 3], &dev).reshape([1, n, 3]),
            )
            .unwrap(),
            t,
        )
    };
    rel_close(
        "Laplacian",
        scalar(eval(&fine, false).0),
        naive(&fine),
        1e-4,
    );
    let (l, t) = eval(&fine, true);
    let g = l.backward();
    let ad = values(t.grad(&g).unwrap());
    let idx: Vec<usize> = (0..12).map(|_| rng.index(3 * n)).collect();
    let fd = central_differences_at(&fine, &idx, 1e-3, |f| naive(f));
    assert_gradient_scaled("Laplacian", &ad, &fd, &idx, 1e-2, 1e-3);
    assert!(Laplacian::new(&adj, &s[1..], &dev).is_err());
}

#[test]
fn arap_matches_naive_and_finite_differences() {
    let dev = device();
    let mut rng = Lcg(12);
    let k = 10;
    let nodes: Vec<Vec3> = (0..k)
        .map(|_| {
            Vec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            )
        })
        .collect();
    // Ring graph plus chords, CSR.
    let nb: Vec<Vec<u32>> = (0..k)
        .map(|i| {
            vec![
                ((i + 1) % k) as u32,
                ((i + k - 1) % k) as u32,
                ((i + 3) % k) as u32,
            ]
        })
        .collect();
    let mut offsets = vec![0u32];
    let indices: Vec<u32> = nb.iter().flatten().copied().collect();
    for l in &nb {
        offsets.push(offsets.last().unwrap() + l.len() as u32);
    }
    let u: Vec<f32> = (0..indices.len()).map(|_| rng.range(0.5, 1.5)).collect();
    let arap = Arap::new(&nodes, &offsets, &indices, &u, &dev).unwrap();
    let a: Vec<f32> = (0..3 * k).map(|_| rng.range(-0.8, 0.8)).collect();
    let t: Vec<f32> = (0..3 * k).map(|_| rng.range(-0.3, 0.3)).collect();
    let naive = |a: &[f32], t: &[f32]| -> f64 {
        let v = |x: &[f32], i: usize| Vec3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
        let mut sum = 0.0f64;
        for kk in 0..k {
            let r = ddc_character::euler_to_matrix(v(a, kk));
            for (e, &l) in indices[offsets[kk] as usize..offsets[kk + 1] as usize]
                .iter()
                .enumerate()
            {
                let l = l as usize;
                let d = r * (nodes[l] - nodes[kk]) + v(t, kk) + nodes[kk] - (nodes[l] + v(t, l));
                sum +=
                    u[offsets[kk] as usize + e] as f64 * (d.x.abs() + d.y.abs() + d.z.abs()) as f64;
            }
        }
        sum
    };
    let eval = |a: &[f32], t: &[f32], grad: bool| {
        let (ta, tt) = (t2(a.to_vec(), [k, 3], &dev), t2(t.to_vec(), [k, 3], &dev));
        let (ta, tt) = if grad {
            (ta.require_grad(), tt.require_grad())
        } else {
            (ta, tt)
        };
        (
            arap.loss(ta.clone().reshape([1, k, 3]), tt.clone().reshape([1, k, 3]))
                .unwrap(),
            ta,
            tt,
        )
    };
    rel_close("ARAP", scalar(eval(&a, &t, false).0), naive(&a, &t), 1e-4);
    let (l, ta, tt) = eval(&a, &t, true);
    let g = l.backward();
    let (ga, gt) = (values(ta.grad(&g).unwrap()), values(tt.grad(&g).unwrap()));
    let idx: Vec<usize> = (0..3 * k).collect();
    // L1 has kinks where a component of d_kl is 0: the f64 naive loss with eps 1e-4 stays on
    // one side of them for these random parameters.
    let fd = central_differences_at(&a, &idx, 1e-4, |x| naive(x, &t));
    assert_gradient_scaled("ARAP d/da", &ga, &fd, &idx, 1e-2, 1e-3);
    let fd = central_differences_at(&t, &idx, 1e-4, |x| naive(&a, x));
    assert_gradient_scaled("ARAP d/dt", &gt, &fd, &idx, 1e-2, 1e-3);
    assert!(Arap::new(&nodes, &offsets[1..], &indices, &u, &dev).is_err());
}
