//! Helpers shared by the ddc-sagc tests: test networks (values and comparisons are
//! ddc-testkit's).

#![allow(dead_code)]

use ddc_sagc::{BatchNormWeights, BlockWeights, DenseWeights, LayerWeights, SagcnWeights};
use ddc_testkit::signed_values;

/// The shape of a test network.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    pub nodes: usize,
    pub rings: u32,
    pub input: usize,
    pub hidden: usize,
    pub output: usize,
    pub before: usize,
    pub after: usize,
    pub dense: bool,
    pub batch_norm: bool,
}

/// Weights of `shape` with values of the size trained networks have (kernels ~ ±0.3, biases
/// ~ ±0.1, batch norm with γ ∈ [0.5, 1.5], running variance ∈ [0.5, 1.5]).
pub fn weights(shape: Shape, seed: u64) -> SagcnWeights {
    let mut seed = seed * 1000;
    let mut next = |n: usize, scale: f32, offset: f32| {
        seed += 1;
        signed_values(n, seed)
            .into_iter()
            .map(|v| v * scale + offset)
            .collect::<Vec<f32>>()
    };
    let n = shape.nodes;
    let mut layer = |fin: usize, fout: usize| LayerWeights {
        fin,
        fout,
        kernels: next(n * fin * fout, 0.3, 0.0),
        bias: next(n * fout, 0.1, 0.0),
    };
    let h = shape.hidden;
    let input_layer = layer(shape.input, h);
    let mut convs: Vec<LayerWeights> = (0..2 * (shape.before + shape.after) + 1)
        .map(|_| layer(h, h))
        .collect();
    let output_layer = layer(h, shape.output);
    let mut norm_seed = seed + 500;
    let mut bn = || {
        shape.batch_norm.then(|| {
            norm_seed += 10;
            let v = |k: u64, scale: f32, offset: f32| -> Vec<f32> {
                signed_values(h, norm_seed + k)
                    .into_iter()
                    .map(|x| x * scale + offset)
                    .collect()
            };
            BatchNormWeights {
                gamma: v(1, 0.5, 1.0),
                beta: v(2, 0.2, 0.0),
                running_mean: v(3, 0.3, 0.0),
                running_var: v(4, 0.5, 1.0),
                epsilon: 1e-5,
            }
        })
    };
    let mut block = |convs: &mut Vec<LayerWeights>| BlockWeights {
        bn1: bn(),
        conv1: convs.pop().expect("conv"),
        bn2: bn(),
        conv2: convs.pop().expect("conv"),
    };
    let before = (0..shape.before).map(|_| block(&mut convs)).collect();
    let after = (0..shape.after).map(|_| block(&mut convs)).collect();
    // The dense block sums N terms: scaled by 1/√N as the burn initialisation is.
    let dense = shape.dense.then(|| {
        let mut conv = convs.pop().expect("conv");
        let s = 1.0 / (n.max(1) as f32).sqrt();
        conv.kernels.iter_mut().for_each(|v| *v *= s);
        DenseWeights { bn: bn(), conv }
    });
    SagcnWeights {
        nodes: n,
        rings: shape.rings,
        input: shape.input,
        hidden: h,
        output: shape.output,
        dense_skip: true,
        elu_alpha: 1.0,
        input_layer,
        before,
        dense,
        after,
        output_layer,
    }
}
