//! R4.4: the learning update allocates nothing per experience in steady
//! state (no new state, no initiation set to extend). Proven with a counting
//! global allocator, not asserted in prose.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call forwards to `System` with the caller's arguments
// unchanged, so `System` upholds the `GlobalAlloc` contract.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged from our caller, who upholds the contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged from our caller, who upholds the contract.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged from our caller, who upholds the contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steady_state_learning_allocates_nothing() {
    // R4.4
    for n in [10, 1_000] {
        let mut s = sge_learner::testing::SyntheticTasks::new(n, 64, 3);
        let before = ALLOCS.load(Ordering::Relaxed);
        let updated = s.replay(5_000);
        let after = ALLOCS.load(Ordering::Relaxed);
        assert!(updated > 0, "the experiences updated tasks");
        assert_eq!(
            after - before,
            0,
            "{n} tasks: allocations during 5000 experiences"
        );
    }
}

#[test]
fn the_counter_counts() {
    // The test above cannot pass vacuously: a new state extends initiation sets, which allocates.
    let before = ALLOCS.load(Ordering::Relaxed);
    let v: Vec<u64> = (0..100).collect();
    assert!(ALLOCS.load(Ordering::Relaxed) > before);
    drop(v);
}
