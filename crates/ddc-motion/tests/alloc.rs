//! The per-frame paths allocate nothing once the workspace exists (the real-time runtime's
//! requirement). Own test binary: the counting allocator sees every thread of the process.

mod common;

use common::{character, walk};
use ddc_motion::{FeatureConfig, MotionInputs, NormaliseConfig, TranslationFrame};
use glam::Vec3;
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
fn per_frame_inputs_allocate_nothing() {
    // Run on the one worker of a dedicated pool. The counter sees every thread of the
    // process, and rayon's own scheduling allocates now and then where the code under test
    // does not: loops called from outside any pool push jobs through the global injector,
    // whose queue blocks are allocated (seen under load in the workspace test run), and with
    // two workers on a loaded machine a fresh 2-thread pool allocated once in a few frames
    // ([0, 0, 1, 1, 0] per call in a CI run on a shared machine). On a single worker the parallel loops run inline on its local deque, so
    // every allocation counted is the per-frame paths' own.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(per_frame_inputs_allocate_nothing_on_a_worker);
}

fn per_frame_inputs_allocate_nothing_on_a_worker() {
    let c = character();
    let frames = walk(10, true);
    let norm = NormaliseConfig {
        translation_frame: TranslationFrame::Heading,
        wrap_rotation_y: true,
    };
    let m = MotionInputs::new(&c, 2, FeatureConfig::default(), norm).unwrap();
    let mut ws = m.workspace(&c);
    let mut eg = vec![0.0; m.eg_len(&c)];
    let mut delta = vec![0.0; m.delta_len(&c)];
    let mut fc = vec![0.0; m.fc_len()];
    let mut posed = vec![Vec3::ZERO; 3 * c.vertex_count()];
    // Warm-up: the first skinning call starts rayon's global thread pool (a one-time cost).
    m.geometry_into(&c, &frames, 0, &mut ws, &mut eg, &mut delta)
        .unwrap();
    ws.raw.reset();
    // Per call: push, geometry (streaming), geometry (offline), texture poses, FC input.
    let mut per_call = [0usize; 5];
    for (t, f) in frames.iter().enumerate() {
        per_call[0] += allocations(|| ws.push(f).unwrap());
        per_call[1] += allocations(|| {
            m.geometry_from_workspace_into(&c, &mut ws, &mut eg, &mut delta)
                .unwrap()
        });
        per_call[2] += allocations(|| {
            m.geometry_into(&c, &frames, t, &mut ws, &mut eg, &mut delta)
                .unwrap()
        });
        per_call[3] += allocations(|| {
            m.texture_poses_into(&c, &frames, t, &mut ws, &mut posed)
                .unwrap()
        });
        per_call[4] += allocations(|| m.fc_into(&frames, t, &mut ws, &mut fc).unwrap());
    }
    println!(
        "allocations in {} frames per call: {per_call:?}",
        frames.len()
    );
    assert_eq!(per_call, [0; 5], "the per-frame paths allocated");
}

fn allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}
