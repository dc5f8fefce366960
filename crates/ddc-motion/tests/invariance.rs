//! The normalisations make the network inputs invariant to what the paper says they should
//! (Sec. 3.2), and not to more.

mod common;

use common::{character, character_on, rotated_y, skeleton_with, translated, walk};
use ddc_character::Character;
use ddc_motion::{
    FeatureConfig, MotionInputs, NormaliseConfig, RotationEncoding, TranslationFrame,
};
use ddc_testkit::max_abs_diff;
use glam::Vec3;

const T: usize = 4;

fn inputs(c: &Character, frame: TranslationFrame) -> MotionInputs {
    let norm = NormaliseConfig {
        translation_frame: frame,
        ..Default::default()
    };
    MotionInputs::new(c, 2, FeatureConfig::default(), norm).unwrap()
}

fn eg(c: &Character, m: &MotionInputs, frames: &[Vec<f32>]) -> Vec<f32> {
    m.geometry(c, frames, T).unwrap().0
}

fn texture(c: &Character, m: &MotionInputs, frames: &[Vec<f32>]) -> Vec<f32> {
    let mut ws = m.workspace(c);
    let mut out = vec![Vec3::ZERO; 3 * c.vertex_count()];
    m.texture_poses_into(c, frames, T, &mut ws, &mut out)
        .unwrap();
    out.iter().flat_map(|v| v.to_array()).collect()
}

#[test]
fn geometry_input_ignores_global_translation() {
    let c = character();
    let frames = walk(6, true);
    let moved = translated(&frames, Vec3::new(2.5, -0.3, -4.0));
    for frame in [TranslationFrame::World, TranslationFrame::Heading] {
        let m = inputs(&c, frame);
        let (a, b) = (
            m.geometry(&c, &frames, T).unwrap(),
            m.geometry(&c, &moved, T).unwrap(),
        );
        let (d_eg, i) = max_abs_diff(&a.0, &b.0);
        let (d_delta, j) = max_abs_diff(&a.1, &b.1);
        println!("{frame:?}: translation changes M_eg by {d_eg:e} (at {i}), M_delta by {d_delta:e} (at {j})");
        assert!(d_eg < 1e-5, "{frame:?}: M_eg differs by {d_eg} at {i}");
        assert!(
            d_delta < 1e-5,
            "{frame:?}: M_delta differs by {d_delta} at {j}"
        );
    }
}

#[test]
fn heading_frame_input_ignores_global_y_rotation() {
    // Heading weight 1 and 3 (Skeletool's `Root_ry 3`), both encodings.
    for w in [1.0, 3.0] {
        let c = character_on(skeleton_with(w, [Vec3::Y, Vec3::Z, Vec3::X]));
        let frames = walk(6, true);
        let turned = translated(&rotated_y(&frames, 1.3, 3, w), Vec3::new(0.4, 0.0, 1.0));
        for rotation in [RotationEncoding::AxisAngle, RotationEncoding::Euler] {
            let features = FeatureConfig {
                rotation,
                ..Default::default()
            };
            let norm = NormaliseConfig {
                translation_frame: TranslationFrame::Heading,
                ..Default::default()
            };
            let m = MotionInputs::new(&c, 2, features, norm).unwrap();
            let (d, i) = max_abs_diff(&eg(&c, &m, &frames), &eg(&c, &m, &turned));
            println!("heading frame, weight {w}, {rotation:?}: y rotation changes M_eg by {d:e} (at {i})");
            assert!(
                d < 1e-5,
                "weight {w}, {rotation:?}: M_eg differs by {d} at {i}"
            );
        }
    }
}

#[test]
fn paper_normalisation_and_y_rotation() {
    let c = character();
    let m = inputs(&c, TranslationFrame::World);
    // In place (root translation constant over the window): invariant, as the paper argues.
    let still = walk(6, false);
    let (d, i) = max_abs_diff(
        &eg(&c, &m, &still),
        &eg(&c, &m, &rotated_y(&still, 1.3, 3, 1.0)),
    );
    println!("world frame, in-place motion: y rotation changes M_eg by {d:e} (at {i})");
    assert!(d < 1e-5, "in-place M_eg differs by {d} at {i}");
    // Moving root: the relative translations rotate with the motion, so the paper's plain
    // subtraction is not y-rotation invariant (why TranslationFrame::Heading exists).
    let walkf = walk(6, true);
    let (d, i) = max_abs_diff(
        &eg(&c, &m, &walkf),
        &eg(&c, &m, &rotated_y(&walkf, 1.3, 3, 1.0)),
    );
    println!("world frame, moving motion: y rotation changes M_eg by {d:e} (at {i})");
    assert!(d > 1e-2, "expected a visible change, got {d}");
}

#[test]
fn geometry_input_sees_x_rotation() {
    let c = character();
    let frames = walk(6, true);
    // Tilt the whole motion about x through the root: the root x DOF (innermost, index 5).
    let tilted: Vec<Vec<f32>> = frames
        .iter()
        .map(|f| {
            let mut g = f.clone();
            g[5] += 0.4;
            g
        })
        .collect();
    for frame in [TranslationFrame::World, TranslationFrame::Heading] {
        let m = inputs(&c, frame);
        let (d, i) = max_abs_diff(&eg(&c, &m, &frames), &eg(&c, &m, &tilted));
        println!("{frame:?}: x rotation changes M_eg by {d:e} (at {i})");
        assert!(
            d > 1e-2,
            "{frame:?}: an x rotation must change M_eg, changed {d}"
        );
    }
}

#[test]
fn texture_input_ignores_translation_but_not_y_rotation() {
    let c = character();
    let m = inputs(&c, TranslationFrame::Heading);
    let frames = walk(6, true);
    let base = texture(&c, &m, &frames);
    let moved = texture(&c, &m, &translated(&frames, Vec3::new(-1.0, 0.5, 3.0)));
    let (d, i) = max_abs_diff(&base, &moved);
    println!("texture: translation changes the posed window by {d:e} (at {i})");
    assert!(d < 1e-5, "texture input differs by {d} at {i}");
    let still = walk(6, false);
    let (d, i) = max_abs_diff(
        &texture(&c, &m, &still),
        &texture(&c, &m, &rotated_y(&still, 1.3, 3, 1.0)),
    );
    println!("texture: y rotation changes the posed window by {d:e} (at {i})");
    assert!(
        d > 1e-2,
        "the texture input must keep the heading, changed {d}"
    );
}
