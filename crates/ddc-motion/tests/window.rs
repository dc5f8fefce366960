//! Motion windows: first-frame padding, sequence start and end, streaming, bad input.

mod common;

use common::{walk, D};
use ddc_motion::{window_frame_indices, MotionError, Window};

#[test]
fn first_frames_are_padded_with_frame_zero() {
    let frames = walk(6, true);
    for (t, want) in [(0, [0, 0, 0]), (1, [0, 0, 1]), (2, [0, 1, 2])] {
        let w = Window::from_frames(&frames, t, 2, D).unwrap();
        let got: Vec<usize> = window_frame_indices(t, 2).collect();
        assert_eq!(got, want, "frame indices of t = {t}");
        for (f, (row, &src)) in w.frames().zip(&want).enumerate() {
            assert_eq!(
                row,
                &frames[src][..],
                "t = {t}, row {f} should be frame {src}"
            );
        }
        assert_eq!(w.current(), &frames[t][..], "t = {t}: current row");
    }
}

#[test]
fn window_at_sequence_end_and_past_it() {
    let frames = walk(6, true);
    let w = Window::from_frames(&frames, 5, 2, D).unwrap();
    for (f, src) in [3, 4, 5].into_iter().enumerate() {
        assert_eq!(
            w.frame(f).unwrap(),
            &frames[src][..],
            "row {f} should be frame {src}"
        );
    }
    assert!(w.frame(3).is_none(), "a window of F = 2 has 3 rows");
    let err = Window::from_frames(&frames, 6, 2, D).unwrap_err();
    assert!(
        matches!(
            err,
            MotionError::IndexOutOfRange {
                index: 6,
                bound: 6,
                ..
            }
        ),
        "{err}"
    );
    let err = Window::from_frames(&[], 0, 2, D).unwrap_err();
    assert!(matches!(err, MotionError::IndexOutOfRange { .. }), "{err}");
}

#[test]
fn other_window_lengths() {
    let frames = walk(6, true);
    let w0 = Window::from_frames(&frames, 4, 0, D).unwrap();
    assert_eq!(w0.frame_count(), 1);
    assert_eq!(w0.values(), &frames[4][..]);
    let w4 = Window::from_frames(&frames, 2, 4, D).unwrap();
    let rows: Vec<&[f32]> = w4.frames().collect();
    for (f, src) in [0, 0, 0, 1, 2].into_iter().enumerate() {
        assert_eq!(rows[f], &frames[src][..], "F = 4, t = 2, row {f}");
    }
}

#[test]
fn streaming_push_equals_offline_fill() {
    let frames = walk(7, true);
    let mut stream = Window::new(2, D);
    for (t, f) in frames.iter().enumerate() {
        stream.push(f).unwrap();
        let offline = Window::from_frames(&frames, t, 2, D).unwrap();
        assert_eq!(stream.values(), offline.values(), "t = {t}");
    }
    stream.reset();
    stream.push(&frames[3]).unwrap();
    let padded = Window::from_frames(&frames[3..], 0, 2, D).unwrap();
    assert_eq!(
        stream.values(),
        padded.values(),
        "push after reset pads again"
    );
}

#[test]
fn short_dof_vectors_are_zero_padded_and_bad_ones_rejected() {
    let frames = vec![vec![1.0, 2.0]];
    let w = Window::from_frames(&frames, 0, 1, 4).unwrap();
    assert_eq!(w.values(), &[1.0, 2.0, 0.0, 0.0, 1.0, 2.0, 0.0, 0.0]);
    let err = Window::from_frames(&[vec![0.0; 5]], 0, 1, 4).unwrap_err();
    assert!(
        matches!(
            err,
            MotionError::Length {
                expected: 4,
                got: 5,
                ..
            }
        ),
        "{err}"
    );
    let err = Window::from_frames(&[vec![0.0, f32::NAN]], 0, 1, 4).unwrap_err();
    assert!(matches!(err, MotionError::Invalid { .. }), "{err}");
    let mut w = Window::new(1, 4);
    assert!(w.set_frame(2, &[0.0]).is_err(), "row 2 of a 2-row window");
    assert!(w.copy_from(&Window::new(2, 4)).is_err(), "different F");
}
