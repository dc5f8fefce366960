//! Downsampling to the training resolution by exact area averaging (box filter with
//! fractional pixel overlaps), so a mask's coverage and an image's mean colour are preserved
//! at any ratio, e.g. 1285 × 940 → 512 × 375.

use ddc_render::{Image, Mask, RgbImage};

/// Training size for a `width × height` image whose longer side becomes `long_side`
/// (`None`, or a value not below the longer side: the native size; images are never
/// upsampled). The shorter side is rounded to the nearest pixel, at least 1.
pub fn training_size(width: u32, height: u32, long_side: Option<u32>) -> (u32, u32) {
    let long = width.max(height);
    match long_side {
        Some(l) if l > 0 && l < long => {
            let s = l as f64 / long as f64;
            let r = |v: u32| ((v as f64 * s).round() as u32).max(1);
            if width >= height {
                (l, r(height))
            } else {
                (r(width), l)
            }
        }
        _ => (width, height),
    }
}

/// Per output index, the `(input index, weight)` overlaps of its footprint; weights sum to 1.
fn taps(src: u32, dst: u32) -> Vec<Vec<(usize, f32)>> {
    let scale = src as f64 / dst as f64;
    (0..dst)
        .map(|o| {
            let (a, b) = (o as f64 * scale, (o + 1) as f64 * scale);
            let mut v = Vec::new();
            let mut i = a.floor() as usize;
            while (i as f64) < b && i < src as usize {
                let w = (b.min(i as f64 + 1.0) - a.max(i as f64)) / scale;
                if w > 0.0 {
                    v.push((i, w as f32));
                }
                i += 1;
            }
            v
        })
        .collect()
}

/// Area-averages `img: [H·W]` of `C` channels to `w × h` (the same image when the size
/// already matches).
fn resample<const C: usize>(img: &Image<[f32; C]>, w: u32, h: u32) -> Image<[f32; C]> {
    if (img.width, img.height) == (w, h) {
        return img.clone();
    }
    let (tx, ty) = (taps(img.width, w), taps(img.height, h));
    let sw = img.width as usize;
    // Rows first (H_src × w), then columns.
    let mut rows = vec![[0f32; C]; img.height as usize * w as usize];
    for y in 0..img.height as usize {
        for (x, t) in tx.iter().enumerate() {
            let mut acc = [0f32; C];
            for &(i, wt) in t {
                let p = img.data[y * sw + i];
                for c in 0..C {
                    acc[c] += wt * p[c];
                }
            }
            rows[y * w as usize + x] = acc;
        }
    }
    Image::from_fn(w, h, |x, y| {
        let mut acc = [0f32; C];
        for &(j, wt) in &ty[y as usize] {
            let p = rows[j * w as usize + x as usize];
            for c in 0..C {
                acc[c] += wt * p[c];
            }
        }
        acc
    })
}

/// An RGB image at `w × h` by area averaging.
pub fn resample_rgb(img: &RgbImage, w: u32, h: u32) -> RgbImage {
    resample(img, w, h)
}

/// A mask at `w × h`: a pixel is foreground when at least half of its footprint is.
pub fn resample_mask(mask: &Mask, w: u32, h: u32) -> Mask {
    if (mask.width, mask.height) == (w, h) {
        return mask.clone();
    }
    let cover = mask.map(|&m| [if m { 1.0f32 } else { 0.0 }]);
    resample(&cover, w, h).map(|c| c[0] >= 0.5)
}
