//! Dressing a rig (`ddc_character::dress`): the garment fits the rig's own size (the same rig
//! scaled ×0.5 and ×2 gets the same garment scaled), keeps every texel of the old texture,
//! labels its top ring as a waistband and the rest as the garment, and a rig without legs
//! is an error naming them.

use ddc_character::dress::{dress, GarmentKind, WAISTBAND_LABEL};
use ddc_character::segment::{segment_from_bones, BodyPart, BoneLabel};
use ddc_formats::gltf_import::{import, GltfCharacter};
use std::collections::BTreeMap;
use std::path::Path;

fn rig() -> GltfCharacter {
    import(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../ddc-formats/tests/data/rigged_figure/RiggedFigure.glb"),
    )
    .unwrap()
}

/// The rig with every length multiplied by `s`.
fn scaled(s: f32) -> GltfCharacter {
    let mut g = rig();
    for p in &mut g.mesh.positions {
        *p *= s;
    }
    for j in &mut g.skeleton.joints {
        j.offset *= s;
    }
    g
}

/// [`dress`] of `g` in its rest pose (all DOFs zero), the default length.
fn dress_at_rest(
    kind: GarmentKind,
    g: &mut GltfCharacter,
    labels: &mut Vec<u8>,
    seg: &ddc_character::segment::Segmentation,
    texture: &mut image::RgbImage,
) -> ddc_character::Result<ddc_character::dress::Fitted> {
    let rest = vec![0.0; g.skeleton.dofs.len()];
    dress(
        kind,
        None,
        &mut g.mesh,
        &g.skeleton,
        &mut g.skin,
        labels,
        seg,
        texture,
        &rest,
    )
}

#[test]
fn the_garment_scales_with_the_rig_and_keeps_the_old_texture() {
    let mut fits = Vec::new();
    for s in [0.5f32, 1.0, 2.0] {
        let mut g = scaled(s);
        let seg = segment_from_bones(&g.mesh, &g.skeleton, &g.skin, &BTreeMap::new()).unwrap();
        let mut labels = seg.labels.clone();
        let n = g.mesh.vertex_count();
        // A template with uvs and a texture, to check that the old texels stay put.
        g.mesh.uvs = g
            .mesh
            .positions
            .iter()
            .map(|p| glam::Vec2::new(0.5 + 0.1 * p.x / s, 0.5 + 0.1 * p.y / s))
            .collect();
        g.mesh.face_uvs = g.mesh.faces.clone();
        let old_uvs = g.mesh.uvs.clone();
        let mut texture =
            image::RgbImage::from_fn(40, 20, |x, y| image::Rgb([x as u8 * 6, y as u8 * 12, 99]));
        let old = texture.clone();
        let f = dress_at_rest(GarmentKind::Skirt, &mut g, &mut labels, &seg, &mut texture).unwrap();
        println!("×{s}: {f:?}");
        let m = g.mesh.vertex_count();
        assert_eq!(m, n + f.vertices);
        assert_eq!((labels.len(), g.skin.influences.len()), (m, m));
        assert!(g.mesh.faces.iter().flatten().all(|&v| (v as usize) < m));
        assert_eq!(g.mesh.face_uvs.len(), g.mesh.faces.len());
        let garment = labels[n..].iter().filter(|&&l| l == 12).count();
        let band = labels[n..]
            .iter()
            .filter(|&&l| l == WAISTBAND_LABEL)
            .count();
        assert!(
            band > 0 && garment + band == f.vertices,
            "{band} band, {garment} garment"
        );
        for (i, v) in g.mesh.positions[n..].iter().enumerate() {
            assert!(
                v.y <= f.top + 1e-5 * s && v.y >= f.top - f.length - 1e-5 * s,
                "vertex {i}: {v}"
            );
        }
        // Old texels at their old place, old uvs scaled into their share of the width.
        for (x, y, p) in old.enumerate_pixels() {
            assert_eq!(texture.get_pixel(x, y), p, "texel ({x}, {y})");
        }
        let keep = old.width() as f32 / texture.width() as f32;
        for (i, (a, b)) in old_uvs.iter().zip(&g.mesh.uvs).enumerate() {
            assert!(
                (a.x * keep - b.x).abs() < 1e-6 && a.y == b.y,
                "uv {i}: {a} → {b}"
            );
        }
        assert!(g.mesh.uvs[old_uvs.len()..]
            .iter()
            .all(|u| u.x > keep && u.x < 1.0));
        fits.push((s, f));
    }
    let (_, unit) = &fits[1];
    for (s, f) in &fits {
        let rel = |a: f32, b: f32| (a - s * b).abs() / (s * b).abs().max(1e-6);
        for (what, a, b) in [
            ("leg length", f.leg_length, unit.leg_length),
            ("top", f.top, unit.top),
            ("length", f.length, unit.length),
            ("top radius x", f.top_radius.x, unit.top_radius.x),
            ("hem radius z", f.hem_radius.y, unit.hem_radius.y),
        ] {
            assert!(rel(a, b) < 1e-4, "×{s}: {what} {a} is not {s} × {b}");
        }
        assert_eq!(f.vertices, unit.vertices, "×{s}");
    }
}

#[test]
fn a_rig_without_legs_is_an_error_naming_them() {
    let mut g = rig();
    // Every leg bone relabelled as torso: no legs left.
    let legless: BTreeMap<String, BoneLabel> = g
        .skin
        .bones
        .iter()
        .filter(|b| b.contains("leg"))
        .map(|b| (b.clone(), BoneLabel::Part(BodyPart::Torso)))
        .collect();
    assert!(!legless.is_empty());
    let seg = segment_from_bones(&g.mesh, &g.skeleton, &g.skin, &legless).unwrap();
    let mut labels = seg.labels.clone();
    let mut texture = image::RgbImage::new(4, 4);
    let e = dress_at_rest(GarmentKind::Dress, &mut g, &mut labels, &seg, &mut texture).unwrap_err();
    assert!(e.to_string().contains("left leg"), "{e}");
}
