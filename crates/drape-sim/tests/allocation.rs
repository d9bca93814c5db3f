//! A step allocates nothing once its buffers exist (checked with a counting allocator).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::*;
use drape_sim::glam::Vec3;
use drape_sim::{PinSpec, Plane, Ray};

/// Counts allocations made by the current thread.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the counter is thread-local and never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|a| a.get())
}

/// Every integrator, with wind, contacts and a grab active: after two warm-up steps, further
/// steps make no allocation on the stepping thread (small cloths run on it entirely).
#[test]
fn steps_allocate_nothing_after_warm_up() {
    for kind in ALL {
        let mut sim = sim_of(grid(16, Plane::Xy, Vec3::new(0.0, 1.0, 0.4)), PinSpec::UpperCorners, kind);
        sim.control.wind.enabled = true;
        sim.control.wind.gusts = 0.5;
        sim.params.substeps = safe_substeps(&sim, 1.0 / 240.0);
        sim.grab(Ray { origin: Vec3::new(0.0, 0.8, 3.0), direction: Vec3::NEG_Z }).expect("grab");
        sim.move_grab(Vec3::new(0.2, 0.8, 0.8));
        run(&mut sim, 1.0 / 240.0, 2);
        let before = allocations();
        run(&mut sim, 1.0 / 240.0, 20);
        let made = allocations() - before;
        assert_eq!(made, 0, "{kind}: {made} allocations in 20 steps");
    }
}
