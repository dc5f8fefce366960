//! Image metrics: IoU and AMVIoU of masks, masked MSE and SSIM of colour images.
//!
//! Colour images are [`RgbImage`]s in `[0, 1]`; MSE and SSIM are reported on the 0–255 scale
//! (values × 255) so they compare with the numbers of common tools. The plain-slice
//! functions ([`mse_plain`], [`ssim_plain`]) take any interleaved f32 data and its range.

use crate::error::RenderError;
use crate::image::{Mask, RgbImage};

/// IoU `|A ∩ B| / |A ∪ B|` of two masks of equal size; 1 when both are empty.
pub fn iou(a: &Mask, b: &Mask) -> Result<f64, RenderError> {
    a.check_same_size(b, "second mask")?;
    let (mut inter, mut union) = (0usize, 0usize);
    for (&x, &y) in a.data.iter().zip(&b.data) {
        inter += (x && y) as usize;
        union += (x || y) as usize;
    }
    Ok(if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    })
}

/// AMVIoU: the mean of [`iou`] over every (frame, view) pair given, i.e. the mean over views
/// and frames of the per-view IoU. Errors on an empty list or any size mismatch.
pub fn amviou<'a>(
    pairs: impl IntoIterator<Item = (&'a Mask, &'a Mask)>,
) -> Result<f64, RenderError> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (a, b) in pairs {
        sum += iou(a, b)?;
        n += 1;
    }
    if n == 0 {
        return Err(RenderError::InvalidArgument {
            name: "pairs",
            message: "no masks to average".into(),
        });
    }
    Ok(sum / n as f64)
}

/// Mean squared error on the 0–255 scale over the pixels of `mask` (all pixels when `None`)
/// and the three channels: `mean((255·a − 255·b)²)`. 0 when the mask is empty.
pub fn mse(a: &RgbImage, b: &RgbImage, mask: Option<&Mask>) -> Result<f64, RenderError> {
    a.check_same_size(b, "second image")?;
    if let Some(m) = mask {
        a.check_same_size(m, "mask")?;
    }
    let m = mask.map(|m| m.data.as_slice());
    Ok(mse_plain(flat(a), flat(b), 3, m, 255.0))
}

/// MSE of interleaved data `a, b: [P * channels]` scaled by `scale` (255 for `[0, 1]` data),
/// over the pixels with `mask[p]` (`[P]`, all when `None`). Lengths must agree (the shorter
/// is used otherwise); 0 when no pixel is selected.
pub fn mse_plain(a: &[f32], b: &[f32], channels: usize, mask: Option<&[bool]>, scale: f64) -> f64 {
    let c = channels.max(1);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (p, (pa, pb)) in a.chunks_exact(c).zip(b.chunks_exact(c)).enumerate() {
        if mask.is_some_and(|m| !m.get(p).copied().unwrap_or(false)) {
            continue;
        }
        for (&x, &y) in pa.iter().zip(pb) {
            let d = (x as f64 - y as f64) * scale;
            sum += d * d;
        }
        n += c;
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// SSIM window size (11×11) and Gaussian σ (1.5).
pub const SSIM_WINDOW: usize = 11;
/// Gaussian σ of the SSIM window.
pub const SSIM_SIGMA: f64 = 1.5;

/// SSIM of two colour images in `[0, 1]` with data range 255 on the 0–255 scale (the same
/// as data range 1 on `[0, 1]`): see [`ssim_plain`].
pub fn ssim(a: &RgbImage, b: &RgbImage) -> Result<f64, RenderError> {
    a.check_same_size(b, "second image")?;
    ssim_plain(
        flat(a),
        flat(b),
        a.width as usize,
        a.height as usize,
        3,
        1.0,
    )
}

/// SSIM (Wang et al. 2004) of interleaved images `a, b: [H * W * channels]`:
/// an 11×11 Gaussian window with σ = 1.5 (normalised to sum 1), weighted population
/// (co)variances (no Bessel correction), `C1 = (0.01·L)²`, `C2 = (0.03·L)²` with
/// `L = data_range`, evaluated only at positions where the window fits wholly inside the
/// image (no padding), averaged over those positions and then over channels. This equals
/// MATLAB's `ssim_index` and scikit-image's `structural_similarity(gaussian_weights=True,
/// sigma=1.5, use_sample_covariance=False)`.
pub fn ssim_plain(
    a: &[f32],
    b: &[f32],
    width: usize,
    height: usize,
    channels: usize,
    data_range: f64,
) -> Result<f64, RenderError> {
    let n = width * height * channels;
    if a.len() != n || b.len() != n || channels == 0 {
        return Err(RenderError::InvalidArgument {
            name: "a, b",
            message: format!(
                "need {width}x{height}x{channels} = {n} values, got {} and {}",
                a.len(),
                b.len()
            ),
        });
    }
    if width < SSIM_WINDOW || height < SSIM_WINDOW {
        return Err(RenderError::TooSmall {
            width: width as u32,
            height: height as u32,
            reason: format!("SSIM needs at least {SSIM_WINDOW}x{SSIM_WINDOW}"),
        });
    }
    let g = gaussian_window();
    let c1 = (0.01 * data_range).powi(2);
    let c2 = (0.03 * data_range).powi(2);
    let (ow, oh) = (width - SSIM_WINDOW + 1, height - SSIM_WINDOW + 1);
    let mut total = 0.0;
    for c in 0..channels {
        let x: Vec<f64> = (0..width * height)
            .map(|i| a[i * channels + c] as f64)
            .collect();
        let y: Vec<f64> = (0..width * height)
            .map(|i| b[i * channels + c] as f64)
            .collect();
        let xx: Vec<f64> = x.iter().map(|v| v * v).collect();
        let yy: Vec<f64> = y.iter().map(|v| v * v).collect();
        let xy: Vec<f64> = x.iter().zip(&y).map(|(p, q)| p * q).collect();
        let [mx, my, sxx, syy, sxy] =
            [&x, &y, &xx, &yy, &xy].map(|m| filter_valid(m, width, height, &g));
        let mut sum = 0.0;
        for i in 0..ow * oh {
            let (ux, uy) = (mx[i], my[i]);
            let vx = sxx[i] - ux * ux;
            let vy = syy[i] - uy * uy;
            let cxy = sxy[i] - ux * uy;
            sum += ((2.0 * ux * uy + c1) * (2.0 * cxy + c2))
                / ((ux * ux + uy * uy + c1) * (vx + vy + c2));
        }
        total += sum / (ow * oh) as f64;
    }
    Ok(total / channels as f64)
}

/// The normalised 1D Gaussian taps (the 2D window is their outer product).
pub fn gaussian_window() -> [f64; SSIM_WINDOW] {
    let r = (SSIM_WINDOW / 2) as f64;
    let mut g: [f64; SSIM_WINDOW] = std::array::from_fn(|i| {
        (-((i as f64 - r).powi(2)) / (2.0 * SSIM_SIGMA * SSIM_SIGMA)).exp()
    });
    let s: f64 = g.iter().sum();
    g.iter_mut().for_each(|v| *v /= s);
    g
}

/// Separable "valid" correlation with `g` (output `(W−10) × (H−10)`).
fn filter_valid(m: &[f64], w: usize, h: usize, g: &[f64; SSIM_WINDOW]) -> Vec<f64> {
    let ow = w - SSIM_WINDOW + 1;
    let oh = h - SSIM_WINDOW + 1;
    let mut tmp = vec![0.0; ow * h];
    for y in 0..h {
        let row = &m[y * w..(y + 1) * w];
        for x in 0..ow {
            tmp[y * ow + x] = row[x..x + SSIM_WINDOW]
                .iter()
                .zip(g)
                .map(|(v, k)| v * k)
                .sum();
        }
    }
    let mut out = vec![0.0; ow * oh];
    for y in 0..oh {
        for x in 0..ow {
            out[y * ow + x] = (0..SSIM_WINDOW).map(|k| tmp[(y + k) * ow + x] * g[k]).sum();
        }
    }
    out
}

fn flat(img: &RgbImage) -> &[f32] {
    img.data.as_flattened()
}

/// The numbers of `ddc compare`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// IoU of the two images' foregrounds (non-black pixels).
    pub iou: f64,
    /// MSE on the 0–255 scale (inside the mask when one is given).
    pub mse: f64,
    /// SSIM (data range 255; with a mask, of the images blacked out outside it).
    pub ssim: f64,
}

/// Compares two renders/photos of equal size.
/// - `iou`: foreground = pixels that are not pure black (any channel > 0) in each image;
///   this is how `ddc` renders and masked photos mark background. The mask does not enter.
/// - `mse`: [`mse`] over the pixels of `mask` (all pixels without one).
/// - `ssim`: [`ssim`] of the two images after setting the pixels outside `mask` to black in
///   both (unchanged without one), so the background contributes identical values.
pub fn compare(a: &RgbImage, b: &RgbImage, mask: Option<&Mask>) -> Result<Comparison, RenderError> {
    a.check_same_size(b, "second image")?;
    let iou = iou(&a.non_black(), &b.non_black())?;
    let mse = mse(a, b, mask)?;
    let ssim = match mask {
        Some(m) => ssim(&a.masked(m)?, &b.masked(m)?)?,
        None => ssim(a, b)?,
    };
    Ok(Comparison { iou, mse, ssim })
}

/// Why [`compare_files`] failed: a file could not be read, or the images do not fit.
#[derive(Debug, Clone, thiserror::Error)]
pub enum CompareError {
    /// Reading an image or the mask failed.
    #[error(transparent)]
    Input(#[from] ddc_core::InputError),
    /// The images (or the mask) disagree in size, or are too small for SSIM.
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// `ddc compare A.png B.png [--mask M.png]`: reads the images with [`crate::io::read_rgb`]
/// and the mask with [`crate::io::read_mask`], then runs [`compare`].
pub fn compare_files(
    a: &std::path::Path,
    b: &std::path::Path,
    mask: Option<&std::path::Path>,
) -> Result<Comparison, CompareError> {
    let ia = crate::io::read_rgb(a)?;
    let ib = crate::io::read_rgb(b)?;
    let m = mask.map(crate::io::read_mask).transpose()?;
    Ok(compare(&ia, &ib, m.as_ref())?)
}
