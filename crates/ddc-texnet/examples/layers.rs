//! Times every convolution of an architecture on its own (2 threads):
//! `cargo run --release -p ddc-texnet --example layers [base max depth size]`.

use std::time::Instant;

use ddc_texnet::kernels::{Act, ConvKind, ConvLayer};
use ddc_texnet::{Isa, TexNetArch};

fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let mut arch = TexNetArch::demo();
    if a.len() >= 4 {
        (arch.base_width, arch.max_width, arch.depth, arch.size) = (a[0], a[1], a[2], a[3]);
        arch.up_dropout_blocks = 0;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let isa = Isa::detect();
    let mut total = 0.0;
    for (kind, i) in (0..arch.depth)
        .map(|i| (ConvKind::Down, i))
        .chain((0..arch.depth).rev().map(|i| (ConvKind::Up, i)))
    {
        let s = if kind == ConvKind::Down {
            arch.down(i)
        } else {
            arch.up(i)
        };
        let w = vec![0.01; s.weight_len()];
        let mut layer = ConvLayer::new(kind, s, &w, &vec![0.0; s.c_out]).expect("layer");
        let x = vec![0.5; s.input_len()];
        let mut out = vec![0.0; s.output_len()];
        let best = pool.install(|| {
            (0..20)
                .map(|_| {
                    let t = Instant::now();
                    layer.run(isa, &[&x], Act::Relu, &mut out).expect("run");
                    t.elapsed().as_secs_f64() * 1e3
                })
                .fold(f64::INFINITY, f64::min)
        });
        total += best;
        let mac = s.multiply_adds() as f64;
        println!(
            "{kind:?} {i}: {}→{} {}²→{}²: {:.1} MMAC {best:.2} ms {:.1} GMAC/s",
            s.c_in,
            s.c_out,
            s.side_in,
            s.side_out,
            mac / 1e6,
            mac / best / 1e6
        );
    }
    println!("total {total:.1} ms ({isa})");
}
