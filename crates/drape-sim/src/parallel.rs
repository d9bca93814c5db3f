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
