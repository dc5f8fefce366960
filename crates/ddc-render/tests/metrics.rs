//! IoU, AMVIoU, MSE and SSIM: hand cases and an independent direct SSIM.

use ddc_render::metrics::{amviou, iou, mse, ssim, ssim_plain};
use ddc_render::{compare, Mask, RenderError, RgbImage};
use ddc_testkit::TestRng;

#[test]
fn iou_hand_cases() {
    let a = Mask::from_vec(2, 2, vec![true, true, false, false]).unwrap();
    let b = Mask::from_vec(2, 2, vec![true, false, true, false]).unwrap();
    assert_eq!(iou(&a, &b).unwrap(), 1.0 / 3.0);
    assert_eq!(iou(&a, &a).unwrap(), 1.0);
    let e = Mask::new(2, 2, false);
    assert_eq!(iou(&e, &e).unwrap(), 1.0, "both empty");
    assert_eq!(iou(&a, &e).unwrap(), 0.0);
    assert!(matches!(
        iou(&a, &Mask::new(3, 2, false)),
        Err(RenderError::SizeMismatch { .. })
    ));
    // AMVIoU: plain mean over every (frame, view) pair.
    let v = amviou([(&a, &b), (&a, &a), (&a, &e), (&b, &b)]).unwrap();
    assert!((v - (1.0 / 3.0 + 1.0 + 0.0 + 1.0) / 4.0).abs() < 1e-12);
    assert!(amviou(std::iter::empty()).is_err());
}

#[test]
fn mse_hand_cases() {
    let a = RgbImage::from_vec(2, 1, vec![[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]).unwrap();
    let b = RgbImage::from_vec(2, 1, vec![[10.0 / 255.0, 0.0, 0.0], [1.0, 1.0, 0.0]]).unwrap();
    // (10² + 255²) / 6 on the 0–255 scale.
    let all = mse(&a, &b, None).unwrap();
    assert!((all - (100.0 + 65025.0) / 6.0).abs() < 1e-3, "{all}");
    let m = Mask::from_vec(2, 1, vec![true, false]).unwrap();
    let masked = mse(&a, &b, Some(&m)).unwrap();
    assert!((masked - 100.0 / 3.0).abs() < 1e-3, "{masked}");
    assert_eq!(mse(&a, &b, Some(&Mask::new(2, 1, false))).unwrap(), 0.0);
    assert!(mse(&a, &b, Some(&Mask::new(1, 1, true))).is_err());
}

/// Direct SSIM: for every valid window position, weighted moments with the 2D Gaussian
/// window built here from its definition (no separability, no shared code).
fn naive_ssim(a: &[f64], b: &[f64], w: usize, h: usize, l: f64) -> f64 {
    let mut g = [[0.0f64; 11]; 11];
    let mut s = 0.0;
    for (i, row) in g.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let (di, dj) = (i as f64 - 5.0, j as f64 - 5.0);
            *v = (-(di * di + dj * dj) / (2.0 * 1.5 * 1.5)).exp();
            s += *v;
        }
    }
    let (c1, c2) = ((0.01 * l).powi(2), (0.03 * l).powi(2));
    let mut total = 0.0;
    let mut count = 0;
    for y in 0..=h - 11 {
        for x in 0..=w - 11 {
            let (mut ma, mut mb) = (0.0, 0.0);
            for i in 0..11 {
                for j in 0..11 {
                    let k = g[i][j] / s;
                    ma += k * a[(y + i) * w + x + j];
                    mb += k * b[(y + i) * w + x + j];
                }
            }
            let (mut va, mut vb, mut cab) = (0.0, 0.0, 0.0);
            for i in 0..11 {
                for j in 0..11 {
                    let k = g[i][j] / s;
                    let (da, db) = (a[(y + i) * w + x + j] - ma, b[(y + i) * w + x + j] - mb);
                    va += k * da * da;
                    vb += k * db * db;
                    cab += k * da * db;
                }
            }
            total += ((2.0 * ma * mb + c1) * (2.0 * cab + c2))
                / ((ma * ma + mb * mb + c1) * (va + vb + c2));
            count += 1;
        }
    }
    total / count as f64
}

fn random_pair(w: u32, h: u32, seed: u64) -> (RgbImage, RgbImage) {
    let mut rng = TestRng::new(seed);
    let a = RgbImage::from_fn(w, h, |x, y| {
        let base = ((x as f64 * 0.3).sin() * 0.3 + (y as f64 * 0.2).cos() * 0.2 + 0.5) as f32;
        [
            base,
            (base * 0.5 + rng.unit() as f32 * 0.2),
            rng.unit() as f32,
        ]
    });
    let b = a.map(|p| p.map(|v| (v + (rng.unit() as f32 - 0.5) * 0.2).clamp(0.0, 1.0)));
    (a, b)
}

#[test]
fn ssim_of_identical_images_is_one() {
    let (a, _) = random_pair(40, 30, 5);
    assert_eq!(ssim(&a, &a).unwrap(), 1.0);
}

#[test]
fn ssim_matches_direct_implementation() {
    let (a, b) = random_pair(29, 23, 99);
    let got = ssim(&a, &b).unwrap();
    let mut want = 0.0;
    for c in 0..3 {
        let ca: Vec<f64> = a.data.iter().map(|p| p[c] as f64 * 255.0).collect();
        let cb: Vec<f64> = b.data.iter().map(|p| p[c] as f64 * 255.0).collect();
        want += naive_ssim(&ca, &cb, 29, 23, 255.0) / 3.0;
    }
    assert!(
        (got - want).abs() < 1e-9,
        "ssim {got} vs direct {want}, diff {}",
        (got - want).abs()
    );
    assert!(got < 0.95 && got > 0.1, "a noisy pair: {got}");
    // The plain-slice form on 0–255 data with range 255 gives the same number.
    let fa: Vec<f32> = a.data.iter().flat_map(|p| p.map(|v| v * 255.0)).collect();
    let fb: Vec<f32> = b.data.iter().flat_map(|p| p.map(|v| v * 255.0)).collect();
    let plain = ssim_plain(&fa, &fb, 29, 23, 3, 255.0).unwrap();
    assert!((plain - got).abs() < 1e-6, "{plain} vs {got}");
}

#[test]
fn ssim_rejects_small_or_mismatched_images() {
    let small = RgbImage::new(10, 40, [0.0; 3]);
    assert!(matches!(
        ssim(&small, &small),
        Err(RenderError::TooSmall { .. })
    ));
    assert!(ssim(
        &RgbImage::new(20, 20, [0.0; 3]),
        &RgbImage::new(21, 20, [0.0; 3])
    )
    .is_err());
}

#[test]
fn compare_uses_non_black_foreground_and_the_mask() {
    let a = RgbImage::from_fn(
        20,
        20,
        |x, _| if x < 10 { [0.5, 0.2, 0.1] } else { [0.0; 3] },
    );
    let b = RgbImage::from_fn(
        20,
        20,
        |x, _| if x < 15 { [0.5, 0.2, 0.1] } else { [0.0; 3] },
    );
    let c = compare(&a, &b, None).unwrap();
    assert!((c.iou - 10.0 / 15.0).abs() < 1e-12);
    // 5 columns differ by (0.5, 0.2, 0.1)·255 in 100 of 400 pixels.
    let per = (127.5f64.powi(2) + 51.0f64.powi(2) + 25.5f64.powi(2)) / 3.0;
    assert!((c.mse - per * 100.0 / 400.0).abs() < 1e-2, "{}", c.mse);
    let m = Mask::from_fn(20, 20, |x, _| x < 10);
    let cm = compare(&a, &b, Some(&m)).unwrap();
    assert_eq!(cm.mse, 0.0);
    assert_eq!(
        cm.ssim, 1.0,
        "identical inside the mask, blacked out outside"
    );
    assert_eq!(cm.iou, c.iou, "IoU ignores the mask");
}
