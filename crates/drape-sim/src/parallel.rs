//! Data-parallel helpers that fall back to a plain loop for small inputs (where waking threads
//! costs more than the work) and keep every reduction in a fixed order, so results are
//! bit-identical whatever the number of threads.

use rayon::prelude::*;

/// Below this many items a loop runs on the calling thread.
pub const PARALLEL_MIN_ITEMS: usize = 8192;
/// Items per parallel task.
pub const CHUNK: usize = 2048;

/// Runs `f` on a worker of rayon's pool (at once if already on one). Every parallel loop
/// started from outside the pool hands its work over and puts the caller to sleep until it
/// is done — tens of microseconds of wake-ups each time; a whole step moved into the pool
/// pays that once, and its loops then split work between workers by cheap work stealing.
pub fn in_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() { f() } else { rayon::join(f, || ()).0 }
}

/// Runs `count` phases of `parts` parts each, in order: every part of a phase finishes
/// before any part of the next one starts, and the parts of a phase run concurrently on the
/// pool's threads — one parallel region for the lot instead of a fork-join per phase (on two
/// cores a fork-join costs tens of microseconds of thread wake-ups, more than a short phase).
///
/// Parts are handed out as numbered tickets (phase × parts + part) in order; a thread waits
/// only for the parts of earlier phases, all of which already belong to threads that are
/// running, so the calling thread alone completes every phase if no helper ever starts, and
/// nothing deadlocks whatever else the pool is doing. Parts of one phase must touch disjoint
/// data; which thread runs a part never changes its result.
pub fn phases(count: usize, parts: usize, run: impl Fn(usize, usize) + Sync) {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let total = count * parts;
    let helpers = rayon::current_num_threads().min(parts).saturating_sub(1);
    if helpers == 0 {
        (0..total).for_each(|t| run(t / parts, t % parts));
        return;
    }
    let (ticket, done, abandoned) = (AtomicUsize::new(0), AtomicUsize::new(0), AtomicBool::new(false));
    // A part that panics abandons the run, so that the others stop waiting for it.
    struct Abandon<'a>(&'a AtomicBool);
    impl Drop for Abandon<'_> {
        fn drop(&mut self) {
            if std::thread::panicking() {
                self.0.store(true, Ordering::Release);
            }
        }
    }
    let participate = || {
        let _guard = Abandon(&abandoned);
        loop {
            let t = ticket.fetch_add(1, Ordering::Relaxed);
            if t >= total {
                return;
            }
            let ready = t - t % parts;
            let mut spins = 0u32;
            while done.load(Ordering::Acquire) < ready {
                if abandoned.load(Ordering::Acquire) {
                    return;
                }
                if spins < 4096 {
                    std::hint::spin_loop();
                    spins += 1;
                } else {
                    std::thread::yield_now();
                }
            }
            run(t / parts, t % parts);
            done.fetch_add(1, Ordering::Release);
        }
    };
    team(helpers, &participate);
}

/// Runs `participate` on the calling thread and on `helpers` more, through nested joins (no
/// heap allocation, unlike spawned tasks).
fn team(helpers: usize, participate: &(impl Fn() + Sync)) {
    if helpers == 0 {
        participate();
    } else {
        rayon::join(participate, || team(helpers - 1, participate));
    }
}

/// Parts per phase of [`phases`] for work over `items` elements: one below
/// [`PARALLEL_MIN_ITEMS`], else eight per thread. At the end of every phase a thread waits
/// for the others' last parts, so smaller parts waste less: measured in `perf` on the
/// 128 × 128 benchmark cloth with two threads, the time spent waiting is 15 % of the step with
/// two parts per thread, 10 % with four and 6–8 % with eight or sixteen.
pub fn parts_for(items: usize) -> usize {
    if items < PARALLEL_MIN_ITEMS { 1 } else { 8 * rayon::current_num_threads() }
}

/// Particles per run of a per-particle pass: a run's slices stay in the L1 cache while the
/// pass's straight loops go over them.
pub const RUN: usize = 1024;

/// The runs of [`RUN`] consecutive items (the last one shorter) in the `part`-th of `parts`
/// pieces of `0..n`.
pub fn runs(n: usize, part: usize, parts: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    piece(n.div_ceil(RUN), part, parts).map(move |k| k * RUN..((k + 1) * RUN).min(n))
}

/// The `part`-th of `parts` nearly equal consecutive pieces of `0..n`.
pub fn piece(n: usize, part: usize, parts: usize) -> std::ops::Range<usize> {
    n * part / parts..n * (part + 1) / parts
}

/// Calls `f(i, &mut out[i])` for every item, in parallel when `out` is large.
pub fn for_each_mut<T: Send>(out: &mut [T], f: impl Fn(usize, &mut T) + Sync + Send) {
    if out.len() < PARALLEL_MIN_ITEMS {
        out.iter_mut().enumerate().for_each(|(i, o)| f(i, o));
    } else {
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
            let base = c * CHUNK;
            chunk.iter_mut().enumerate().for_each(|(k, o)| f(base + k, o));
        });
    }
}

/// Calls `f(i, &mut a[i], &mut b[i])` for every item, in parallel when large.
pub fn for_each_mut2<A: Send, B: Send>(a: &mut [A], b: &mut [B], f: impl Fn(usize, &mut A, &mut B) + Sync + Send) {
    debug_assert_eq!(a.len(), b.len());
    if a.len() < PARALLEL_MIN_ITEMS {
        a.iter_mut().zip(b.iter_mut()).enumerate().for_each(|(i, (x, y))| f(i, x, y));
    } else {
        a.par_chunks_mut(CHUNK).zip(b.par_chunks_mut(CHUNK)).enumerate().for_each(|(c, (ca, cb))| {
            let base = c * CHUNK;
            ca.iter_mut().zip(cb.iter_mut()).enumerate().for_each(|(k, (x, y))| f(base + k, x, y));
        });
    }
}

/// Σ f(i) for i in 0..n in f64, summed chunk by chunk in a fixed order.
///
/// `partials` is scratch space (resized once, reused without allocating).
pub fn sum(n: usize, partials: &mut Vec<f64>, f: impl Fn(usize) -> f64 + Sync + Send) -> f64 {
    if n < PARALLEL_MIN_ITEMS {
        return (0..n).map(f).sum();
    }
    let chunks = n.div_ceil(CHUNK);
    partials.resize(chunks, 0.0);
    partials.par_iter_mut().enumerate().for_each(|(c, p)| {
        *p = (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum();
    });
    partials.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_run_in_order_with_every_part_once() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let (count, parts) = (200, 4);
        let seen: Vec<AtomicUsize> = (0..count * parts).map(|_| AtomicUsize::new(0)).collect();
        let completed = AtomicUsize::new(0);
        phases(count, parts, |phase, part| {
            // Every part of the earlier phases is done, none of the later ones started.
            let before = completed.load(Ordering::SeqCst);
            assert!(before >= phase * parts && before < (phase + 1) * parts, "phase {phase}: {before} parts done");
            seen[phase * parts + part].fetch_add(1, Ordering::SeqCst);
            completed.fetch_add(1, Ordering::SeqCst);
        });
        assert!(seen.iter().all(|s| s.load(Ordering::SeqCst) == 1));
        let pieces: Vec<usize> = (0..3).flat_map(|p| piece(10, p, 3)).collect();
        assert_eq!(pieces, (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn a_panicking_part_stops_the_phases_instead_of_hanging() {
        let result = std::panic::catch_unwind(|| phases(50, 2, |phase, _| assert!(phase != 10, "part of phase 10 fails")));
        assert!(result.is_err());
    }

    #[test]
    fn chunked_sum_matches_sequential_order_independent_of_threads() {
        let n = 50_000;
        let mut partials = Vec::new();
        let f = |i: usize| ((i as f64) * 0.37).sin();
        let a = sum(n, &mut partials, f);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let b = pool.install(|| sum(n, &mut partials, f));
        assert_eq!(a.to_bits(), b.to_bits());
        let exact: f64 = (0..n).map(f).sum();
        assert!((a - exact).abs() < 1e-9);
    }
}
