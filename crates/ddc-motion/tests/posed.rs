//! Windows built from frames posed once equal windows posed directly (`ddc_motion::posed`),
//! for every feature option, both translation frames and a weighted heading DOF.

mod common;

use common::{character, character_on, rotated_y, skeleton_with, translated, walk};
use ddc_character::Skinning;
use ddc_motion::{
    window_frame_indices, FeatureConfig, MotionInputs, NodeTranslation, NormaliseConfig,
    PosedFrame, RotationEncoding, TranslationFrame,
};
use ddc_testkit::max_abs_diff;
use glam::Vec3;

#[test]
fn windows_from_posed_frames_equal_windows_posed_directly() {
    let characters = [
        character(),
        character_on(skeleton_with(3.0, [Vec3::Y, Vec3::Z, Vec3::X])),
    ];
    // A walk that moves and turns, so that every window has its own normalisation.
    let frames = translated(
        &rotated_y(&walk(9, true), 0.7, 3, 1.0),
        Vec3::new(0.3, 0.0, -2.0),
    );
    let mut worst = 0f64;
    for c in &characters {
        for skinning in [Skinning::Dqs, Skinning::Lbs] {
            for rotation in [RotationEncoding::AxisAngle, RotationEncoding::Euler] {
                for node_translation in
                    [NodeTranslation::Position, NodeTranslation::SkinTranslation]
                {
                    for translation_frame in [TranslationFrame::World, TranslationFrame::Heading] {
                        let features = FeatureConfig {
                            skinning,
                            rotation,
                            node_translation,
                        };
                        let norm = NormaliseConfig {
                            translation_frame,
                            ..Default::default()
                        };
                        let m = MotionInputs::new(c, 2, features, norm).unwrap();
                        assert!(m.reuses_posed_frames());
                        let mut posed: Vec<PosedFrame> =
                            frames.iter().map(|_| PosedFrame::new(c)).collect();
                        for (p, f) in posed.iter_mut().zip(&frames) {
                            m.pose_frame_into(c, f, p).unwrap();
                        }
                        let mut ws = m.workspace(c);
                        let mut eg = vec![0.0; m.eg_len(c)];
                        let mut delta = vec![0.0; m.delta_len(c)];
                        for t in 0..frames.len() {
                            let (want_eg, want_delta) = m.geometry(c, &frames, t).unwrap();
                            ws.raw.fill(&frames, t).unwrap();
                            let rows: Vec<&PosedFrame> =
                                window_frame_indices(t, 2).map(|u| &posed[u]).collect();
                            m.geometry_from_posed_into(c, &mut ws, &rows, &mut eg, &mut delta)
                                .unwrap();
                            let (d_eg, i) = max_abs_diff(&eg, &want_eg);
                            let (d_delta, j) = max_abs_diff(&delta, &want_delta);
                            let what = format!(
                                "{skinning:?} {rotation:?} {node_translation:?} \
                                 {translation_frame:?} frame {t}"
                            );
                            assert!(d_eg < 2e-5, "{what}: M_eg differs by {d_eg} at {i}");
                            assert!(
                                d_delta < 2e-5,
                                "{what}: M_delta differs by {d_delta} at {j}"
                            );
                            worst = worst.max(d_eg).max(d_delta);
                        }
                        // A window of the wrong length is an error, not a panic.
                        assert!(m
                            .geometry_from_posed_into(c, &mut ws, &[&posed[0]], &mut eg, &mut delta)
                            .is_err());
                    }
                }
            }
        }
    }
    println!("largest difference posed-once vs direct: {worst:e}");
}
