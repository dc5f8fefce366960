//! The dome frames the actor (`ddc_studio::framing`): a character standing 2 m from the
//! studio's origin and walking 3 m is filmed by a dome refitted to the performance, with the
//! actor inside every mask and at least 40 % of its height; the studio's fixed dome would not
//! have framed it.

use ddc_formats::capture::MotionSplit;
use ddc_studio::cameras::dome;
use ddc_studio::cloth::ClothParams;
use ddc_studio::framing::{framing_of, MIN_HEIGHT_FRACTION};
use ddc_studio::motions::{generate, MotionKind, MotionSpec};
use ddc_studio::rig::{build_rig, lbs};
use ddc_studio::*;

#[test]
fn an_offset_walking_actor_is_in_every_mask_at_40_percent_of_the_height() {
    let ours = procedural_character(Preset::Tiny, 5);
    // No garment: the cloth is not what this test is about.
    let seg: Vec<u8> = ours
        .segmentation
        .iter()
        .map(|&l| if l == 12 { 5 } else { l })
        .collect();
    let ch = Character::from_parts(
        ours.mesh.clone(),
        ours.skeleton.clone(),
        ours.skin.clone(),
        seg,
        ours.texture.clone(),
        None,
    )
    .unwrap();
    let rig = build_rig();
    let mut motion = generate(
        &rig,
        &MotionSpec::new("wave", MotionKind::ArmSwing, 0.8, 0.8),
        5,
    );
    motion.frames.truncate(24);
    motion.frame_ids.truncate(24);
    // DOFs 0 and 2 are the root's x and z translations (metres): 2 m to the side, 3 m walked.
    let t_last = (motion.frames.len() - 1) as f32;
    for (t, f) in motion.frames.iter_mut().enumerate() {
        f[0] += 2.0;
        f[2] += 3.0 * t as f32 / t_last - 1.5;
    }
    let (cameras, test, image) = (8, 1, 64);
    // The studio's fixed dome does not frame this performance.
    let posed: Vec<Vec<glam::Vec3>> = motion
        .frames
        .iter()
        .map(|d| {
            lbs(
                &ch.mesh.positions,
                &ch.skin.influences,
                &ch.bone_transforms(d),
            )
        })
        .collect();
    let frames: Vec<&[glam::Vec3]> = posed.iter().map(Vec::as_slice).collect();
    let (fixed, _) = dome(cameras, test, image, 3);
    let (h, out) = framing_of(&fixed, &frames, 1);
    println!(
        "fixed dome: smallest height {:.0} %, {out} views × frames cut",
        100.0 * h
    );
    assert!(
        h < MIN_HEIGHT_FRACTION || out > 0,
        "the fixed dome already frames it"
    );

    let dir = tempfile::tempdir().unwrap();
    let opts = FilmOptions {
        seed: 3,
        cameras,
        test_cameras: test,
        image,
        supersample: 1,
        cloth: ClothParams::default(),
        overwrite: false,
        preset: "custom".into(),
        fit_dome: true,
    };
    let nm = NamedMotion::new("walk", motion.clone(), MotionSplit::Train);
    let r = synth_character(&ch, &[nm], dir.path(), &opts, &|_| {}).unwrap();
    let f = r.framing;
    println!("{f:?}");
    assert!(f.refitted && f.outside == 0 && f.min_height_fraction >= MIN_HEIGHT_FRACTION);
    // Every mask: the actor inside the image (no foreground on the border) and tall enough.
    let masks = dir.path().join("foregroundSegmentation");
    let mut checked = 0;
    for c in 0..cameras {
        for t in 0..motion.frames.len() {
            let p = masks
                .join(c.to_string())
                .join(format!("image_c_{c}_f_{t}.png"));
            let m = image::open(&p).unwrap().to_luma8();
            let (w, h) = m.dimensions();
            let rows: Vec<u32> = (0..h)
                .filter(|&y| (0..w).any(|x| m.get_pixel(x, y).0[0] >= 128))
                .collect();
            let border = (0..w)
                .any(|x| m.get_pixel(x, 0).0[0] >= 128 || m.get_pixel(x, h - 1).0[0] >= 128)
                || (0..h)
                    .any(|y| m.get_pixel(0, y).0[0] >= 128 || m.get_pixel(w - 1, y).0[0] >= 128);
            let (lo, hi) = (
                rows.first().copied().unwrap_or(0),
                rows.last().copied().unwrap_or(0),
            );
            let frac = (hi + 1 - lo) as f32 / h as f32;
            assert!(
                !rows.is_empty() && !border,
                "camera {c} frame {t}: actor cut or absent"
            );
            assert!(
                frac >= MIN_HEIGHT_FRACTION - 1.0 / h as f32,
                "camera {c} frame {t}: {frac:.2} of the height"
            );
            checked += 1;
        }
    }
    println!("{checked} masks checked");
}

/// Regression (the fallback dome went to the farthest dome tried, 55 m away at 3°, so the
/// actor was ~10 pixels tall at 64²): a walk too long to keep the actor 40 % tall in every
/// view is filmed from the nearest dome whose smallest height is within 95 % of the best,
/// with the actor inside every view.
#[test]
fn regression_an_unframeable_walk_is_filmed_from_a_near_dome() {
    // A 1.7 m column walking 6 m along z: too far to stay 40 % tall in every view.
    let column: Vec<glam::Vec3> = (0..40)
        .map(|i| {
            let a = i as f32 * 0.9;
            glam::Vec3::new(0.2 * a.cos(), 1.7 * (i % 10) as f32 / 9.0, 0.2 * a.sin())
        })
        .collect();
    let posed: Vec<Vec<glam::Vec3>> = (0..30)
        .map(|t| {
            let z = 6.0 * t as f32 / 29.0 - 3.0;
            column
                .iter()
                .map(|p| *p + glam::Vec3::new(0.0, 0.0, z))
                .collect()
        })
        .collect();
    let frames: Vec<&[glam::Vec3]> = posed.iter().map(Vec::as_slice).collect();
    let (cams, _, f) = ddc_studio::framing::framed_dome(8, 1, 64, 3, &frames, true).unwrap();
    println!("{f:?}");
    assert!(f.refitted && f.outside == 0, "inside every view: {f:?}");
    assert!(
        f.min_height_fraction < MIN_HEIGHT_FRACTION,
        "a fallback: {f:?}"
    );
    let (h, out) = framing_of(&cams, &frames, 1);
    assert_eq!(out, 0);
    assert!(h > 0.0);
    assert!(
        f.radius < 30.0 && f.fov > 5f32.to_radians(),
        "a near dome, not the farthest tried: {f:?}"
    );
}
