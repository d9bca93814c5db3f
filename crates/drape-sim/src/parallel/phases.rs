//! The phase scheduler: runs a sequence of parallel loops ("phases") in one parallel region,
//! each part of a phase starting as soon as the parts it depends on are done (a wavefront)
//! instead of at a barrier. Lock-free: atomic tickets hand parts out, atomic stamps record
//! what is done. Its protocol is model-checked with `loom` (`phases_loom.rs`; see the README's
//! "Testing" section for the command).

use std::ops::Range;

use super::piece;
use super::sync::{AtomicBool, AtomicUsize, Ordering, fence, spin_loop, yield_now};

/// Most parts per phase that [`phases_local`] tracks one by one ([`super::parts_for`] stays below).
pub const MAX_PARTS: usize = if cfg!(loom) { 4 } else { 1024 };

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
/// thread comes first moves half of the data between cores every phase, which made the
/// explicit integrators' passes markedly costlier in cycles on two cores than on one). A
/// thread whose next part must wait runs the earliest part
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
    team(threads - 1, &|| work.participate());
}

/// Most home blocks of [`phases_local`] (threads beyond share them).
const MAX_BLOCKS: usize = if cfg!(loom) { 2 } else { 64 };

/// The bookkeeping of [`phases_local`].
pub(super) struct Schedule {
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
    pub(super) fn new(count: usize, parts: usize, blocks: usize) -> Self {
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
    /// complete. Two threads finishing the last parts of two consecutive phases must not both
    /// miss the other's work (A stamps phase p + 1's last part and reads `complete` = p; B
    /// advances `complete` to p + 1 and reads A's stamp as unset: then no one advances past
    /// p + 1). The sequentially consistent fence between each thread's write and its reads
    /// rules that out: whichever fence comes second in their single total order sees the
    /// other's write.
    fn done(&self, phase: usize, part: usize) {
        self.stamps[phase % 2][part].store(phase + 1, Ordering::Release);
        loop {
            fence(Ordering::SeqCst);
            let w = self.complete.load(Ordering::Acquire);
            if w >= self.count || !self.stamps[w % 2][..self.parts].iter().all(|s| s.load(Ordering::Acquire) > w) {
                return;
            }
            let _ = self.complete.compare_exchange(w, w + 1, Ordering::AcqRel, Ordering::Acquire);
        }
    }
}

/// What the threads of one [`phases_local`] share.
pub(super) struct Work<'a, F, A, R> {
    pub(super) schedule: &'a Schedule,
    pub(super) footprint: &'a F,
    pub(super) after: &'a A,
    pub(super) run: &'a R,
}

impl<F: Fn(usize, usize) -> Range<usize>, A: Fn(usize, usize) -> Option<usize>, R: Fn(usize, usize)> Work<'_, F, A, R> {
    /// One thread's share of the run: its home block's tickets in turn, then any earliest
    /// untaken ticket, until none is left or the run is abandoned.
    pub(super) fn participate(&self) {
        let schedule = self.schedule;
        let _guard = Abandon(&schedule.abandoned);
        let home = schedule.arrivals.fetch_add(1, Ordering::Relaxed) % schedule.blocks;
        loop {
            let ticket = schedule.take(home).or_else(|| schedule.earliest_untaken(schedule.count));
            let Some((block, k)) = ticket else { return };
            if !self.run_ticket(block, k, true) {
                return;
            }
        }
    }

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
                spin_loop();
                spins += 1;
            } else {
                yield_now();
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

#[cfg(all(test, not(loom)))]
mod tests {
    use super::*;

    #[test]
    fn phases_run_in_order_with_every_part_once() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        // Under Miri (which checks the threads' accesses for data races) a few phases suffice.
        let (count, parts) = if cfg!(miri) { (6, 4) } else { (200, 4) };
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
        let (count, parts) = if cfg!(miri) { (6, 8) } else { (60, 8) };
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
                        if cfg!(miri) { 4 } else { 40 },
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
        assert_eq!(sum.load(Ordering::Relaxed), (0..if cfg!(miri) { 32 } else { 320 }).sum::<usize>());
    }

    #[test]
    fn a_panicking_part_stops_the_phases_instead_of_hanging() {
        let result = std::panic::catch_unwind(|| phases(50, 2, |phase, _| assert!(phase != 10, "part of phase 10 fails")));
        assert!(result.is_err());
    }
}
