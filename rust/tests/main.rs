//! One integration-test binary made of modules (as nalgebra does), with a counting allocator
//! so tests can assert that hot paths do not allocate.
mod agent_hashes;
mod architecture;
mod currents;
mod dwa;
mod env;
mod fuzz;
mod keywords;
mod mlp;
mod model;
mod moving;
mod nmpc;
mod overlay;
mod path;
mod pool;
mod pure_pursuit;
mod reward;
mod rollout;
mod school;
mod situation;
mod snapshot;
mod vec_env;
mod water;

use fishenv_core::scenario::ScenarioConfig;
use std::alloc::{GlobalAlloc, Layout, System};

/// Every calm preset's config (the disturbed RandomTrackCurrents has its own tests, water.rs).
pub fn presets() -> Vec<ScenarioConfig> {
    ["SCurve", "Cloverleaf", "CircleObstacles", "Track", "RandomTrack"]
        .iter()
        .map(|name| ScenarioConfig::preset(name).unwrap())
        .collect()
}
use std::cell::Cell;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct CountingAllocator;

// SAFETY: forwards to the system allocator; only counts this thread's allocations.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Allocations made by this thread while `f` runs.
pub fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(|c| c.get());
    f();
    ALLOCATIONS.with(|c| c.get()) - before
}
