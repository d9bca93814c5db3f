//! A global allocator that counts the current thread's allocations, for tests that check a
//! step or a frame allocates nothing: install it with
//! `#[global_allocator] static GLOBAL: drape_sim::alloc_count::Counting = drape_sim::alloc_count::Counting;`
//! and compare [`allocations`] before and after.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Forwards to the system allocator, counting each allocation on the thread that makes it.
pub struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator unchanged; the counter is a thread-local `Cell`
// with a const initialiser, so counting never allocates or re-enters the allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        // SAFETY: the caller's contract for `alloc`, passed on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout (the caller's contract).
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations made so far by the current thread (zero unless [`Counting`] is installed).
pub fn allocations() -> u64 {
    ALLOCATIONS.with(|a| a.get())
}
