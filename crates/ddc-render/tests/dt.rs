//! Distance transforms against brute force on random masks (exact squared distances).

use ddc_render::dt::{contour_distance, distance_to, distance_to_complement, squared_distance_to};
use ddc_render::Mask;
use ddc_testkit::TestRng;

fn brute_sq(mask: &Mask) -> Vec<f32> {
    let (w, h) = (mask.width as i64, mask.height as i64);
    let pts: Vec<(i64, i64)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| mask.data[(y * w + x) as usize])
        .collect();
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            pts.iter()
                .map(|&(px, py)| ((px - x).pow(2) + (py - y).pow(2)) as f32)
                .fold(f32::INFINITY, f32::min)
        })
        .collect()
}

#[test]
fn squared_edt_equals_brute_force_on_random_masks() {
    let mut rng = TestRng::new(777);
    for (k, &(w, h, density)) in [
        (1, 1, 0.5),
        (7, 1, 0.3),
        (1, 9, 0.3),
        (23, 17, 0.02),
        (40, 31, 0.1),
        (32, 32, 0.5),
        (50, 20, 0.9),
        (33, 29, 0.003),
    ]
    .iter()
    .enumerate()
    {
        let mask = Mask::from_fn(w, h, |_, _| rng.unit() < density);
        let got = squared_distance_to(&mask);
        let want = brute_sq(&mask);
        for (i, (&g, &b)) in got.data.iter().zip(&want).enumerate() {
            assert!(
                g == b,
                "mask {k} ({w}x{h}), pixel {i}: EDT {g}, brute force {b}"
            );
        }
    }
}

#[test]
fn edt_of_blobs_and_complement() {
    // Structured masks: a disc and a ring, where long runs stress the envelope.
    let disc = Mask::from_fn(45, 38, |x, y| {
        (x as f32 - 20.0).powi(2) + (y as f32 - 17.0).powi(2) < 120.0
    });
    for m in [disc.clone(), disc.complement(), disc.contour()] {
        let got = squared_distance_to(&m);
        let want = brute_sq(&m);
        for (i, (&g, &b)) in got.data.iter().zip(&want).enumerate() {
            assert!(g == b, "pixel {i}: EDT {g}, brute force {b}");
        }
    }
    let inside = distance_to_complement(&disc);
    let direct = distance_to(&disc.complement());
    assert_eq!(inside, direct);
    for (i, &m) in disc.data.iter().enumerate() {
        assert_eq!(inside.data[i] == 0.0, !m, "pixel {i}");
    }
}

#[test]
fn empty_mask_gives_infinity() {
    let empty = Mask::new(5, 4, false);
    assert!(squared_distance_to(&empty)
        .data
        .iter()
        .all(|v| v.is_infinite()));
    let full = Mask::new(5, 4, true);
    assert!(
        contour_distance(&full).data.iter().all(|v| v.is_infinite()),
        "a full frame has no contour"
    );
}

#[test]
fn contour_distance_is_zero_exactly_on_the_contour() {
    let m = Mask::from_fn(30, 20, |x, y| (5..20).contains(&x) && (3..15).contains(&y));
    let d = contour_distance(&m);
    let c = m.contour();
    for i in 0..d.data.len() {
        assert_eq!(d.data[i] == 0.0, c.data[i], "pixel {i}");
    }
    // Contour = the ring of border pixels of the rectangle.
    assert!(c.data[3 * 30 + 5] && c.data[14 * 30 + 19] && !c.data[4 * 30 + 6]);
    assert_eq!(c.count(), 2 * 15 + 2 * 12 - 4);
    // A pixel 3 right of the right column (x = 19) is 3 from the contour; the centre (12, 9)
    // is 7 from columns 5 and 19, 6 from row 3 and 5 from row 14.
    assert_eq!(d.data[9 * 30 + 22], 3.0);
    assert_eq!(d.data[9 * 30 + 12], 5.0);
    // The frame is not a contour: a mask touching the left border has no contour there.
    let edge = Mask::from_fn(10, 5, |x, _| x < 4);
    let ce = edge.contour();
    assert!(!ce.data[2 * 10] && ce.data[2 * 10 + 3]);
}
