//! One DeltaNet-sized plain network (5,550 nodes of a triangulated grid, 3-ring, 16 features,
//! 8 residual blocks, the dense block) evaluated one sample at a time: `cargo run --release -p
//! ddc-sagc --example single_frame -- [f32|bf16] [runs] [shuffled]` prints ms per sample.
//! `shuffled` numbers the grid's nodes in a random order (a template whose vertex order is not
//! local). `RAYON_NUM_THREADS` sets the threads; `NX`, `NY` the grid (a small one keeps the
//! weights in cache: the kernels' arithmetic alone) and `RINGS` the ring count R.

use std::time::Instant;

use ddc_sagc::mesh::grid_adjacency;
use ddc_sagc::{BlockWeights, DenseWeights, LayerWeights, PlainSagcn, Precision, SagcnWeights};

/// Uniform values in [-1, 1) from a 64-bit LCG.
fn values(n: usize, seed: &mut u64) -> Vec<f32> {
    (0..n)
        .map(|_| {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((*seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let precision = match args.next().as_deref() {
        Some("bf16") => Precision::Bf16,
        _ => Precision::F32,
    };
    let runs: usize = args.next().map_or(Ok(200), |a| a.parse())?;
    let shuffled = args.next().as_deref() == Some("shuffled");
    let dim = |k: &str, d: usize| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let (nx, ny) = (dim("NX", 75), dim("NY", 74));
    let mut adj = grid_adjacency(nx, ny);
    let n = adj.len();
    let mut seed = 7u64;
    if shuffled {
        // new id of old node i: a Fisher–Yates permutation.
        let mut perm: Vec<u32> = (0..n as u32).collect();
        for i in (1..n).rev() {
            let j = ((values(1, &mut seed)[0] + 1.0) * 0.5 * (i + 1) as f32) as usize;
            perm.swap(i, j.min(i));
        }
        let mut out = vec![Vec::new(); n];
        for (old, list) in adj.iter().enumerate() {
            let mut l: Vec<u32> = list.iter().map(|&u| perm[u as usize]).collect();
            l.sort_unstable();
            out[perm[old] as usize] = l;
        }
        adj = out;
    }
    let h = 16;
    let mut layer = |fin: usize, fout: usize| LayerWeights {
        fin,
        fout,
        kernels: values(n * fin * fout, &mut seed)
            .into_iter()
            .map(|v| v * 0.3)
            .collect(),
        bias: values(n * fout, &mut seed)
            .into_iter()
            .map(|v| v * 0.1)
            .collect(),
    };
    let mut block = || BlockWeights {
        bn1: None,
        conv1: layer(h, h),
        bn2: None,
        conv2: layer(h, h),
    };
    let before: Vec<_> = (0..4).map(|_| block()).collect();
    let after: Vec<_> = (0..4).map(|_| block()).collect();
    let mut dense = layer(h, h);
    dense
        .kernels
        .iter_mut()
        .for_each(|v| *v /= (n as f32).sqrt());
    let weights = SagcnWeights {
        nodes: n,
        rings: std::env::var("RINGS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(3),
        input: 9,
        hidden: h,
        output: 3,
        dense_skip: true,
        elu_alpha: 1.0,
        input_layer: layer(9, h),
        before,
        dense: Some(DenseWeights {
            bn: None,
            conv: dense,
        }),
        after,
        output_layer: layer(h, 3),
    };
    let mut net = PlainSagcn::from_adjacency(&weights, &adj, precision)?;
    let input = values(n * 9, &mut seed);
    for _ in 0..20 {
        net.run(&input)?;
    }
    for _ in 0..3 {
        let t = Instant::now();
        for _ in 0..runs {
            std::hint::black_box(net.run(&input)?);
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / runs as f64;
        println!(
            "{precision:?} {} ({}): {ms:.3} ms per sample, {:.1} MB of weights",
            if shuffled { "shuffled" } else { "grid order" },
            net.isa(),
            net.weight_bytes() as f64 / 1e6
        );
    }
    Ok(())
}
