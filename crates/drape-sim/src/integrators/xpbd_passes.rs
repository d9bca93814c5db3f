//! The order of XPBD's Gauss-Seidel sweep over a grid's spring families, as parallel passes.
//!
//! A sweep's result depends on the order its constraints are projected in. Two orders are
//! used, both free of conflicts between the parts that run at once:
//!
//! - **Along columns**: the families with dc = 0 (structural (1, 0), bending (2, 0)), row after
//!   row from the first to the last (lexicographic order), each row's structural springs
//!   before its bending ones. A sweep in this order carries a correction along a whole
//!   column, where a red-black order of rows moves it one spring per sweep, so a hanging
//!   cloth is left less stretched for fewer substeps (figures in the README's XPBD notes);
//!   either way along the column: a cloth pinned at its last row instead of its first hangs
//!   alike (a test). Every column is a chain of these springs independent of the others, so
//!   the pass is a pipeline: the rows are split into blocks and the columns into [`CHUNKS`]
//!   chunks, and the part for (block b, chunk k) runs once the part for (block b − 1, chunk k)
//!   is done ([`parallel::phases_chained`]). Each block's rows are the rows its thread holds
//!   in the other passes, so no data moves between cores.
//! - **By row classes** for the other families (along rows, and the shear families): rows
//!   whose springs share no particle — every row for dr = 0 (along a row the springs split
//!   into two column classes, taken one after the other within the row), rows with ⌊r / dr⌋
//!   even, then odd, for dr > 0 — so the parts split the rows.
//!
//! The families keep the grid's order, the ones along columns gathered into one pass where
//! the first of them comes. Both orders are fixed by the grid alone (a column's rows are
//! projected in one order however its rows are split into blocks), so results do not depend
//! on the thread count.

use std::ops::Range;

use crate::grid_families::{Family, GridFamilies};
use crate::parallel;

/// Column chunks of the pipeline along columns: a part waits for the part above it to finish
/// its chunk, so with b blocks the pipeline fills in b − 1 chunk times of CHUNKS + b − 1.
pub(super) const CHUNKS: usize = 4;

/// Columns per unit of a chunk: chunks are whole 8-wide vectors.
const UNIT: usize = 8;

/// One pass of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Pass {
    /// One row class of consecutive families with row offset `dr`.
    Rows { dr: usize, families: Vec<usize>, rows: Vec<u32> },
    /// Every family along columns, each row's after the previous row's, from row 0 on.
    Columns { families: Vec<usize> },
}

/// True for the families whose springs join a particle to one further down its column.
fn along_columns(family: &Family) -> bool {
    family.dc == 0 && family.dr > 0
}

/// The passes of one sweep over `grid` (see the module documentation).
pub(super) fn passes(grid: &GridFamilies) -> Vec<Pass> {
    let mut passes = Vec::new();
    let mut pending: Option<(usize, Vec<usize>)> = None;
    let flush = |pending: &mut Option<(usize, Vec<usize>)>, passes: &mut Vec<Pass>| {
        if let Some((dr, families)) = pending.take() {
            let row_count = grid.rows.saturating_sub(dr) as u32;
            for class in 0..if dr == 0 { 1 } else { 2 } {
                let rows = (0..row_count).filter(|&r| dr == 0 || (r as usize / dr) % 2 == class).collect();
                passes.push(Pass::Rows { dr, families: families.clone(), rows });
            }
        }
    };
    for (f, family) in grid.families.iter().enumerate() {
        if along_columns(family) {
            flush(&mut pending, &mut passes);
            if !passes.iter().any(|p| matches!(p, Pass::Columns { .. })) {
                let families = (0..grid.families.len()).filter(|&g| along_columns(&grid.families[g])).collect();
                passes.push(Pass::Columns { families });
            }
            continue;
        }
        match &mut pending {
            Some((dr, families)) if *dr == family.dr => families.push(f),
            _ => {
                flush(&mut pending, &mut passes);
                pending = Some((family.dr, vec![f]));
            }
        }
    }
    flush(&mut pending, &mut passes);
    passes
}

/// This part's rows of a `Rows` pass.
pub(super) fn part_rows(rows: &[u32], part: usize, parts: usize) -> &[u32] {
    &rows[parallel::piece(rows.len(), part, parts)]
}

/// How the parts of a `Columns` pass split a `columns` × `rows` grid: part p is chunk p mod
/// [`CHUNKS`] of block p / CHUNKS of the rows.
#[derive(Clone, Copy, Debug)]
pub(super) struct Pipeline {
    pub columns: usize,
    pub rows: usize,
    pub parts: usize,
}

impl Pipeline {
    /// Column chunks: [`CHUNKS`] once there are parts for two blocks of them, else one (a
    /// single thread gains nothing from chunks, and pays for shorter rows).
    fn chunks(&self) -> usize {
        if self.parts >= 2 * CHUNKS { CHUNKS } else { 1 }
    }

    /// Blocks of rows (parts beyond blocks × chunks have nothing to do).
    fn blocks(&self) -> usize {
        (self.parts / self.chunks()).max(1)
    }

    /// The rows whose springs `part` projects (empty for a part with nothing to do), and its
    /// columns. Block b holds about the rows that parts b·CHUNKS..(b + 1)·CHUNKS hold in the
    /// other passes.
    pub(super) fn part(&self, part: usize) -> (Range<usize>, Range<usize>) {
        let (chunks, blocks) = (self.chunks(), self.blocks());
        let block = part / chunks;
        if block >= blocks {
            return (0..0, 0..0);
        }
        let units = parallel::piece(self.columns.div_ceil(UNIT), part % chunks, chunks);
        let columns = (units.start * UNIT).min(self.columns)..(units.end * UNIT).min(self.columns);
        (parallel::piece(self.rows, block, blocks), columns)
    }

    /// The part whose chunk `part` goes on from: the same chunk of the block above.
    pub(super) fn after(&self, part: usize) -> Option<usize> {
        let chunks = self.chunks();
        (part >= chunks && part / chunks < self.blocks()).then(|| part - chunks)
    }

    /// The particles `part` touches: its rows and the `reach` rows below them (what their
    /// springs reach), across the whole width.
    pub(super) fn footprint(&self, part: usize, reach: usize) -> Range<usize> {
        let (rows, _) = self.part(part);
        if rows.is_empty() {
            return 0..0;
        }
        (rows.start * self.columns)..((rows.end + reach).min(self.rows) * self.columns)
    }
}

/// The particles that `part` of `parts` of a `Rows` pass touches ([`parallel::phases_local`]):
/// from the first row of its rows to dr rows past the last.
pub(super) fn rows_footprint(grid: &GridFamilies, dr: usize, rows: &[u32], part: usize, parts: usize) -> Range<usize> {
    let rows = part_rows(rows, part, parts);
    let (Some(&first), Some(&last)) = (rows.first(), rows.last()) else { return 0..0 };
    first as usize * grid.columns..(last as usize + dr + 1).min(grid.rows) * grid.columns
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::GridSpec;

    #[test]
    fn a_sweep_projects_every_spring_once_within_its_parts_footprint() {
        for (columns, rows) in [(53, 23), (16, 5), (7, 9)] {
            let cloth = GridSpec { columns, rows, ..GridSpec::default() }.build().unwrap();
            let grid = GridFamilies::detect(&cloth.model).unwrap();
            let passes = passes(&grid);
            assert_eq!(passes.iter().filter(|p| matches!(p, Pass::Columns { .. })).count(), 1);
            for parts in [1, 2, 4, 8, 12] {
                {
                    let mut springs = Vec::new();
                    for pass in &passes {
                        // The particles of each part of the pass; parts that may run at once
                        // never share one.
                        let mut touched: Vec<Vec<usize>> = vec![Vec::new(); parts];
                        for (part, touched) in touched.iter_mut().enumerate() {
                            let mut visit = |f: usize, a: usize, footprint: &Range<usize>| {
                                springs.push((f, a));
                                for i in [a, a + grid.families[f].offset(columns)] {
                                    assert!(footprint.contains(&i), "{pass:?} part {part}: particle {i} outside {footprint:?}");
                                    touched.push(i);
                                }
                            };
                            match pass {
                                Pass::Rows { dr, families, rows } => {
                                    let footprint = rows_footprint(&grid, *dr, rows, part, parts);
                                    for &r in part_rows(rows, part, parts) {
                                        for &f in families {
                                            let (start, len) = grid.families[f].row_span(r as usize, columns);
                                            (start..start + len).for_each(|a| visit(f, a, &footprint));
                                        }
                                    }
                                }
                                Pass::Columns { families } => {
                                    let pipeline = Pipeline { columns, rows: grid.rows, parts };
                                    let footprint = pipeline.footprint(part, 2);
                                    let (part_rows, part_columns) = pipeline.part(part);
                                    for r in part_rows {
                                        for &f in families.iter().filter(|&&f| r + grid.families[f].dr < grid.rows) {
                                            part_columns.clone().for_each(|c| visit(f, r * columns + c, &footprint));
                                        }
                                    }
                                }
                            }
                        }
                        for a in 0..parts {
                            for b in a + 1..parts {
                                let chained = match pass {
                                    Pass::Columns { .. } => {
                                        let pipeline = Pipeline { columns, rows: grid.rows, parts };
                                        // b waits for a along its chain of chunks.
                                        std::iter::successors(pipeline.after(b), |&p| pipeline.after(p)).any(|p| p == a)
                                    }
                                    Pass::Rows { .. } => false,
                                };
                                if !chained {
                                    let shared = touched[a].iter().find(|i| touched[b].contains(i));
                                    assert!(shared.is_none(), "{pass:?}: parts {a} and {b} both touch {shared:?}");
                                }
                            }
                        }
                    }
                    springs.sort();
                    let expected: Vec<(usize, usize)> = grid
                        .families
                        .iter()
                        .enumerate()
                        .flat_map(|(f, family)| (0..columns * rows).filter(move |&a| !family.rest[a].is_nan()).map(move |a| (f, a)))
                        .collect();
                    assert_eq!(springs, expected, "{columns} x {rows}, {parts} parts");
                }
            }
        }
    }

    #[test]
    fn the_pipeline_runs_each_block_after_the_one_above() {
        let pipeline = Pipeline { columns: 40, rows: 30, parts: 8 };
        for part in 0..8 {
            let (rows, columns) = pipeline.part(part);
            match pipeline.after(part) {
                None => assert!(part < CHUNKS && rows.start == 0, "only the first block starts at once"),
                Some(before) => {
                    let (before_rows, before_columns) = pipeline.part(before);
                    assert_eq!(columns, before_columns, "the same chunk");
                    assert_eq!(before_rows.end, rows.start, "part {part} goes on from part {before}");
                }
            }
        }
        // A single thread's parts: one chunk, every block after the one before.
        let single = Pipeline { columns: 40, rows: 30, parts: 4 };
        assert_eq!(single.part(0).1, 0..40);
        assert_eq!(single.after(3), Some(2));
    }
}
