//! `PlainTexNet::forward` allocates nothing once the network exists. Own test binary: the
//! counting allocator sees every thread of the process (rayon's workers included).

use ddc_texnet::{PlainTexNet, TexNetArch, TexNetWeights};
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

#[test]
fn steady_state_forward_passes_allocate_nothing() {
    let arch = TexNetArch {
        size: 128,
        depth: 7,
        ..TexNetArch::demo()
    };
    let mut net = PlainTexNet::new(TexNetWeights::random(&arch, 1).unwrap()).unwrap();
    let input = vec![0.25; arch.input_len()];
    let texture = vec![0.5; arch.texture_len()];
    let mut out = vec![0.0; arch.texture_len()];
    // On a rayon worker, as a real-time loop would run (inside `ThreadPool::install`): parallel
    // loops called from outside the pool go through rayon's global injector queue, which
    // allocates a block every 63 jobs.
    let counted = rayon::scope(|_| {
        for _ in 0..2 {
            net.forward(&input, &texture, &mut out).unwrap();
        }
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for _ in 0..10 {
            net.forward(&input, &texture, &mut out).unwrap();
        }
        ALLOCATIONS.load(Ordering::SeqCst) - before
    });
    println!(
        "isa {}: {counted} allocations in 10 forward passes",
        net.isa()
    );
    assert_eq!(counted, 0, "the forward pass allocated");
}
