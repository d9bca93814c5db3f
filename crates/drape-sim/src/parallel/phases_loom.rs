//! Model-checked tests of the phase scheduler's claim / wait / chain protocol: `loom` runs
//! each case under every interleaving of its threads (up to a preemption bound) and every
//! outcome the memory model allows for the atomics. Each part writes the cells of its
//! footprint through `loom`'s `UnsafeCell`, so `loom` reports any two parts that touch a cell
//! without the scheduler ordering them (a data race), and the cells' final values show that
//! every part ran once, in phase order.
//!
//! Run with `RUSTFLAGS="--cfg loom" cargo test -p drape-sim --lib --release parallel::phases_loom`
//! (`.ci/run` does, in its own target directory).

use std::ops::Range;

use loom::cell::UnsafeCell;
use loom::sync::Arc;

use super::phases::{Schedule, Work};

/// One scheduled run shared by the model's threads: its phases, their footprints over
/// `cells`, and the chains.
struct Case {
    schedule: Schedule,
    footprints: Vec<Vec<Range<usize>>>,
    chains: Vec<Vec<Option<usize>>>,
    cells: Cells,
}

/// The data the parts write.
struct Cells(Vec<UnsafeCell<u64>>);

// SAFETY: the threads share the cells as the scheduler's parts do: `loom` checks every access
// (that is what the test is for).
unsafe impl Sync for Cells {}

impl Case {
    fn new(footprints: Vec<Vec<Range<usize>>>, chains: Vec<Vec<Option<usize>>>, threads: usize) -> Self {
        let (count, parts) = (footprints.len(), footprints[0].len());
        let cells = footprints.iter().flatten().map(|r| r.end).max().unwrap_or(0);
        Case {
            schedule: Schedule::new(count, parts, threads),
            footprints,
            chains,
            cells: Cells((0..cells).map(|_| UnsafeCell::new(0)).collect()),
        }
    }

    /// The value part `part` of `phase` folds into each cell of its footprint: cells record the
    /// order of the parts that wrote them.
    fn mark(phase: usize, part: usize) -> u64 {
        (phase * 16 + part + 1) as u64
    }

    fn participate(&self) {
        let footprint = |phase: usize, part: usize| self.footprints[phase][part].clone();
        let after = |phase: usize, part: usize| self.chains[phase][part];
        let run = |phase: usize, part: usize| {
            for cell in &self.cells.0[self.footprints[phase][part].clone()] {
                cell.with_mut(|v| {
                    // SAFETY: loom checks that no other part touches this cell concurrently.
                    unsafe { *v = *v * 97 + Self::mark(phase, part) }
                });
            }
        };
        Work { schedule: &self.schedule, footprint: &footprint, after: &after, run: &run }.participate();
    }

    /// The cells' values had the phases run one after another.
    fn expected(&self) -> Vec<u64> {
        let mut cells = vec![0u64; self.cells.0.len()];
        for (phase, parts) in self.footprints.iter().enumerate() {
            for (part, footprint) in parts.iter().enumerate() {
                for v in &mut cells[footprint.clone()] {
                    *v = *v * 97 + Self::mark(phase, part);
                }
            }
        }
        cells
    }

    fn values(&self) -> Vec<u64> {
        // SAFETY: every thread has been joined.
        self.cells.0.iter().map(|c| c.with(|v| unsafe { *v })).collect()
    }
}

/// Runs `make()`'s case on `threads` threads (the model's main one and `threads − 1` spawned)
/// under every interleaving within `preemptions` preemptions, and checks the cells.
fn check(threads: usize, preemptions: usize, make: impl Fn() -> Case + Sync + Send + 'static) {
    let mut model = loom::model::Builder::new();
    model.preemption_bound = Some(preemptions);
    model.check(move || {
        let case = Arc::new(make());
        let helpers: Vec<_> = (1..threads)
            .map(|_| {
                let case = case.clone();
                loom::thread::spawn(move || case.participate())
            })
            .collect();
        case.participate();
        helpers.into_iter().for_each(|h| h.join().unwrap());
        assert_eq!(case.values(), case.expected());
    });
}

#[test]
fn neighbouring_parts_of_consecutive_phases_never_overlap_in_time() {
    // Rows shifted by one cell from phase to phase: each part of the second phase meets two
    // of the first and must wait for those only.
    check(2, 3, || {
        let footprints = vec![vec![0..2, 2..4, 4..6], vec![1..3, 3..5, 5..6]];
        Case::new(footprints, vec![vec![None; 3]; 2], 2)
    });
}

#[test]
fn disjoint_parts_run_early_and_everything_two_phases_back_is_complete() {
    // Phase 1 touches nothing of phase 0's part 1, so it may start before it ends; phase 2's
    // part 1 meets phase 0's part 1 only through the "two phases back" rule.
    check(2, 3, || {
        let footprints = vec![vec![0..2, 2..4], vec![0..1, 1..2], vec![0..2, 2..4]];
        Case::new(footprints, vec![vec![None; 2]; 3], 2)
    });
}

#[test]
fn a_chained_part_waits_for_its_predecessor_in_the_same_phase() {
    // A pipeline: in phase 1, part 1 works on what part 0 of the same phase left.
    check(2, 3, || {
        let footprints = vec![vec![0..1, 1..2], vec![0..2, 1..3]];
        Case::new(footprints, vec![vec![None, None], vec![None, Some(0)]], 2)
    });
}

#[test]
fn three_threads_on_two_home_blocks_share_the_work() {
    // More threads than blocks: the third shares a home block and takes untaken tickets.
    check(3, 2, || {
        let footprints = vec![vec![0..2, 2..4], vec![1..3, 3..4]];
        Case::new(footprints, vec![vec![None; 2]; 2], 2)
    });
}
