//! The stages' check that a checkpoint's shipped weights (standardisation folded in) on raw
//! inputs compute what the trained network computes on standardised inputs.

use ddc_learn::nets::Sagcn;
use ddc_sagc::{InputStandardisation, PlainSagcn, Precision, SagcnWeights};
use std::path::Path;

/// Asserts it for every `raw[f]: [N·H]`, the shipped weights read from `file`.
#[track_caller]
pub fn assert_shipped_weights_fold(
    file: &Path,
    net: &Sagcn,
    standard: &InputStandardisation,
    raw: &[Vec<f32>],
) {
    let shipped = SagcnWeights::load(file).unwrap();
    let topology = net.input.topology().clone();
    let mut shipped = PlainSagcn::new(&shipped, topology.clone(), Precision::F32).unwrap();
    let trained = net.plain_weights().unwrap();
    let mut trained = PlainSagcn::new(&trained, topology, Precision::F32).unwrap();
    for (f, x) in raw.iter().enumerate() {
        let mut standardised = x.clone();
        standard.apply(&mut standardised);
        let want = trained.run(&standardised).unwrap().to_vec();
        let got = shipped.run(x).unwrap();
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                (g - w).abs() <= 1e-4 * w.abs().max(1e-2),
                "frame {f}, output {i}: shipped {g}, trained {w} (difference {})",
                g - w
            );
        }
    }
}
