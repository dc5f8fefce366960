//! `ddc bench sagc`: one SAGC layer, forward + backward, the fused kernel against the composed
//! layer (both burn, autodiff on Flex), and the plain-slice kernel alone.

use std::sync::Arc;
use std::time::Instant;

use burn::tensor::{Device, Distribution, Tensor};
use serde::{Deserialize, Serialize};

use ddc_learn::sagc::{Sagc, SagcConfig, SagcError, SagcImpl};
use ddc_sagc::kernel::{self, SagcDims};
use ddc_sagc::mesh::{grid_adjacency, ring_graph};
use ddc_sagc::SagcTopology;

/// Settings of [`bench`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchConfig {
    /// Grid side: the mesh has `side²` vertices.
    pub side: usize,
    /// Ring radius R.
    pub rings: u32,
    /// Batch size B.
    pub batch: usize,
    /// Features in and out (H = H').
    pub features: usize,
    /// Timed runs per implementation (after one warm-up each).
    pub runs: usize,
}

impl Default for BenchConfig {
    /// N = 71² = 5041 vertices, 3-ring (≈37 neighbours per row), B = 4, 16 → 16, 15 runs
    /// (the median of 15 interleaved runs is stable on a shared machine; 7 was not).
    fn default() -> Self {
        Self {
            side: 71,
            rings: 3,
            batch: 4,
            features: 16,
            runs: 15,
        }
    }
}

/// Result of [`bench`]: medians and minima in milliseconds, speedup of the medians.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// Nodes N.
    pub nodes: usize,
    /// Mean neighbours per row.
    pub mean_degree: f32,
    /// Median fused-kernel time.
    pub kernel_ms: f64,
    /// Median composed time.
    pub composed_ms: f64,
    /// `composed_ms / kernel_ms`.
    pub speedup: f64,
    /// Best fused-kernel time.
    pub kernel_best_ms: f64,
    /// Best composed time.
    pub composed_best_ms: f64,
    /// Median of the plain-slice kernel alone (forward + backward, no tensors, no autodiff).
    pub raw_kernel_ms: f64,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// One forward + backward of the layer under the loss Σ y ⊙ g. The Flex backend executes
/// eagerly, so the gradients exist when `backward` returns; reading them back to host vectors
/// is not part of the layer and not timed.
fn step(layer: &Sagc, x: &Tensor<3>, g: &Tensor<3>) -> Result<f64, SagcError> {
    let t = Instant::now();
    let y = layer.forward(x.clone())?;
    let grads = (y * g.clone()).sum().backward();
    let gx = x.grad(&grads);
    let gk = layer.kernels.grad(&grads);
    let ms = t.elapsed().as_secs_f64() * 1e3;
    if gx.is_none() || gk.is_none() {
        return Err(SagcError::Shape {
            what: "benchmark gradients",
            expected: "gradients for x and kernels".into(),
            got: "none".into(),
        });
    }
    Ok(ms)
}

/// SAGC layer forward + backward on a grid mesh's R-ring graph on the Flex CPU backend with
/// autodiff: the fused custom op against the composed formulation, interleaved.
pub fn bench(config: &BenchConfig) -> Result<BenchReport, SagcError> {
    let graph = ring_graph(&grid_adjacency(config.side, config.side), config.rings)?;
    let nodes = graph.num_nodes();
    let mean_degree = graph.nnz() as f32 / nodes.max(1) as f32;
    let topo = Arc::new(SagcTopology::sparse(graph)?);
    let device = Device::flex().autodiff();
    let cfg = SagcConfig::new(config.features, config.features);
    let fast = Sagc::new(&cfg, topo, &device);
    let slow = fast.clone().with_impl(SagcImpl::Composed);
    let shape = [config.batch, nodes, config.features];
    let x = Tensor::<3>::random(shape, Distribution::Normal(0.0, 1.0), &device).require_grad();
    let g = Tensor::<3>::random(shape, Distribution::Normal(0.0, 1.0), &device);
    step(&fast, &x, &g)?;
    step(&slow, &x, &g)?;
    let (mut kt, mut ct) = (Vec::new(), Vec::new());
    for _ in 0..config.runs.max(1) {
        kt.push(step(&fast, &x, &g)?);
        ct.push(step(&slow, &x, &g)?);
    }
    let mut raw = Vec::new();
    let d = SagcDims {
        batch: config.batch,
        nodes,
        fin: config.features,
        fout: config.features,
    };
    let xv = x.to_data().try_to_vec::<f32>().unwrap_or_default();
    let wv = fast
        .kernels
        .val()
        .to_data()
        .try_to_vec::<f32>()
        .unwrap_or_default();
    let bv = fast
        .bias
        .val()
        .to_data()
        .try_to_vec::<f32>()
        .unwrap_or_default();
    let gv = g.to_data().try_to_vec::<f32>().unwrap_or_default();
    for _ in 0..config.runs.max(1) {
        let t = Instant::now();
        let y = kernel::forward(fast.topology(), &d, &xv, &wv, &bv)?;
        let grads = kernel::backward(fast.topology(), &d, &xv, &wv, &gv)?;
        raw.push(t.elapsed().as_secs_f64() * 1e3 + 0.0 * (y[0] + grads.x[0]) as f64);
    }
    let kernel_best_ms = kt.iter().copied().fold(f64::INFINITY, f64::min);
    let composed_best_ms = ct.iter().copied().fold(f64::INFINITY, f64::min);
    let (kernel_ms, composed_ms) = (median(&mut kt), median(&mut ct));
    Ok(BenchReport {
        nodes,
        mean_degree,
        kernel_ms,
        composed_ms,
        speedup: composed_ms / kernel_ms,
        kernel_best_ms,
        composed_best_ms,
        raw_kernel_ms: median(&mut raw),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_runs_on_a_small_grid() {
        let cfg = BenchConfig {
            side: 12,
            runs: 1,
            ..Default::default()
        };
        let r = bench(&cfg).expect("bench");
        assert_eq!(r.nodes, 144);
        assert!(
            r.kernel_ms > 0.0 && r.composed_ms > 0.0 && r.raw_kernel_ms > 0.0,
            "{r:?}"
        );
    }
}
