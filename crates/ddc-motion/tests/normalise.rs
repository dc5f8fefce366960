//! Root DOF detection and the two normalisations on DOF values.

mod common;

use common::{skeleton, skeleton_with, walk, D};
use ddc_motion::{
    root_chain, FcLayout, MotionError, NormaliseConfig, Normaliser, RootDofs, Target,
    TranslationFrame, Window,
};
use glam::Vec3;

#[test]
fn detects_root_chain_translation_and_heading() {
    let s = skeleton();
    assert_eq!(root_chain(&s), vec![0, 1, 2, 3, 4, 5]);
    let root = RootDofs::detect(&s).unwrap();
    assert_eq!(root.translation, [0, 1, 2]);
    assert_eq!(root.rotation_y, 3);
    assert_eq!(root.rotations, vec![3, 4, 5]);
    assert!(root.y_is_outermost(&s));
    assert_eq!(root.heading_joint(&s), Some((3, 1.0)));
}

#[test]
fn detects_heading_in_other_rotation_orders() {
    // x, y, z order (BVH-like): y is found but is not the outermost rotation.
    let s = skeleton_with(1.0, [Vec3::X, Vec3::Y, Vec3::Z]);
    let root = RootDofs::detect(&s).unwrap();
    assert_eq!(root.rotation_y, 4);
    assert_eq!(root.rotations, vec![3, 4, 5]);
    assert!(!root.y_is_outermost(&s));
    let heading = NormaliseConfig {
        translation_frame: TranslationFrame::Heading,
        ..Default::default()
    };
    let err = Normaliser::new(&s, root.clone(), heading).unwrap_err();
    assert!(matches!(err, MotionError::Root(_)), "{err}");
    // The paper's subtraction still works on the DOF.
    Normaliser::new(&s, root, NormaliseConfig::default()).unwrap();
}

#[test]
fn detection_errors_and_explicit_override() {
    let mut s = skeleton();
    // Without a y rotation on the root chain.
    s.joints[3].axis = Vec3::Z;
    let err = RootDofs::detect(&s).unwrap_err();
    assert!(matches!(err, MotionError::Root(_)), "{err}");
    // An explicit override is accepted when in range, rejected otherwise.
    let root = RootDofs {
        translation: [0, 1, 2],
        rotation_y: 3,
        rotations: vec![3, 4, 5],
    };
    Normaliser::new(&s, root.clone(), NormaliseConfig::default()).unwrap();
    let bad = RootDofs {
        rotation_y: D,
        ..root.clone()
    };
    assert!(matches!(
        bad.validate(&s),
        Err(MotionError::IndexOutOfRange { .. })
    ));
    let dup = RootDofs {
        rotation_y: 2,
        ..root
    };
    assert!(matches!(dup.validate(&s), Err(MotionError::Root(_))));
    // No translation: the chain starts with a rotation.
    let mut s2 = skeleton();
    s2.joints[0].kind = ddc_core::JointKind::Revolute;
    assert!(RootDofs::detect(&s2).is_err());
}

#[test]
fn geometry_and_texture_normalisation_values() {
    let s = skeleton();
    let root = RootDofs::detect(&s).unwrap();
    let n = Normaliser::new(&s, root.clone(), NormaliseConfig::default()).unwrap();
    let frames = walk(6, true);
    let raw = Window::from_frames(&frames, 4, 2, D).unwrap();
    let geo = n.normalise(&raw, Target::Geometry).unwrap();
    let tex = n.normalise(&raw, Target::Texture).unwrap();
    let cur = &frames[4];
    for (f, src) in [2, 3, 4].into_iter().enumerate() {
        let (g, t, r) = (geo.frame(f).unwrap(), tex.frame(f).unwrap(), &frames[src]);
        for d in 0..D {
            let want_g = if d < 4 { r[d] - cur[d] } else { r[d] };
            let want_t = if d < 3 { r[d] - cur[d] } else { r[d] };
            assert!(
                (g[d] - want_g).abs() < 1e-6,
                "geometry row {f} dof {d}: {} vs {want_g}",
                g[d]
            );
            assert!(
                (t[d] - want_t).abs() < 1e-6,
                "texture row {f} dof {d}: {} vs {want_t}",
                t[d]
            );
        }
    }
    assert_eq!(&geo.current()[..4], &[0.0; 4], "ẑ_t = 0 and α̂_y,t = 0");
    assert_eq!(&tex.current()[..3], &[0.0; 3], "texture: ẑ_t = 0");
    assert_eq!(tex.current()[3], cur[3], "texture keeps the heading");

    // FC baseline: the non-global DOFs of the geometry window, frame-major.
    let fc = FcLayout::without_global(D, &root);
    assert_eq!(fc.dofs(), &[4, 5, 6, 7, 8]);
    let x = fc.features(&geo).unwrap();
    assert_eq!(x.len(), 3 * (D - 4));
    for f in 0..3 {
        for (j, &d) in fc.dofs().iter().enumerate() {
            assert_eq!(
                x[f * 5 + j],
                geo.frame(f).unwrap()[d],
                "fc frame {f} dof {d}"
            );
        }
    }
    assert_eq!(FcLayout::all(D).features(&geo).unwrap(), geo.values());
    assert!(FcLayout::from_dofs(D, vec![D]).is_err());
}

#[test]
fn heading_frame_rotates_relative_translation() {
    let s = skeleton_with(3.0, [Vec3::Y, Vec3::Z, Vec3::X]);
    let root = RootDofs::detect(&s).unwrap();
    let cfg = NormaliseConfig {
        translation_frame: TranslationFrame::Heading,
        wrap_rotation_y: true,
    };
    let n = Normaliser::new(&s, root, cfg).unwrap();
    let mut frames = walk(3, true);
    // Frame 2 (current) heads by 90° (weight 3: dof = π/6); frame 0 lies 1 m along world +x.
    frames[2][..4].copy_from_slice(&[0.0, 0.0, 0.0, std::f32::consts::FRAC_PI_6]);
    frames[0][..4].copy_from_slice(&[
        1.0,
        0.0,
        0.0,
        std::f32::consts::FRAC_PI_6 + 2.0 * std::f32::consts::PI,
    ]);
    let geo = n
        .normalise(
            &Window::from_frames(&frames, 2, 2, D).unwrap(),
            Target::Geometry,
        )
        .unwrap();
    let row = geo.frame(0).unwrap();
    // R_y(90°)⁻¹ maps world +x to +z.
    let got = Vec3::new(row[0], row[1], row[2]);
    assert!(
        got.distance(Vec3::Z) < 1e-5,
        "heading-frame translation {got:?}, want +z"
    );
    assert!(
        row[3].abs() < 1e-5,
        "wrapped heading difference {} (2π apart)",
        row[3]
    );
}

/// Regression (`ddc train` on a character built from a glTF rig failed with "heading-frame
/// translation needs the y rotation to be the outermost root rotation"): the importer chose
/// the root's Euler order for gimbal margin alone, and it could put y inside. Both shared rigs
/// now import with the heading outermost, so the heading-frame normalisation accepts them and
/// keeps the current frame's heading and position at zero.
#[test]
fn regression_gltf_rigs_take_the_heading_frame_normalisation() {
    use ddc_motion::{Normaliser, RootDofs, Target, TranslationFrame, Window};
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../ddc-formats/tests/data");
    for rig in ["greenman/greenman.glb", "rigged_figure/RiggedFigure.glb"] {
        let c = ddc_formats::gltf_import::import(data.join(rig)).expect("import");
        let skeleton = &c.skeleton;
        let root = RootDofs::detect(skeleton).expect("root dofs");
        assert!(
            root.y_is_outermost(skeleton),
            "{rig}: the heading is not outermost"
        );
        let config = ddc_motion::NormaliseConfig {
            translation_frame: TranslationFrame::Heading,
            ..Default::default()
        };
        let n = Normaliser::new(skeleton, root.clone(), config).expect(rig);
        let (_, clip) = c.clips.last().expect("a clip");
        let frames = &clip.frames;
        let t = frames.len() - 1;
        let w = Window::from_frames(frames, t, 2, skeleton.dofs.len()).expect("window");
        let m = n.normalise(&w, Target::Geometry).expect("normalise");
        let cur = m.current();
        for d in root.global_dofs() {
            assert!(
                cur[d].abs() < 1e-6,
                "{rig}: dof {d} of the current frame is {}",
                cur[d]
            );
        }
    }
}
