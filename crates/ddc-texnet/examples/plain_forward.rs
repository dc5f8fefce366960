//! Times `PlainTexNet::forward` for a few architectures at 256² (and the presets) on a rayon
//! pool of `THREADS` threads (default 2), on the best instruction set (every one with
//! `ALL_ISAS` set).
//!
//! `cargo run --release -p ddc-texnet --example plain_forward [base max depth size]...`

use std::time::Instant;

use ddc_texnet::{Isa, PlainTexNet, TexNetArch, TexNetWeights};

fn main() {
    let threads: usize = std::env::var("THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let archs: Vec<TexNetArch> = if args.len() >= 4 {
        args.chunks_exact(4)
            .map(|c| TexNetArch {
                base_width: c[0],
                max_width: c[1],
                depth: c[2],
                size: c[3],
                up_dropout_blocks: 0,
                ..TexNetArch::demo()
            })
            .collect()
    } else {
        vec![TexNetArch::tiny(), TexNetArch::demo()]
    };
    for arch in archs {
        let isas = if std::env::var("ALL_ISAS").is_ok() {
            Isa::available()
        } else {
            vec![Isa::detect()]
        };
        for isa in isas {
            let w = TexNetWeights::random(&arch, 1).expect("weights");
            let mut net = PlainTexNet::with_isa(w, isa).expect("net");
            let input = vec![0.3; arch.input_len()];
            let tex = vec![0.5; arch.texture_len()];
            let mut out = vec![0.0; arch.texture_len()];
            let times = pool.install(|| {
                net.forward(&input, &tex, &mut out).expect("forward");
                let mut times: Vec<f64> = (0..15)
                    .map(|_| {
                        let t = Instant::now();
                        net.forward(&input, &tex, &mut out).expect("forward");
                        t.elapsed().as_secs_f64() * 1e3
                    })
                    .collect();
                times.sort_by(f64::total_cmp);
                times
            });
            let mac = net.multiply_adds() as f64;
            println!(
                "{}² base {} max {} depth {}: {:.0} MMAC, {isa}, {threads} threads: median {:.1} ms, min {:.1} ms ({:.1} GMAC/s)",
                arch.size, arch.base_width, arch.max_width, arch.depth,
                mac / 1e6, times[times.len() / 2], times[0], mac / times[0] / 1e6
            );
        }
    }
}
