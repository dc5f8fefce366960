//! The instance norm and the output head: element-wise passes over memory, parallel over
//! channels (norm) or chunks (head), portable loops (the compiler vectorises them).

use rayon::prelude::*;

use crate::{check_len, clamp_static, TexNetError};

/// In place over `x: [C, H·W]` (C = `gamma.len()`): per channel c,
/// `x ← γ_c (x − μ_c) / √(σ²_c + ε) + β_c` with μ_c, σ²_c the mean and (biased) variance over
/// the channel's texels, accumulated in f64 (two passes).
pub fn instance_norm(
    x: &mut [f32],
    gamma: &[f32],
    beta: &[f32],
    epsilon: f32,
) -> Result<(), TexNetError> {
    let c = gamma.len();
    check_len("instance norm β", beta.len(), c)?;
    let texels = x.len() / c.max(1);
    if c == 0 || texels == 0 || texels * c != x.len() {
        return Err(TexNetError::Input {
            what: "instance norm input (whole channels, one γ each)",
            expected: c * texels.max(1),
            got: x.len(),
        });
    }
    x.par_chunks_mut(texels)
        .zip(gamma.par_iter().zip(beta))
        .for_each(|(ch, (&g, &b))| {
            let n = ch.len() as f64;
            let mean = ch.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
            let var = ch
                .iter()
                .map(|&v| (f64::from(v) - mean).powi(2))
                .sum::<f64>()
                / n;
            let scale = f64::from(g) / (var + f64::from(epsilon)).sqrt();
            let (scale, shift) = (scale as f32, (f64::from(b) - mean * scale) as f32);
            ch.iter_mut().for_each(|v| *v = *v * scale + shift);
        });
    Ok(())
}

/// Texels per parallel chunk of the head.
const HEAD_CHUNK: usize = 4096;

/// The output head, element-wise: `out = sigmoid(logit(p) + h)` with `p = clamp(T_st, ε,
/// 1 − ε)`, computed as `p / (p + (1 − p)·e^(−h))` (one exponential, no logarithm). In (0, 1)
/// (and exactly 0 or 1 only where |h| overflows f32's exponential). `static_texture`, `h` and
/// `out` have equal lengths (`[3, S, S]`).
pub fn head(static_texture: &[f32], h: &[f32], out: &mut [f32]) -> Result<(), TexNetError> {
    check_len("head h", h.len(), static_texture.len())?;
    check_len("head output", out.len(), static_texture.len())?;
    out.par_chunks_mut(HEAD_CHUNK)
        .zip(
            static_texture
                .par_chunks(HEAD_CHUNK)
                .zip(h.par_chunks(HEAD_CHUNK)),
        )
        .for_each(|(o, (t, h))| {
            for ((o, &t), &h) in o.iter_mut().zip(t).zip(h) {
                let p = clamp_static(t);
                *o = p / (p + (1.0 - p) * (-h).exp());
            }
        });
    Ok(())
}
