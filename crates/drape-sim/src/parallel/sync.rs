//! The synchronisation primitives the phase scheduler uses: the standard library's, or
//! `loom`'s models of them when built with `--cfg loom` (so that `loom` can explore every
//! interleaving of the scheduler's threads).

#[cfg(loom)]
pub use loom::sync::atomic::{AtomicBool, AtomicUsize, Ordering, fence};
#[cfg(not(loom))]
pub use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering, fence};

/// A pause in a spin-wait (under `loom`, a point where another thread may run).
#[inline]
pub fn spin_loop() {
    #[cfg(loom)]
    loom::hint::spin_loop();
    #[cfg(not(loom))]
    std::hint::spin_loop();
}

/// Lets another thread run.
#[inline]
pub fn yield_now() {
    #[cfg(loom)]
    loom::thread::yield_now();
    #[cfg(not(loom))]
    std::thread::yield_now();
}
