//! The per-frame path allocates nothing once the runtime exists. Own test binary: the
//! counting allocator sees every thread of the process (rayon's workers included).

use ddc_learn::nets::{Sagcn, SagcnConfig};
use ddc_runtime::synth::{self, SynthSpec};
use ddc_runtime::{
    deltanet_adjacency, egnet_adjacency, GeometryRuntime, NetSource, Precision, RuntimeOptions,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded unchanged to the system allocator, which upholds the
// `GlobalAlloc` contract; the counter has no effect on the memory handed out.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn steady_state_frames_allocate_nothing() {
    // Large enough (930 vertices) that the network passes split across rayon's threads.
    let spec = SynthSpec {
        rings: 31,
        segments: 30,
        nodes: 60,
        shuffle: None,
    };
    let c = synth::character(spec).expect("character");
    let device = burn::tensor::Device::flex();
    let eg = Sagcn::from_adjacency(&SagcnConfig::egnet(2), &egnet_adjacency(&c), &device)
        .expect("egnet");
    let adj = deltanet_adjacency(&c).expect("mesh adjacency");
    let delta = Sagcn::from_adjacency(&SagcnConfig::deltanet(2), &adj, &device).expect("deltanet");
    let (eg, delta) = (
        eg.plain_weights().expect("egnet weights"),
        delta.plain_weights().expect("deltanet weights"),
    );
    let motion = synth::walk(40);
    for precision in [Precision::F32, Precision::Bf16, Precision::Bf16Amx] {
        let options = RuntimeOptions {
            precision,
            ..RuntimeOptions::default()
        };
        let mut rt = GeometryRuntime::new(
            c.clone(),
            NetSource::Weights(&eg),
            Some(NetSource::Weights(&delta)),
            options,
        )
        .expect("runtime")
        .with_batch_capacity(4);
        println!("{precision:?}: DeltaNet on {}", rt.deltanet_isa());
        // The frame loop runs on a rayon worker (as a real-time loop would, e.g. inside
        // `ThreadPool::install`): rayon's parallel loops called from outside the pool go
        // through its global injector queue, which allocates a block every 63 jobs.
        let counts = rayon::scope(|_| {
            // Warm-up: thread-locals and deques are a one-time cost.
            for f in motion.iter().take(3) {
                rt.push(f).expect("warm-up");
            }
            rt.frames(&motion, 0, 4).expect("warm-up batch");
            let (mut streamed, mut offline, mut batched) = (0, 0, 0);
            for (t, f) in motion.iter().enumerate() {
                streamed += allocations(|| {
                    rt.push(f).expect("push");
                });
                offline += allocations(|| {
                    rt.frame(&motion, t).expect("frame");
                });
                if t + 4 <= motion.len() {
                    batched += allocations(|| {
                        rt.frames(&motion, t, 1 + t % 4).expect("batch");
                    });
                }
            }
            (streamed, offline, batched)
        });
        let (streamed, offline, batched) = counts;
        println!(
            "{precision:?}: allocations in {} frames: push {streamed}, frame {offline}, \
             batches {batched}",
            motion.len()
        );
        assert_eq!(
            (streamed, offline, batched),
            (0, 0, 0),
            "{precision:?}: the per-frame path allocated"
        );
    }
}
