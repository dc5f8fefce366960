//! Measures candidate TexNet architectures: multiply-adds per forward, one burn `flex`
//! training step's forward + backward (autodiff device, an L1 loss, dropout on) for batches 1
//! and 2 with ddc-texnet's convolutions (the default, `ConvImpl::Auto`) and for batch 2 with
//! burn's own (`ConvImpl::Burn`), and the plain forward (`ddc_texnet::PlainTexNet`, on a
//! 2-thread rayon pool). Times are medians (and minima) of `REPS` runs after a warm-up.
//!
//! `cargo run --release -p ddc-learn --example texnet_measure [size [base max depth]...]`
//! (default: 256² and a list of candidates). `REPS` sets the timed repetitions (default 3);
//! `SKIP_BURN_CONVS` leaves out the run with burn's convolutions.

use std::time::Instant;

use burn::tensor::{Device, Distribution, Tensor};
use ddc_learn::nets::texnet::{ConvImpl, TexNet, TexNetArch};
use ddc_texnet::{PlainTexNet, TexNetWeights};

/// Median and minimum of `reps` timed runs of `f` after one warm-up, milliseconds.
fn time(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    f();
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0])
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let reps = std::env::var("REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let size = args.first().copied().unwrap_or(256);
    let candidates: Vec<(usize, usize, usize)> = if args.len() >= 4 {
        args[1..]
            .chunks_exact(3)
            .map(|c| (c[0], c[1], c[2]))
            .collect()
    } else {
        vec![
            (8, 32, 8),
            (8, 64, 8),
            (16, 32, 8),
            (16, 64, 6),
            (16, 64, 8),
            (16, 128, 8),
            (32, 64, 8),
        ]
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    println!("| base | max | depth | MMAC / forward | params | step B=1 (ms) | step B=2 (ms) | step B=2, burn convs (ms) | plain forward (ms) |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for (base, max, depth) in candidates {
        let arch = TexNetArch {
            size,
            base_width: base,
            max_width: max,
            depth,
            up_dropout_blocks: 2.min(depth - 1),
            ..TexNetArch::demo()
        };
        if arch.validate().is_err() {
            eprintln!("skipping {base}/{max}/{depth} at {size}²: invalid");
            continue;
        }
        let device = Device::flex().autodiff();
        let net = TexNet::new(&arch, &device).expect("net");
        let mut burn = Vec::new();
        let mut runs = vec![
            (1, ConvImpl::Auto),
            (2, ConvImpl::Auto),
            (2, ConvImpl::Burn),
        ];
        if std::env::var("SKIP_BURN_CONVS").is_ok() {
            runs.pop();
        }
        for (batch, conv) in runs {
            let net = net.clone().with_conv_impl(conv);
            let (c, s) = (arch.in_channels, arch.size);
            let x =
                Tensor::<4>::random([batch, c, s, s], Distribution::Uniform(-1.0, 1.0), &device);
            let logit = Tensor::<4>::zeros([1, 3, s, s], &device);
            let target =
                Tensor::<4>::random([batch, 3, s, s], Distribution::Uniform(0.0, 1.0), &device);
            burn.push(time(reps, || {
                let y = net
                    .forward(x.clone(), logit.clone(), true)
                    .expect("forward");
                let loss = (y - target.clone()).abs().mean();
                let _ = loss.backward();
            }));
        }
        let weights = TexNetWeights::random(&arch, 1).expect("weights");
        let mut plain = PlainTexNet::new(weights).expect("plain");
        let input = vec![0.3; arch.input_len()];
        let tex = vec![0.5; arch.texture_len()];
        let mut out = vec![0.0; arch.texture_len()];
        let p = pool.install(|| {
            time(5 * reps, || {
                plain.forward(&input, &tex, &mut out).expect("plain")
            })
        });
        println!(
            "| {base} | {max} | {depth} | {:.0} | {:.2} M | {:.0} (min {:.0}) | {:.0} (min {:.0}) | {:.0} (min {:.0}) | {:.1} (min {:.1}, {}) |",
            arch.multiply_adds() as f64 / 1e6,
            arch.parameters() as f64 / 1e6,
            burn[0].0, burn[0].1, burn[1].0, burn[1].1, burn.get(2).map_or(f64::NAN, |b| b.0), burn.get(2).map_or(f64::NAN, |b| b.1), p.0, p.1, plain.isa()
        );
    }
}
