//! Loss plots: one PNG per stage, every loss series as a polyline on a log-scale y axis with
//! decade grid lines and labels, drawn by hand into an `image` buffer (a plotting crate with
//! fonts would cost more build time than this file).

use super::error::{Result, TrainError};
use super::folder::RunDir;
use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};

const W: u32 = 720;
const H: u32 = 420;
const LEFT: u32 = 64;
const RIGHT: u32 = 170;
const TOP: u32 = 28;
const BOTTOM: u32 = 30;
/// Series colours: the first series (the total) black, then a ten-colour palette.
const PALETTE: [[u8; 3]; 8] = [
    [0, 0, 0],
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
];

/// Draws `series` (`(name, [(step, value)])`; non-positive and non-finite values are left
/// out, as a log axis cannot show them) with `title`, and writes the PNG atomically.
pub fn write_loss_plot(
    path: &Path,
    title: &str,
    series: &[(String, Vec<(u64, f64)>)],
) -> Result<()> {
    let err = |m: String| TrainError::Plot {
        path: path.to_path_buf(),
        message: m,
    };
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let pts = |s: &Vec<(u64, f64)>| {
        s.iter()
            .filter(|p| p.1.is_finite() && p.1 > 0.0)
            .copied()
            .collect::<Vec<_>>()
    };
    let clean: Vec<(String, Vec<(u64, f64)>)> =
        series.iter().map(|(n, s)| (n.clone(), pts(s))).collect();
    let all = clean.iter().flat_map(|s| s.1.iter());
    let (mut x0, mut x1, mut lo, mut hi) = (u64::MAX, 0u64, f64::INFINITY, 0f64);
    for &(x, y) in all {
        (x0, x1, lo, hi) = (x0.min(x), x1.max(x), lo.min(y), hi.max(y));
    }
    let (px0, px1, py0, py1) = (
        LEFT as f64,
        (W - RIGHT) as f64,
        TOP as f64,
        (H - BOTTOM) as f64,
    );
    text(&mut img, 8, 6, title, [0, 0, 0]);
    frame(&mut img, px0, px1, py0, py1);
    if x0 > x1 {
        text(
            &mut img,
            LEFT + 10,
            TOP + 10,
            "NO FINITE POSITIVE LOSSES",
            [120, 0, 0],
        );
        return save(path, &img).map_err(err);
    }
    let (d0, mut d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    if d1 <= d0 {
        d1 = d0 + 1;
    }
    let span = (x1 - x0).max(1) as f64;
    let fx = |x: u64| px0 + (x - x0) as f64 / span * (px1 - px0);
    let fy = |y: f64| py1 - (y.log10() - d0 as f64) / (d1 - d0) as f64 * (py1 - py0);
    for d in d0..=d1 {
        let y = fy(10f64.powi(d));
        line(&mut img, px0, y, px1, y, [225, 225, 225]);
        text(
            &mut img,
            4,
            (y as u32).saturating_sub(5),
            &format!("1E{d}"),
            [60, 60, 60],
        );
    }
    frame(&mut img, px0, px1, py0, py1);
    text(
        &mut img,
        LEFT,
        H - BOTTOM + 8,
        &x0.to_string(),
        [60, 60, 60],
    );
    let last = x1.to_string();
    text(
        &mut img,
        (W - RIGHT).saturating_sub(8 * last.len() as u32),
        H - BOTTOM + 8,
        &last,
        [60, 60, 60],
    );
    for (k, (name, s)) in clean.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        for p in bucket(s, (px1 - px0) as usize).windows(2) {
            line(&mut img, fx(p[0].0), fy(p[0].1), fx(p[1].0), fy(p[1].1), c);
        }
        let ly = TOP + 4 + 16 * k as u32;
        for dx in 0..14 {
            for dy in 0..3 {
                img.put_pixel(W - RIGHT + 10 + dx, ly + 4 + dy, Rgb(c));
            }
        }
        text(&mut img, W - RIGHT + 30, ly, name, c);
    }
    save(path, &img).map_err(err)
}

/// Plots `stage`'s records of `metrics.jsonl` (the total and every term) into
/// `<run>/plots/<stage>.png` and returns that path.
pub fn plot_stage(run: &RunDir, stage: &str) -> Result<PathBuf> {
    let recs = run.stage_metrics(stage)?;
    let mut series: Vec<(String, Vec<(u64, f64)>)> = vec![("total".into(), Vec::new())];
    for r in &recs {
        if let Some(l) = r.loss {
            series[0].1.push((r.step, l));
        }
        for (k, v) in &r.losses {
            let i = match series.iter().position(|s| &s.0 == k) {
                Some(i) => i,
                None => {
                    series.push((k.clone(), Vec::new()));
                    series.len() - 1
                }
            };
            if let Some(v) = v {
                series[i].1.push((r.step, *v));
            }
        }
    }
    let path = run.plot_path(stage);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
    }
    write_loss_plot(&path, stage, &series)?;
    Ok(path)
}

/// At most about `n` points: means of equal step ranges (a 360k-step curve has more points
/// than the plot has pixels).
fn bucket(s: &[(u64, f64)], n: usize) -> Vec<(u64, f64)> {
    if s.len() <= n.max(1) {
        return s.to_vec();
    }
    let per = s.len().div_ceil(n.max(1));
    s.chunks(per)
        .map(|c| {
            let x = c.iter().map(|p| p.0).sum::<u64>() / c.len() as u64;
            // Mean in log space: the axis is logarithmic.
            let y = (c.iter().map(|p| p.1.ln()).sum::<f64>() / c.len() as f64).exp();
            (x, y)
        })
        .collect()
}

fn save(path: &Path, img: &RgbImage) -> std::result::Result<(), String> {
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| e.to_string())?;
    ddc_core::atomic::write_atomic_bytes(path, &bytes).map_err(|e| e.to_string())
}

fn frame(img: &mut RgbImage, x0: f64, x1: f64, y0: f64, y1: f64) {
    let k = [0, 0, 0];
    line(img, x0, y0, x1, y0, k);
    line(img, x0, y1, x1, y1, k);
    line(img, x0, y0, x0, y1, k);
    line(img, x1, y0, x1, y1, k);
}

/// A one-pixel line (DDA), clipped to the image.
fn line(img: &mut RgbImage, x0: f64, y0: f64, x1: f64, y1: f64, c: [u8; 3]) {
    let n = (x1 - x0).abs().max((y1 - y0).abs()).ceil().max(1.0) as usize;
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }
}

/// A 3 × 5 bitmap glyph (rows top to bottom, 3 bits each, most significant = left); `None`
/// for characters without one (drawn as a gap).
fn glyph(ch: char) -> Option<u16> {
    // Each entry: the character, then its five rows as octal digits (e.g. 7 = `###`).
    const FONT: &str = "075557 126227 271747 371717 455711 574717 674757 771111 875757 975717 \
        A25755 B65656 C34443 D65556 E74647 F74644 G34553 H55755 I72227 J11152 K55655 L44447 \
        M57755 N65555 O25552 P65644 Q25563 R65655 S34216 T72222 U55557 V55552 W55775 X55255 \
        Y55222 Z71247 -00700 .00002 _00007";
    let up = ch.to_ascii_uppercase();
    let e = FONT.split_whitespace().find(|e| e.starts_with(up))?;
    e[1..]
        .chars()
        .try_fold(0u16, |a, d| d.to_digit(8).map(|v| (a << 3) | v as u16))
}

/// Draws `s` at `(x, y)`, glyphs scaled ×2 (6 × 10 pixels, 8 apart).
fn text(img: &mut RgbImage, x: u32, y: u32, s: &str, c: [u8; 3]) {
    for (i, ch) in s.chars().enumerate() {
        let Some(g) = glyph(ch) else { continue };
        for row in 0..5u32 {
            for col in 0..3u32 {
                if g >> (14 - (row * 3 + col)) & 1 == 1 {
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (px, py) = (x + 8 * i as u32 + 2 * col + dx, y + 2 * row + dy);
                        if px < img.width() && py < img.height() {
                            img.put_pixel(px, py, Rgb(c));
                        }
                    }
                }
            }
        }
    }
}
