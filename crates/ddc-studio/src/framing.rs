//! Framing the actor: a dome that sees the whole performance, the actor at least
//! [`MIN_HEIGHT_FRACTION`] of the image height in every view at every frame.
//!
//! The studio's fixed dome ([`crate::cameras::dome`]: radius ≈ 4.2 m around (0, 0.9, 0),
//! 40° field of view) is kept when it already frames the performance, and always for the
//! studio's own captures (`FilmOptions::fit_dome` off), whose dome is pinned like the rest of
//! the studio so that every figure measured on them stays comparable (it frames their actor at
//! a smaller fraction in a few views: [`framing_of`] reports how much). Otherwise the dome is
//! refitted: the same rings, azimuths and seeded jitter, centred on the performance (the
//! centre of the bounding box of the actor over all filmed frames), with the smallest radius
//! and, for it, the widest field of view at which the actor stays inside every image (with a
//! margin of [`MARGIN`] of the image) and at least [`MIN_HEIGHT_FRACTION`] of its height. When
//! no dome of this shape does both (a wide performance of a small actor seen from the high
//! rings), the nearest dome that keeps the actor inside every image at nearly the largest
//! smallest height is used and [`Framing::min_height_fraction`] says how tall the actor is; a performance no
//! dome keeps inside every image is an error that says how close the best one came, never a
//! capture filmed blind.

use crate::cameras::dome_at;
use crate::error::{Result, StudioError};
use ddc_core::{Aabb, Camera};
use glam::Vec3;

/// Least height of the actor in every view at every frame, as a fraction of the image height.
pub const MIN_HEIGHT_FRACTION: f32 = 0.4;
/// Margin kept between the actor and the image border, as a fraction of the image side.
pub const MARGIN: f32 = 0.02;

/// How a dome frames a performance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Framing {
    /// The point the cameras look at, metres.
    pub centre: Vec3,
    /// Mean camera distance from it, metres.
    pub radius: f32,
    /// Vertical field of view, radians.
    pub fov: f32,
    /// Whether the studio's fixed dome had to be refitted.
    pub refitted: bool,
    /// The smallest height of the actor over views and frames, as a fraction of the image.
    pub min_height_fraction: f32,
    /// (view, frame) pairs in which part of the actor falls outside the image (less the margin).
    pub outside: usize,
}

/// The worst framing of `cams` over `frames` (each `[N]` world positions; every `stride`-th
/// vertex is projected): the smallest projected height fraction and the number of (view,
/// frame) pairs with a point outside the image less the margin, or behind the camera.
pub fn framing_of(cams: &[Camera], frames: &[&[Vec3]], stride: usize) -> (f32, usize) {
    let mut min_h = f32::INFINITY;
    let mut outside = 0usize;
    for cam in cams {
        let (w, h) = (cam.width as f32, cam.height as f32);
        let (mx, my) = (MARGIN * w, MARGIN * h);
        for frame in frames {
            let (mut lo, mut hi, mut out) = (f32::INFINITY, f32::NEG_INFINITY, false);
            for p in frame.iter().step_by(stride.max(1)) {
                let q = cam.project(*p);
                if q.z <= 0.0 {
                    out = true;
                    continue;
                }
                out |= q.x < mx || q.x > w - mx || q.y < my || q.y > h - my;
                lo = lo.min(q.y);
                hi = hi.max(q.y);
            }
            outside += usize::from(out);
            if hi >= lo {
                min_h = min_h.min((hi - lo) / h);
            }
        }
    }
    (if min_h.is_finite() { min_h } else { 0.0 }, outside)
}

impl Framing {
    /// How `cams`, aimed at `centre` with the field of view `fov`, frame the actor: smallest
    /// height `h`, `outside` views × frames cut; the radius is the cameras' mean distance.
    fn of(cams: &[Camera], centre: Vec3, fov: f32, refitted: bool, h: f32, outside: usize) -> Self {
        Framing {
            centre,
            radius: mean_distance(cams, centre),
            fov,
            refitted,
            min_height_fraction: h,
            outside,
        }
    }
}

/// The bounding box of the actor over all `frames`.
fn bounds(frames: &[&[Vec3]]) -> Option<Aabb> {
    frames
        .iter()
        .filter_map(|f| Aabb::of_points(f))
        .reduce(|a, b| Aabb {
            min: a.min.min(b.min),
            max: a.max.max(b.max),
        })
}

/// The centre of the actor's bounding box over all `frames`.
pub fn performance_centre(frames: &[&[Vec3]]) -> Vec3 {
    bounds(frames).map_or(Vec3::ZERO, |b| 0.5 * (b.min + b.max))
}

/// The dome for `frames` (module docs): the cameras, the held-out indices and how they frame
/// the performance. `count`, `test`, `size`, `seed` as for [`crate::cameras::dome`]. Without
/// `fit`, the studio's fixed dome as it is, with how it frames the performance (an error only
/// when the actor is outside every view at some frame).
pub fn framed_dome(
    count: usize,
    test: usize,
    size: u32,
    seed: u64,
    frames: &[&[Vec3]],
    fit: bool,
) -> Result<(Vec<Camera>, Vec<usize>, Framing)> {
    if frames.is_empty() || frames.iter().all(|f| f.is_empty()) {
        return Err(StudioError::Invalid("no frames to frame".into()));
    }
    let n = frames.iter().map(|f| f.len()).max().unwrap_or(1);
    let stride = (n / 400).max(1);
    let fixed = crate::cameras::TARGET;
    let (cams, held) = dome_at(count, test, size, seed, fixed, 1.0, 40f32.to_radians());
    let (h, out) = framing_of(&cams, frames, stride);
    if !fit {
        if let Some(f) = unseen_frame(&cams, frames, stride) {
            return Err(StudioError::Invalid(format!(
                "at filmed frame {f} the actor is outside every camera's view"
            )));
        }
    }
    if (h >= MIN_HEIGHT_FRACTION && out == 0) || !fit {
        let framing = Framing::of(&cams, fixed, 40f32.to_radians(), false, h, out);
        return Ok((cams, held, framing));
    }
    let centre = performance_centre(frames);
    // The search looks at up to 200 frames and 200 points a frame; a dome it finds is then
    // checked on every frame.
    let every = frames.len().div_ceil(200).max(1);
    let sample: Vec<&[Vec3]> = frames.iter().step_by(every).copied().collect();
    let coarse = (n / 200).max(1);
    // The smallest scale of the dome at which some field of view works; for each scale, the
    // widest field of view that keeps the actor tall enough (height falls as the view widens,
    // so the first that is tall enough, from narrow to wide, is bisected).
    let mut best: Option<(f32, usize, f32, f32)> = None; // (height, outside, scale, fov)
    let scales = (0..48).map(|i| 0.35 * 1.08f32.powi(i));
    for scale in scales {
        let (mut lo, mut hi) = (2f32.to_radians(), 90f32.to_radians());
        let eval = |fov: f32| {
            let (c, _) = dome_at(count, test, size, seed, centre, scale, fov);
            framing_of(&c, &sample, coarse)
        };
        // Widest field of view at which the actor is still tall enough.
        if eval(lo).0 < MIN_HEIGHT_FRACTION {
            continue;
        }
        for _ in 0..24 {
            let mid = 0.5 * (lo + hi);
            if eval(mid).0 >= MIN_HEIGHT_FRACTION {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        if eval(lo).1 > 0 {
            let (h, out) = eval(lo);
            if best.is_none_or(|b| (out, -h) < (b.1, -b.0)) {
                best = Some((h, out, scale, lo));
            }
            continue;
        }
        let (cams, held) = dome_at(count, test, size, seed, centre, scale, lo);
        let (h, out) = framing_of(&cams, frames, stride);
        if best.is_none_or(|b| (out, -h) < (b.1, -b.0)) {
            best = Some((h, out, scale, lo));
        }
        if out == 0 && h >= MIN_HEIGHT_FRACTION {
            let framing = Framing::of(&cams, centre, lo, true, h, 0);
            return Ok((cams, held, framing));
        }
    }
    // No dome keeps the actor both inside every image and tall enough: for each scale the
    // narrowest field of view at which nothing is cut, and of those the nearest dome whose
    // smallest height is within [`FALLBACK_HEIGHT_SHARE`] of the largest, reported as such.
    // (The smallest height only creeps up with distance, toward the orthographic limit: the
    // largest alone chose the farthest dome tried, 55 m away at a field of view of 3°.)
    let mut fits: Vec<(f32, f32, f32)> = Vec::new(); // (height, scale, fov)
    for scale in (0..48).map(|i| 0.35 * 1.08f32.powi(i)) {
        let eval = |fov: f32| {
            let (c, _) = dome_at(count, test, size, seed, centre, scale, fov);
            framing_of(&c, &sample, coarse)
        };
        let (mut lo, mut hi) = (2f32.to_radians(), 120f32.to_radians());
        if eval(hi).1 > 0 {
            continue;
        }
        for _ in 0..24 {
            let mid = 0.5 * (lo + hi);
            if eval(mid).1 == 0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        fits.push((eval(hi).0, scale, hi));
    }
    let tallest = fits.iter().map(|f| f.0).fold(0f32, f32::max);
    let fallback = fits
        .iter()
        .find(|f| f.0 >= FALLBACK_HEIGHT_SHARE * tallest)
        .copied();
    if let Some((_, scale, fov)) = fallback {
        // A little wider than the bisection's edge, checked on every frame.
        for widen in [1.0f32, 1.02, 1.05, 1.1, 1.2] {
            let (cams, held) = dome_at(count, test, size, seed, centre, scale, fov * widen);
            let (h, out) = framing_of(&cams, frames, stride);
            if out == 0 {
                let framing = Framing::of(&cams, centre, fov * widen, true, h, 0);
                return Ok((cams, held, framing));
            }
        }
    }
    let detail = match best {
        Some((h, out, scale, fov)) => format!(
            "the best dome ({:.1} m, {:.1}°) leaves part of the actor outside {out} views × frames at {:.0} % height",
            4.2 * scale,
            fov.to_degrees(),
            100.0 * h
        ),
        None => "no dome keeps the actor inside every image".into(),
    };
    Err(StudioError::Invalid(format!(
        "the performance cannot be framed (the actor inside every view at every frame): {detail}; the performance spans {:?} m",
        extent(frames)
    )))
}

/// The fallback dome is the nearest whose actor is at least this share of the tallest
/// fallback's height.
const FALLBACK_HEIGHT_SHARE: f32 = 0.95;

/// The first frame at which no point of the actor projects inside any camera's image.
fn unseen_frame(cams: &[Camera], frames: &[&[Vec3]], stride: usize) -> Option<usize> {
    frames.iter().position(|frame| {
        !cams.iter().any(|cam| {
            let (w, h) = (cam.width as f32, cam.height as f32);
            frame.iter().step_by(stride.max(1)).any(|p| {
                let q = cam.project(*p);
                q.z > 0.0 && (0.0..w).contains(&q.x) && (0.0..h).contains(&q.y)
            })
        })
    })
}

fn mean_distance(cams: &[Camera], centre: Vec3) -> f32 {
    cams.iter()
        .map(|c| (c.center() - centre).length())
        .sum::<f32>()
        / cams.len().max(1) as f32
}

fn extent(frames: &[&[Vec3]]) -> [f32; 3] {
    let size = bounds(frames).map_or(Vec3::ZERO, |b| b.size());
    size.to_array().map(|v| (v * 100.0).round() / 100.0)
}
