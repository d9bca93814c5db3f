//! Data-parallel helpers that fall back to a plain loop for small inputs (where waking threads
//! costs more than the work) and keep every reduction in a fixed order, so results are
//! bit-identical whatever the number of threads.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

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

/// Most parts per phase that [`phases_local`] tracks one by one ([`parts_for`] stays below).
pub const MAX_PARTS: usize = 1024;

/// Runs `count` phases of `parts` parts each, in order: every part of a phase finishes
/// before any part of the next one starts, and the parts of a phase run concurrently on the
/// pool's threads — one parallel region for the lot instead of a fork-join per phase (on two
/// cores a fork-join costs tens of microseconds of thread wake-ups, more than a short phase).
/// Parts of one phase must touch disjoint data; which thread runs a part never changes its
/// result. (The steps use [`phases_local`], whose parts wait only for their neighbours;
/// this barrier form is the reference its tests compare with.)
#[cfg(test)]
pub fn phases(count: usize, parts: usize, run: impl Fn(usize, usize) + Sync) {
    phases_local(count, parts, |_, _| 0..usize::MAX, run);
}

/// Runs `count` phases of `parts` parts each, like a sequence of parallel loops (the parts of
/// a phase concurrently, the phases in order), for parts that declare what they touch: `footprint(phase, part)` is a range of
/// indices (particles, say) covering everything the part reads or writes that another phase
/// writes or reads (an empty range for a part with nothing to do, `0..usize::MAX` for one that
/// may touch anything). A part starts once every phase before the previous one is complete
/// and the parts of the previous phase whose footprints overlap its own are done: a thread
/// that finished its share of a phase goes on with the next phase's parts that do not depend
/// on the parts still running, instead of waiting at a barrier for the slowest one (a
/// wavefront; with rows of a grid as footprints the waits at phase ends all but vanish).
///
/// Each thread has a home block of consecutive parts and runs them phase after phase, so
/// that its data stays in its own core's cache (handing parts out in turn to whichever
/// thread comes first moves half of the data between cores every phase: on two cores that
/// made the explicit integrators' force pass 40 % and their integration 2.7 times costlier
/// in cycles than on one thread). A thread whose next part must wait runs the earliest part
/// no thread has taken yet in the meantime, so a thread that is late or never starts only
/// costs balance, never progress: the calling thread alone completes every phase, and
/// nothing deadlocks whatever else the pool is doing. A part that panics abandons the run.
/// With more than [`MAX_PARTS`] parts the phases run on the calling thread alone.
pub fn phases_local(
    count: usize,
    parts: usize,
    footprint: impl Fn(usize, usize) -> Range<usize> + Sync,
    run: impl Fn(usize, usize) + Sync,
) {
    phases_chained(count, parts, footprint, |_, _| None, run);
}

/// [`phases_local`] where a part may also wait for one earlier part of its own phase:
/// `after(phase, part)`, a part with a lower index (a pipeline: part p of a phase working on
/// what part p − k of the same phase left, say rows below its rows). Lower indices keep the
/// guarantee that whatever a waiting thread runs meanwhile waits only for parts already taken.
pub fn phases_chained(
    count: usize,
    parts: usize,
    footprint: impl Fn(usize, usize) -> Range<usize> + Sync,
    after: impl Fn(usize, usize) -> Option<usize> + Sync,
    run: impl Fn(usize, usize) + Sync,
) {
    let threads = rayon::current_num_threads().min(parts).min(MAX_BLOCKS);
    if threads <= 1 || parts > MAX_PARTS {
        (0..count * parts).for_each(|t| run(t / parts, t % parts));
        return;
    }
    let schedule = Schedule::new(count, parts, threads);
    let work = Work { schedule: &schedule, footprint: &footprint, after: &after, run: &run };
    let participate = || {
        let _guard = Abandon(&schedule.abandoned);
        let home = schedule.arrivals.fetch_add(1, Ordering::Relaxed) % threads;
        loop {
            let ticket = schedule.take(home).or_else(|| schedule.earliest_untaken(count));
            let Some((block, k)) = ticket else { return };
            if !work.run_ticket(block, k, true) {
                return;
            }
        }
    };
    team(threads - 1, &participate);
}

/// Most home blocks of [`phases_local`] (threads beyond share them).
const MAX_BLOCKS: usize = 64;

/// The bookkeeping of [`phases_local`].
struct Schedule {
    count: usize,
    parts: usize,
    /// Home blocks: block b holds parts `piece(parts, b, blocks)`.
    blocks: usize,
    /// Threads that joined so far (their home blocks in turn).
    arrivals: AtomicUsize,
    /// The next ticket of each block no thread has taken; block b's tickets are its parts
    /// phase by phase.
    next: [AtomicUsize; MAX_BLOCKS],
    /// Phases 0..complete are done, every part of them.
    complete: AtomicUsize,
    /// `stamps[p % 2][part]` ≥ p + 1 once that part of phase p is done (a part of phase p + 2
    /// only starts once phase p is complete, so two rows suffice and stamps only grow).
    stamps: [[AtomicUsize; MAX_PARTS]; 2],
    /// Set by a part that panicked.
    abandoned: AtomicBool,
}

/// Marks the run abandoned when a part panics, so that the others stop waiting for it.
struct Abandon<'a>(&'a AtomicBool);

impl Drop for Abandon<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Release);
        }
    }
}

impl Schedule {
    fn new(count: usize, parts: usize, blocks: usize) -> Self {
        let row = || std::array::from_fn(|_| AtomicUsize::new(0));
        Schedule {
            count,
            parts,
            blocks,
            arrivals: AtomicUsize::new(0),
            next: std::array::from_fn(|_| AtomicUsize::new(0)),
            complete: AtomicUsize::new(0),
            stamps: [row(), row()],
            abandoned: AtomicBool::new(false),
        }
    }

    /// The parts of `block`.
    fn block_parts(&self, block: usize) -> Range<usize> {
        piece(self.parts, block, self.blocks)
    }

    /// The phase and part of ticket `k` of `block`.
    fn ticket(&self, block: usize, k: usize) -> (usize, usize) {
        let parts = self.block_parts(block);
        (k / parts.len(), parts.start + k % parts.len())
    }

    /// The tickets of `block`: its parts in every phase.
    fn tickets(&self, block: usize) -> usize {
        self.count * self.block_parts(block).len()
    }

    /// Takes ticket `k` of `block` if it is still the next one.
    fn claim(&self, block: usize, k: usize) -> bool {
        self.next[block].compare_exchange(k, k + 1, Ordering::Relaxed, Ordering::Relaxed).is_ok()
    }

    /// Takes the next ticket of `block`, if any is left.
    fn take(&self, block: usize) -> Option<(usize, usize)> {
        loop {
            let k = self.next[block].load(Ordering::Relaxed);
            if k >= self.tickets(block) {
                return None;
            }
            if self.claim(block, k) {
                return Some((block, k));
            }
        }
    }

    /// Takes the untaken ticket of the earliest phase before `before` (any block), if any.
    /// Every ticket of an earlier phase is then taken, so what this one waits for is already
    /// in the hands of running threads.
    fn earliest_untaken(&self, before: usize) -> Option<(usize, usize)> {
        loop {
            let mut best: Option<(usize, usize, usize)> = None;
            for block in 0..self.blocks {
                let k = self.next[block].load(Ordering::Relaxed);
                if k >= self.tickets(block) {
                    continue;
                }
                let phase = self.ticket(block, k).0;
                if phase < before && best.is_none_or(|(p, _, _)| phase < p) {
                    best = Some((phase, block, k));
                }
            }
            let (_, block, k) = best?;
            if self.claim(block, k) {
                return Some((block, k));
            }
        }
    }

    /// True once every phase before `phase − 1` is complete, the parts of `phase − 1` whose
    /// footprints overlap `mine` are done, and so is part `after` of this phase.
    fn inputs_ready(
        &self,
        phase: usize,
        mine: &Range<usize>,
        after: Option<usize>,
        footprint: &impl Fn(usize, usize) -> Range<usize>,
    ) -> bool {
        if after.is_some_and(|part| self.stamps[phase % 2][part].load(Ordering::Acquire) <= phase) {
            return false;
        }
        let Some(previous) = phase.checked_sub(1) else { return true };
        if self.complete.load(Ordering::Acquire) < previous {
            return false;
        }
        let overlaps = |other: Range<usize>| other.start < mine.end && mine.start < other.end;
        (0..self.parts)
            .filter(|&part| overlaps(footprint(previous, part)))
            .all(|part| self.stamps[previous % 2][part].load(Ordering::Acquire) > previous)
    }

    /// Records that `part` of `phase` is done and moves `complete` past every phase now
    /// complete. Sequentially consistent: two threads finishing the last parts of two
    /// consecutive phases each see the other's stamp or its advance, so none is missed.
    fn done(&self, phase: usize, part: usize) {
        self.stamps[phase % 2][part].store(phase + 1, Ordering::SeqCst);
        loop {
            let w = self.complete.load(Ordering::SeqCst);
            if w >= self.count || !self.stamps[w % 2][..self.parts].iter().all(|s| s.load(Ordering::SeqCst) > w) {
                return;
            }
            let _ = self.complete.compare_exchange(w, w + 1, Ordering::SeqCst, Ordering::SeqCst);
        }
    }
}

/// What the threads of one [`phases_local`] share.
struct Work<'a, F, A, R> {
    schedule: &'a Schedule,
    footprint: &'a F,
    after: &'a A,
    run: &'a R,
}

impl<F: Fn(usize, usize) -> Range<usize>, A: Fn(usize, usize) -> Option<usize>, R: Fn(usize, usize)> Work<'_, F, A, R> {
    /// Runs ticket `k` of `block` once its inputs are ready; while it waits, runs the earliest
    /// untaken tickets if `helping` (their own inputs are all taken, so they need no help).
    /// False if the run was abandoned.
    fn run_ticket(&self, block: usize, k: usize, helping: bool) -> bool {
        let schedule = self.schedule;
        let (phase, part) = schedule.ticket(block, k);
        let mine = (self.footprint)(phase, part);
        let after = (self.after)(phase, part);
        assert!(after.is_none_or(|earlier| earlier < part), "part {part} of phase {phase} waits for a later part");
        let mut spins = 0u32;
        while !schedule.inputs_ready(phase, &mine, after, self.footprint) {
            if schedule.abandoned.load(Ordering::Acquire) {
                return false;
            }
            if let Some((other, j)) = helping.then(|| schedule.earliest_untaken(phase)).flatten() {
                if !self.run_ticket(other, j, false) {
                    return false;
                }
            } else if spins < 4096 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
        (self.run)(phase, part);
        schedule.done(phase, part);
        true
    }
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

/// Parts per phase of [`phases_local`] for work over `items` elements: one below
/// [`PARALLEL_MIN_ITEMS`], else four per thread. More parts balance the threads better, but
/// each costs its scheduling and its rows' edges: on the benchmark cloth with two threads
/// (alternated runs, `drape bench`), four per thread took 0.049 wall s per simulated second at
/// N = 64 against 0.063 with eight, and were as fast as eight at N = 128 and 256.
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
    fn local_phases_order_every_pair_of_overlapping_parts_and_every_chained_pair() {
        let (count, parts) = (60, 8);
        // Pseudo-random footprints in 0..100: some empty, some everything.
        let footprint = |phase: usize, part: usize| {
            let h = (phase * 7919 + part * 104_729).wrapping_mul(2_654_435_761) % 1_000_003;
            match h % 13 {
                0 => 0..usize::MAX,
                1 => 0..0,
                _ => h % 100..h % 100 + h % 30,
            }
        };
        // Every third phase a pipeline: part p after part p − 3 (or p − 1 for the first ones).
        let after = |phase: usize, part: usize| (phase.is_multiple_of(3) && part > 0).then(|| if part >= 3 { part - 3 } else { part - 1 });
        let clock = AtomicUsize::new(0);
        let span: Vec<[AtomicUsize; 2]> = (0..count * parts).map(|_| [AtomicUsize::new(0), AtomicUsize::new(0)]).collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        pool.install(|| {
            phases_chained(count, parts, footprint, after, |phase, part| {
                let [start, end] = &span[phase * parts + part];
                start.store(clock.fetch_add(1, Ordering::SeqCst) + 1, Ordering::SeqCst);
                (0..(phase * part) % 200).for_each(|_| std::hint::spin_loop());
                end.store(clock.fetch_add(1, Ordering::SeqCst) + 1, Ordering::SeqCst);
            })
        });
        let at = |t: usize, k: usize| span[t][k].load(Ordering::SeqCst);
        for t in 0..count * parts {
            assert!(at(t, 0) > 0 && at(t, 1) > at(t, 0), "ticket {t} ran once");
            let (phase, part) = (t / parts, t % parts);
            let mine = footprint(phase, part);
            for earlier in 0..phase * parts {
                let other = footprint(earlier / parts, earlier % parts);
                let overlap = other.start < mine.end && mine.start < other.end;
                // Overlapping parts are ordered; so is everything two or more phases back.
                if overlap || earlier / parts + 1 < phase {
                    assert!(at(earlier, 1) < at(t, 0), "ticket {earlier} ({other:?}) must end before {t} ({mine:?}) starts");
                }
            }
            if let Some(before) = after(phase, part) {
                assert!(at(phase * parts + before, 1) < at(t, 0), "part {before} of phase {phase} must end before part {part} starts");
            }
        }
    }

    #[test]
    fn local_phases_finish_when_no_other_thread_can_help() {
        use std::sync::atomic::AtomicBool;
        // One of the pool's two threads is held busy outside rayon: the thread running the
        // phases must take every block's parts itself.
        let (released, sum) = (AtomicBool::new(false), AtomicUsize::new(0));
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        pool.install(|| {
            rayon::join(
                || {
                    while !released.load(Ordering::Acquire) {
                        std::hint::spin_loop();
                    }
                },
                || {
                    // Odd phases chain each part to the one four before it, in the other
                    // thread's home block.
                    phases_chained(
                        40,
                        8,
                        |_, part| part * 10..part * 10 + 12,
                        |phase, part| (phase % 2 == 1 && part >= 4).then(|| part - 4),
                        |phase, part| {
                            sum.fetch_add(phase * 8 + part, Ordering::Relaxed);
                        },
                    );
                    released.store(true, Ordering::Release);
                },
            )
        });
        assert_eq!(sum.load(Ordering::Relaxed), (0..320).sum::<usize>());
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
