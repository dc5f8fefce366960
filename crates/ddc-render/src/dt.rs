//! Exact Euclidean distance transforms (Felzenszwalb & Huttenlocher 2012): the lower
//! envelope of parabolas in 1D, applied to columns and then rows.
//!
//! Distances are between pixel centres, in pixels. Squared distances are exact integers
//! (computed in f64, stored in f32, exact up to 2²⁴ i.e. images up to ~2900 pixels across).

use crate::image::{GrayImage, Image, Mask};
use rayon::prelude::*;

/// Squared distance from every pixel to the nearest `true` pixel of `mask` (0 on `true`
/// pixels, `+inf` everywhere when the mask has no `true` pixel).
pub fn squared_distance_to(mask: &Mask) -> GrayImage {
    let (w, h) = (mask.width as usize, mask.height as usize);
    if mask.data.len() != w * h || w == 0 || h == 0 {
        return Image {
            width: mask.width,
            height: mask.height,
            data: vec![f32::INFINITY; mask.data.len()],
        };
    }
    // Columns: the 1D transform of 0 / +inf along y.
    let cols: Vec<Vec<f64>> = (0..w)
        .into_par_iter()
        .map_init(Scratch::default, |s, x| {
            let f: Vec<f64> = (0..h)
                .map(|y| {
                    if mask.data[y * w + x] {
                        0.0
                    } else {
                        f64::INFINITY
                    }
                })
                .collect();
            let mut d = vec![0.0; h];
            s.run(&f, &mut d);
            d
        })
        .collect();
    // Rows: the 1D transform of the column results along x.
    let mut data = vec![0.0f32; w * h];
    data.par_chunks_mut(w)
        .enumerate()
        .for_each_init(Scratch::default, |s, (y, row)| {
            let f: Vec<f64> = (0..w).map(|x| cols[x][y]).collect();
            let mut d = vec![0.0; w];
            s.run(&f, &mut d);
            for (o, v) in row.iter_mut().zip(d) {
                *o = v as f32;
            }
        });
    Image {
        width: mask.width,
        height: mask.height,
        data,
    }
}

/// Distance (pixels) from every pixel to the nearest `true` pixel of `mask`.
pub fn distance_to(mask: &Mask) -> GrayImage {
    let mut d = squared_distance_to(mask);
    for v in &mut d.data {
        *v = v.sqrt();
    }
    d
}

/// Distance (pixels) from every pixel to the nearest `false` pixel: 0 outside the mask, the
/// depth into the silhouette inside.
pub fn distance_to_complement(mask: &Mask) -> GrayImage {
    distance_to(&mask.complement())
}

/// The image `D_c` the silhouette loss samples: the unsigned distance (pixels, between pixel
/// centres) from every pixel to the nearest **contour pixel** of `mask`, where a contour
/// pixel is a foreground pixel with a 4-neighbour background pixel inside the image
/// ([`Mask::contour`]). `D = 0` exactly on the contour pixels (the set the data-to-model
/// term iterates over); `+inf` everywhere when the mask has no contour (empty or full).
pub fn contour_distance(mask: &Mask) -> GrayImage {
    distance_to(&mask.contour())
}

/// Reusable buffers of the 1D transform.
#[derive(Default)]
struct Scratch {
    v: Vec<usize>,
    z: Vec<f64>,
}

impl Scratch {
    /// `d[q] = min_p (q − p)² + f[p]` over the finite `f[p]`; all `+inf` if none is finite.
    /// Every quantity is an integer or a ratio of small integers, so f64 comparisons are
    /// exact and the result equals brute force.
    fn run(&mut self, f: &[f64], d: &mut [f64]) {
        let (v, z) = (&mut self.v, &mut self.z);
        v.clear();
        z.clear();
        for q in 0..f.len() {
            if !f[q].is_finite() {
                continue;
            }
            let fq = f[q] + (q * q) as f64;
            loop {
                let Some(&p) = v.last() else {
                    v.push(q);
                    z.push(f64::NEG_INFINITY);
                    break;
                };
                let s = (fq - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
                if s <= *z.last().unwrap_or(&f64::NEG_INFINITY) {
                    v.pop();
                    z.pop();
                } else {
                    v.push(q);
                    z.push(s);
                    break;
                }
            }
        }
        if v.is_empty() {
            d.fill(f64::INFINITY);
            return;
        }
        let mut k = 0;
        for (q, out) in d.iter_mut().enumerate() {
            while k + 1 < v.len() && z[k + 1] < q as f64 {
                k += 1;
            }
            let dq = q as f64 - v[k] as f64;
            *out = dq * dq + f[v[k]];
        }
    }
}
