//! PNG I/O with typed errors and atomic writes. (The rasterizer benchmark and its test moved to
//! `ddc bench raster`.)

use ddc_core::ErrorKind;
use ddc_render::io::{read_mask, read_rgb, write_gray_png, write_mask_png, write_rgb_png};
use ddc_render::{GrayImage, Mask, RgbImage};

#[test]
fn png_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let img = RgbImage::from_fn(7, 5, |x, y| [x as f32 / 6.0, y as f32 / 4.0, 0.5]);
    let p = dir.path().join("a.png");
    write_rgb_png(&p, &img).unwrap();
    let back = read_rgb(&p).unwrap();
    assert_eq!(back.size(), (7, 5));
    for (i, (a, b)) in img.data.iter().zip(&back.data).enumerate() {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 0.5 / 255.0 + 1e-6,
                "pixel {i} channel {c}: {} vs {}",
                a[c],
                b[c]
            );
        }
    }
    assert_eq!(RgbImage::from_rgb8(7, 5, &back.to_rgb8()).unwrap(), back);
    assert!(RgbImage::from_rgb8(2, 2, &[0; 11]).is_err());
    let m = Mask::from_fn(9, 4, |x, y| (x + y) % 3 == 0);
    let pm = dir.path().join("m.png");
    write_mask_png(&pm, &m).unwrap();
    assert_eq!(read_mask(&pm).unwrap(), m);
    // An RGB render read as a mask: any channel ≥ 128 is foreground.
    let rgb = RgbImage::from_vec(3, 1, vec![[0.0; 3], [0.0, 0.6, 0.0], [0.4, 0.4, 0.4]]).unwrap();
    write_rgb_png(&p, &rgb).unwrap();
    assert_eq!(read_mask(&p).unwrap().data, vec![false, true, false]);
    write_gray_png(
        &dir.path().join("g.png"),
        &GrayImage::from_vec(2, 1, vec![1.0, f32::INFINITY]).unwrap(),
        2.0,
    )
    .unwrap();
    // No temporary files remain.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
}

#[test]
fn bad_files_are_typed_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = read_rgb(&dir.path().join("nope.png")).unwrap_err();
    assert_eq!(missing.kind, ErrorKind::MissingFile);
    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
    let e = read_rgb(&junk).unwrap_err();
    assert!(
        matches!(e.kind, ErrorKind::BadHeader | ErrorKind::Unsupported),
        "{e}"
    );
    assert!(e.to_string().contains("junk.png"));
    let text = dir.path().join("t.png");
    std::fs::write(&text, b"hello").unwrap();
    assert!(read_mask(&text).is_err());
    // Writing into a missing folder fails cleanly; a buffer of the wrong length is refused.
    let img = RgbImage::new(2, 2, [0.0; 3]);
    assert!(write_rgb_png(&dir.path().join("no/such/dir/x.png"), &img).is_err());
    let bad = RgbImage {
        width: 3,
        height: 3,
        data: vec![[0.0; 3]; 4],
    };
    assert_eq!(
        write_rgb_png(&dir.path().join("x.png"), &bad)
            .unwrap_err()
            .kind,
        ErrorKind::CountMismatch
    );
    assert!(!dir.path().join("x.png").exists());
}

#[test]
fn compare_files_reads_and_reports() {
    let dir = tempfile::tempdir().unwrap();
    let a = RgbImage::from_fn(
        16,
        16,
        |x, _| if x < 8 { [0.5, 0.5, 0.5] } else { [0.0; 3] },
    );
    let (pa, pb, pm) = (
        dir.path().join("a.png"),
        dir.path().join("b.png"),
        dir.path().join("m.png"),
    );
    write_rgb_png(&pa, &a).unwrap();
    write_rgb_png(&pb, &a).unwrap();
    write_mask_png(&pm, &Mask::new(16, 16, true)).unwrap();
    let c = ddc_render::compare_files(&pa, &pb, Some(&pm)).unwrap();
    assert_eq!((c.iou, c.mse, c.ssim), (1.0, 0.0, 1.0));
    let missing = ddc_render::compare_files(&pa, &dir.path().join("x.png"), None).unwrap_err();
    assert!(
        matches!(missing, ddc_render::CompareError::Input(ref e) if e.kind == ErrorKind::MissingFile),
        "{missing}"
    );
    write_mask_png(&pm, &Mask::new(4, 4, true)).unwrap();
    let size = ddc_render::compare_files(&pa, &pb, Some(&pm)).unwrap_err();
    assert!(
        matches!(size, ddc_render::CompareError::Render(_)),
        "{size}"
    );
}
