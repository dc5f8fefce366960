//! The tile kernels against naive sums over the same bf16 operands.

use super::kernels::{mix, product, NextTiles};
use super::*;
use crate::mesh::{grid_adjacency, ring_graph};
use crate::plain::simd::PreAct;
use crate::{Isa, IsaLevel};

/// The AMX level, or `None` (printed as skipped) where the machine lacks it.
fn amx(test: &str) -> Option<Isa> {
    let isa = Isa::new(IsaLevel::Amx);
    if isa.is_none() {
        eprintln!("{test}: sagc isa avx512+amx: skipped (CPU or OS lacks it)");
    }
    isa
}

fn f(bits: u16) -> f64 {
    f32::from_bits((bits as u32) << 16) as f64
}

/// Pseudo-random bf16 values in [-1, 1).
fn values(len: usize, seed: u64) -> Vec<u16> {
    let mut x = seed;
    (0..len)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            bf16_bits(((x >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0)
        })
        .collect()
}

/// The tile neighbour sum and the fused product against a naive f64 sum over the same
/// bf16 operands (so only f32 accumulation differs), on a graph with an odd node count,
/// a partial last block and a batch across two 16-sample passes.
#[test]
fn tile_kernels_equal_a_naive_sum_over_the_bf16_operands() {
    let Some(isa) = amx("tile_kernels_equal_a_naive_sum") else {
        return;
    };
    let g = ring_graph(&grid_adjacency(9, 5), 2).expect("graph");
    let (n, batch) = (g.num_nodes(), 19);
    assert!(n % 2 == 1 && n % BLOCK != 0);
    let tiles = TileGraph::new(&g);
    // Source products in pair layout, and the same values node-major.
    let mut hv = vec![0u16; pair_buffer_len(tiles.pairs(), batch)];
    let h = values(n * batch * 16, 1);
    for l in 0..n {
        for b in 0..batch {
            for c in 0..16 {
                hv[pair_at(tiles.pairs(), l / 2, b) + c * 2 + l % 2] = h[(l * batch + b) * 16 + c];
            }
        }
    }
    let bias: Vec<f32> = (0..n * 16).map(|i| (i % 7) as f32 * 0.1 - 0.3).collect();
    let old: Vec<f32> = (0..n * batch * 16).map(|i| (i % 5) as f32 * 0.2).collect();
    let w = values(n * 256, 2);
    let kernels = pack_kernels(&w);
    let mut y = old.clone();
    let mut out = vec![0u16; pair_buffer_len(tiles.pairs(), batch)];
    let next = NextTiles {
        kernels: &kernels,
        pre: None,
        hv: &mut out,
    };
    mix(
        isa,
        &tiles,
        batch,
        &bias,
        &hv,
        &mut y,
        true,
        true,
        Some(next),
    );
    let mut worst = (0f64, 0usize);
    for k in 0..n {
        let (nb, a) = g.row(k);
        let s = a.iter().fold(0f32, |m, v| m.max(v.abs()));
        for b in 0..batch {
            let mut row = [0f64; 16];
            for c in 0..16 {
                let sum: f64 = nb
                    .iter()
                    .zip(a)
                    .map(|(&l, &v)| f(bf16_bits(v / s)) * f(h[(l as usize * batch + b) * 16 + c]))
                    .sum();
                let at = (k * batch + b) * 16 + c;
                row[c] = sum * s as f64 + bias[k * 16 + c] as f64 + old[at] as f64;
                let d = (y[at] as f64 - row[c]).abs();
                assert!(
                    d < 1e-5 * (1.0 + row[c].abs()),
                    "sum at node {k} sample {b} feature {c}: {} vs {}, difference {d}",
                    y[at],
                    row[c]
                );
                if d > worst.0 {
                    worst = (d, at);
                }
            }
            // The product of the stored row (rounded to bf16, no pre-activation).
            for o in 0..16 {
                let want: f64 = (0..16)
                    .map(|i| f(bf16_bits(y[(k * batch + b) * 16 + i])) * f(w[k * 256 + i * 16 + o]))
                    .sum();
                let got = f(out[pair_at(tiles.pairs(), k / 2, b) + o * 2 + k % 2]);
                let d = (got - want).abs();
                // One bf16 rounding of the f32 product.
                assert!(
                    d <= 2f64.powi(-8) * want.abs() + 1e-6,
                    "product at node {k} sample {b} output {o}: {got} vs {want}, difference {d}"
                );
            }
        }
    }
    // The odd node's partner slot stays zero.
    for b in 0..batch {
        for c in 0..16 {
            assert_eq!(
                out[pair_at(tiles.pairs(), (n - 1) / 2, b) + c * 2 + 1],
                0,
                "pad slot {b} {c}"
            );
        }
    }
    eprintln!("sagc isa avx512+amx: tested");
    println!("largest difference {:.2e} at {}", worst.0, worst.1);
}

/// The standalone product equals the fused one on the same rows.
#[test]
fn tile_product_equals_the_fused_product() {
    let Some(isa) = amx("tile_product_equals_the_fused_product") else {
        return;
    };
    let g = ring_graph(&grid_adjacency(6, 6), 1).expect("graph");
    let (n, batch) = (g.num_nodes(), 5);
    let tiles = TileGraph::new(&g);
    let hv: Vec<u16> = values(pair_buffer_len(tiles.pairs(), batch), 3);
    let bias = vec![0.05f32; n * 16];
    let kernels = pack_kernels(&values(n * 256, 4));
    let pre = PreAct {
        norm: None,
        alpha: 1.0,
    };
    let mut y = vec![0f32; n * batch * 16];
    let mut fused = vec![0u16; pair_buffer_len(tiles.pairs(), batch)];
    let mut alone = fused.clone();
    {
        let next = NextTiles {
            kernels: &kernels,
            pre: Some(&pre),
            hv: &mut fused,
        };
        mix(
            isa,
            &tiles,
            batch,
            &bias,
            &hv,
            &mut y,
            false,
            true,
            Some(next),
        );
        product(isa, &tiles, batch, &y, &kernels, Some(&pre), &mut alone);
    }
    assert_eq!(fused, alone);
}
