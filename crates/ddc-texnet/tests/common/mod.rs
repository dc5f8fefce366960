//! Naive references of TexNet's kernels (f64, straight from the definitions) shared by the
//! tests.
#![allow(dead_code)]

use ddc_texnet::kernels::Act;
use ddc_texnet::{TexNetWeights, LEAKY_SLOPE, NORM_EPSILON, STATIC_EPSILON};

/// 4×4 stride-2 pad-1 convolution: `x: [ci, h, h]`, `w: [co, ci, 4, 4]` → `[co, h/2, h/2]`.
pub fn conv_down(x: &[f32], ci: usize, h: usize, w: &[f32], b: &[f32], co: usize) -> Vec<f32> {
    let ho = h / 2;
    let mut out = vec![0.0f32; co * ho * ho];
    for o in 0..co {
        for y in 0..ho {
            for xo in 0..ho {
                let mut s = f64::from(b[o]);
                for c in 0..ci {
                    for ky in 0..4 {
                        for kx in 0..4 {
                            let iy = (2 * y + ky) as isize - 1;
                            let ix = (2 * xo + kx) as isize - 1;
                            if iy < 0 || ix < 0 || iy >= h as isize || ix >= h as isize {
                                continue;
                            }
                            let v = x[(c * h + iy as usize) * h + ix as usize];
                            s += f64::from(w[((o * ci + c) * 4 + ky) * 4 + kx]) * f64::from(v);
                        }
                    }
                }
                out[(o * ho + y) * ho + xo] = s as f32;
            }
        }
    }
    out
}

/// 4×4 stride-2 pad-1 transposed convolution by its definition (every input texel scattered
/// through every tap): `x: [ci, h, h]`, `w: [ci, co, 4, 4]` → `[co, 2h, 2h]`.
pub fn conv_up(x: &[f32], ci: usize, h: usize, w: &[f32], b: &[f32], co: usize) -> Vec<f32> {
    let ho = 2 * h;
    let mut acc = vec![0.0f64; co * ho * ho];
    for (o, plane) in acc.chunks_mut(ho * ho).enumerate() {
        plane.iter_mut().for_each(|v| *v = f64::from(b[o]));
    }
    for c in 0..ci {
        for iy in 0..h {
            for ix in 0..h {
                let v = f64::from(x[(c * h + iy) * h + ix]);
                for o in 0..co {
                    for ky in 0..4 {
                        for kx in 0..4 {
                            let oy = (2 * iy + ky) as isize - 1;
                            let ox = (2 * ix + kx) as isize - 1;
                            if oy < 0 || ox < 0 || oy >= ho as isize || ox >= ho as isize {
                                continue;
                            }
                            let wv = f64::from(w[((c * co + o) * 4 + ky) * 4 + kx]);
                            acc[(o * ho + oy as usize) * ho + ox as usize] += wv * v;
                        }
                    }
                }
            }
        }
    }
    acc.into_iter().map(|v| v as f32).collect()
}

/// Instance norm of `x: [C, n]` (biased variance), in f64.
pub fn instance_norm(x: &[f32], gamma: &[f32], beta: &[f32]) -> Vec<f32> {
    let c = gamma.len();
    let n = x.len() / c;
    let mut out = Vec::with_capacity(x.len());
    for (ch, (g, b)) in x.chunks(n).zip(gamma.iter().zip(beta)) {
        let mean = ch.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
        let var = ch
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n as f64;
        let sd = (var + f64::from(NORM_EPSILON)).sqrt();
        out.extend(
            ch.iter()
                .map(|&v| ((f64::from(v) - mean) / sd * f64::from(*g) + f64::from(*b)) as f32),
        );
    }
    out
}

/// `act` element-wise, by its definition.
pub fn act(x: &[f32], a: Act) -> Vec<f32> {
    x.iter()
        .map(|&v| match a {
            Act::Identity => v,
            Act::Relu => {
                if v > 0.0 {
                    v
                } else {
                    0.0
                }
            }
            Act::LeakyRelu(s) => {
                if v > 0.0 {
                    v
                } else {
                    s * v
                }
            }
        })
        .collect()
}

/// sigmoid(logit(clamp(t)) + h), in f64.
pub fn head(t: &[f32], h: &[f32]) -> Vec<f32> {
    let e = f64::from(STATIC_EPSILON);
    t.iter()
        .zip(h)
        .map(|(&t, &h)| {
            let p = f64::from(t).clamp(e, 1.0 - e);
            let z = (p / (1.0 - p)).ln() + f64::from(h);
            (1.0 / (1.0 + (-z).exp())) as f32
        })
        .collect()
}

/// The whole TexNet from the naive kernels: `input: [C_in, S, S]`, `texture: [3, S, S]`.
pub fn texnet(w: &TexNetWeights, input: &[f32], texture: &[f32]) -> Vec<f32> {
    let a = &w.arch;
    let mut d: Vec<Vec<f32>> = Vec::new();
    for i in 0..a.depth {
        let s = a.down(i);
        let x = if i == 0 {
            input.to_vec()
        } else {
            act(&d[i - 1], Act::LeakyRelu(LEAKY_SLOPE))
        };
        let b = &w.down[i];
        let mut y = conv_down(&x, s.c_in, s.side_in, &b.conv.weight, &b.conv.bias, s.c_out);
        if let Some(n) = &b.norm {
            y = instance_norm(&y, &n.gamma, &n.beta);
        }
        d.push(y);
    }
    let mut u = d[a.depth - 1].clone();
    for i in (0..a.depth).rev() {
        let s = a.up(i);
        let x = if i + 1 == a.depth {
            u.clone()
        } else {
            let mut cat = d[i].clone();
            cat.extend_from_slice(&u);
            cat
        };
        let b = &w.up[i];
        let x = act(&x, Act::Relu);
        u = conv_up(&x, s.c_in, s.side_in, &b.conv.weight, &b.conv.bias, s.c_out);
        if let Some(n) = &b.norm {
            u = instance_norm(&u, &n.gamma, &n.beta);
        }
    }
    head(texture, &u)
}
