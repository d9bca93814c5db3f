//! Data-parallel helpers that fall back to a plain loop for small inputs (where waking threads
//! costs more than the work) and keep every reduction in a fixed order, so results are
//! bit-identical whatever the number of threads.

use rayon::prelude::*;

mod phases;
#[cfg(all(test, loom))]
mod phases_loom;
mod sync;

#[cfg(test)]
pub use phases::phases;
pub use phases::{MAX_PARTS, phases_chained, phases_local};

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

/// Parts per phase of [`phases_local`] for work over `items` elements: one below
/// [`PARALLEL_MIN_ITEMS`], else four per thread. More parts balance the threads better, but
/// each costs its scheduling and its rows' edges; four per thread was the fastest on the
/// benchmark cloth (`drape bench`, figures in the commit that chose it).
pub fn parts_for(items: usize) -> usize {
    if items < PARALLEL_MIN_ITEMS { 1 } else { (4 * rayon::current_num_threads()).min(MAX_PARTS) }
}

/// Particles per run of a per-particle pass: a run's slices stay in the L1 cache while the
/// pass's straight loops go over them.
pub const RUN: usize = 1024;

/// The runs of [`RUN`] consecutive items (the last one shorter) in the `part`-th of `parts`
/// pieces of `0..n`.
pub fn runs(n: usize, part: usize, parts: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    piece(n.div_ceil(RUN), part, parts).map(move |k| k * RUN..((k + 1) * RUN).min(n))
}

/// The items of [`runs`]`(n, part, parts)`, as one range.
pub fn runs_span(n: usize, part: usize, parts: usize) -> std::ops::Range<usize> {
    let runs = piece(n.div_ceil(RUN), part, parts);
    (runs.start * RUN).min(n)..(runs.end * RUN).min(n)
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

/// max f(i) for i in 0..n (0 when n = 0), chunk by chunk.
pub fn max(n: usize, partials: &mut Vec<f64>, f: impl Fn(usize) -> f64 + Sync + Send) -> f64 {
    if n < PARALLEL_MIN_ITEMS {
        return (0..n).map(f).fold(0.0, f64::max);
    }
    let chunks = n.div_ceil(CHUNK);
    partials.resize(chunks, 0.0);
    partials.par_iter_mut().enumerate().for_each(|(c, p)| {
        *p = (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).fold(0.0, f64::max);
    });
    partials.iter().copied().fold(0.0, f64::max)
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
    fn chunked_sum_matches_sequential_order_independent_of_threads() {
        let n = 50_000;
        let mut partials = Vec::new();
        // No transcendental functions: Miri perturbs their results on purpose, call by call.
        let f = |i: usize| ((i as f64) * 0.37).fract() - 0.5;
        let a = sum(n, &mut partials, f);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let b = pool.install(|| sum(n, &mut partials, f));
        assert_eq!(a.to_bits(), b.to_bits());
        let exact: f64 = (0..n).map(f).sum();
        assert!((a - exact).abs() < 1e-9);
    }
}
