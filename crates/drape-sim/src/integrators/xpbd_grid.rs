//! XPBD's spring sweep specialised to a regular grid, laid out for SIMD.
//!
//! On a grid every spring belongs to a *family* — its kind and its row/column offset
//! (dr, dc): (0, 1), (1, 0), (1, ±1), (0, 2), (2, 0). The springs of one family in one row
//! are independent (along a row, within one column class) and sit at consecutive indices, so
//! with positions stored as struct-of-arrays the projection of a row's run of them is a
//! straight loop over contiguous `f32` slices that the compiler vectorises (4 or 8 springs
//! per instruction). The passes that order the rows and split them between parts are
//! [`super::xpbd_passes`]. The arithmetic per spring is exactly the generic sweep's
//! ([`super::xpbd::constraint_delta`]); only the order of the Gauss-Seidel sweep differs
//! (pass by pass instead of colour by colour), and it is fixed, so results do not depend on
//! the thread count.

use super::xpbd::constraint_delta;
use super::xpbd_passes::{self, Pass, Pipeline};
use crate::grid_families::{GridFamilies, MAX_FAMILIES};
use crate::model::Model;
use crate::soa::{SharedSoa, raw_slice};
use crate::spring::Materials;

/// The grid's springs by family and their XPBD multipliers.
#[derive(Debug, Default)]
pub(super) struct GridSweep {
    grid: GridFamilies,
    /// XPBD multiplier of each family's spring starting at particle a (indexed by a).
    lambda: Vec<Vec<f32>>,
    /// The passes of one sweep.
    passes: Vec<Pass>,
}

impl GridSweep {
    /// The sweep for `model`, or `None` when its springs are not a grid's families.
    pub(super) fn detect(model: &Model) -> Option<GridSweep> {
        let grid = GridFamilies::detect(model)?;
        let lambda = vec![vec![0.0; model.particle_count()]; grid.families.len()];
        let passes = xpbd_passes::passes(&grid);
        Some(GridSweep { grid, lambda, passes })
    }

    /// Passes of one sweep ([`SharedGrid::project`]).
    pub(super) fn pass_count(&self) -> usize {
        self.passes.len()
    }

    /// The particles a part of a pass touches ([`parallel::phases_local`]).
    pub(super) fn pass_footprint(&self, pass: usize, part: usize, parts: usize) -> std::ops::Range<usize> {
        match &self.passes[pass] {
            Pass::Rows { dr, rows, .. } => xpbd_passes::rows_footprint(&self.grid, *dr, rows, part, parts),
            Pass::Columns { families } => {
                let reach = families.iter().map(|&f| self.grid.families[f].dr).max().unwrap_or(0);
                self.pipeline(parts).footprint(part, reach)
            }
        }
    }

    /// The part of the same pass that `part` must wait for ([`parallel::phases_chained`]).
    pub(super) fn pass_after(&self, pass: usize, part: usize, parts: usize) -> Option<usize> {
        match &self.passes[pass] {
            Pass::Rows { .. } => None,
            Pass::Columns { .. } => self.pipeline(parts).after(part),
        }
    }

    /// How `parts` parts split the pass along columns.
    fn pipeline(&self, parts: usize) -> Pipeline {
        Pipeline { columns: self.grid.columns, rows: self.grid.rows, parts }
    }

    /// A view for the parts of a step's phases, which write disjoint rows of the multipliers.
    pub(super) fn shared(&mut self) -> SharedGrid<'_> {
        let mut lambdas = [0usize; MAX_FAMILIES];
        for (address, lambda) in lambdas.iter_mut().zip(self.lambda.iter_mut()) {
            *address = lambda.as_mut_ptr() as usize;
        }
        SharedGrid { grid: &self.grid, passes: &self.passes, lambdas }
    }
}

/// [`GridSweep`] shared by the parts of a step's phases.
pub(super) struct SharedGrid<'a> {
    grid: &'a GridFamilies,
    passes: &'a [Pass],
    /// Each family's λ as an address.
    lambdas: [usize; MAX_FAMILIES],
}

/// What a pass projects with: positions, the substep's start, inverse masses, materials.
#[derive(Clone, Copy)]
pub(super) struct SweepInputs<'a> {
    pub x: SharedSoa,
    pub previous: SharedSoa,
    pub inv_mass: &'a [f32],
    pub materials: &'a Materials,
    /// Substep length, s.
    pub h: f32,
    /// The substep's first sweep: the multipliers are zero, so they are not read (nor cleared
    /// beforehand).
    pub first: bool,
    /// The substep's last sweep: the multipliers are not needed afterwards, so they are not
    /// written (with one sweep per substep they are neither read nor written).
    pub last: bool,
}

impl SharedGrid<'_> {
    /// This part's piece of one pass of a Gauss-Seidel sweep ([`xpbd_passes`]).
    ///
    /// # Safety
    /// Concurrent calls must be distinct parts of one pass (a part of a pass along columns
    /// after the part it goes on from), and nothing else may touch the positions, or write
    /// the substep's start positions, meanwhile.
    pub(super) unsafe fn project(&self, pass: usize, part: usize, parts: usize, inputs: SweepInputs) {
        // SAFETY: the caller's contract.
        crate::simd::wide(
            #[inline(always)]
            || unsafe {
                match (inputs.first, inputs.last) {
                    (true, true) => self.project_as::<true, true>(pass, part, parts, inputs),
                    (true, false) => self.project_as::<true, false>(pass, part, parts, inputs),
                    (false, true) => self.project_as::<false, true>(pass, part, parts, inputs),
                    (false, false) => self.project_as::<false, false>(pass, part, parts, inputs),
                }
            },
        )
    }

    /// [`SharedGrid::project`], compiled for each combination of the substep's `FIRST` sweep
    /// (the multipliers start at zero, not read) and its `LAST` (the multipliers are not
    /// needed afterwards, not written).
    #[inline(always)]
    unsafe fn project_as<const FIRST: bool, const LAST: bool>(&self, pass: usize, part: usize, parts: usize, inputs: SweepInputs) {
        let grid = self.grid;
        let (columns, n) = (grid.columns, inputs.inv_mass.len());
        // SAFETY: no one writes the start positions during a sweep (the caller's contract).
        let previous = unsafe { inputs.previous.read(0, n) };
        let ctx = Context { previous, inv_mass: inputs.inv_mass, columns };
        let h = inputs.h;
        let constants = |f: usize| {
            let family = &grid.families[f];
            let m = inputs.materials.get(family.kind);
            (family, m.stiffness * h * h, m.damping * h, self.lambdas[f] as *mut f32)
        };
        match &self.passes[pass] {
            Pass::Rows { dr, families, rows } => {
                for &r in xpbd_passes::part_rows(rows, part, parts) {
                    let r = r as usize;
                    for &f in families {
                        let (family, k, c, lambda) = constants(f);
                        let rest = &family.rest[..];
                        // SAFETY: the rows' springs of one pass touch pairwise disjoint particles
                        // ([`xpbd_passes`]), each row is in one part, and each spring's λ and rest
                        // are indexed by its own first particle.
                        unsafe {
                            if *dr == 0 {
                                for column_class in 0..2 {
                                    ctx.row_pairs::<FIRST, LAST>(inputs.x, rest, lambda, r, family.dc as usize, column_class, k, c);
                                }
                            } else {
                                let (a0, len) = family.row_span(r, columns);
                                ctx.row_to_row::<FIRST, LAST>(inputs.x, rest, lambda, a0, a0 + family.offset(columns), len, k, c);
                            }
                        }
                    }
                }
            }
            Pass::Columns { families } => {
                let (rows, span) = (Pipeline { columns, rows: grid.rows, parts }).part(part);
                for r in rows {
                    for &f in families {
                        let (family, k, c, lambda) = constants(f);
                        if r + family.dr < grid.rows && !span.is_empty() {
                            let a0 = r * columns + span.start;
                            // SAFETY: the part's columns of its rows and of the rows its springs
                            // reach are its own now: the parts that share them come before it
                            // in its chain or work on other columns, and a spring along a
                            // column touches no other column.
                            unsafe {
                                ctx.row_to_row::<FIRST, LAST>(
                                    inputs.x,
                                    &family.rest,
                                    lambda,
                                    a0,
                                    a0 + family.dr * columns,
                                    span.len(),
                                    k,
                                    c,
                                )
                            };
                        }
                    }
                }
            }
        }
    }
}

/// What every row projection reads.
#[derive(Clone, Copy)]
struct Context<'a> {
    previous: [&'a [f32]; 3],
    inv_mass: &'a [f32],
    columns: usize,
}

/// Mutable rows a (the springs' first particles) and b (their second ones) plus what the
/// projection reads, all of one length.
struct Lanes<'a> {
    a: [&'a mut [f32]; 3],
    b: [&'a mut [f32]; 3],
    previous_a: [&'a [f32]; 3],
    previous_b: [&'a [f32]; 3],
    wa: &'a [f32],
    wb: &'a [f32],
    rest: &'a [f32],
    lambda: &'a mut [f32],
}

impl Context<'_> {
    /// Springs a0 + i – b0 + i for i < m, from one row to a later one: two disjoint
    /// contiguous runs.
    ///
    /// # Safety
    /// No other thread may touch either run of the positions, or the λ of the first.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    unsafe fn row_to_row<const FIRST: bool, const LAST: bool>(
        &self,
        x: SharedSoa,
        rest: &[f32],
        lambda: *mut f32,
        a0: usize,
        b0: usize,
        m: usize,
        k: f32,
        c: f32,
    ) {
        let p = self.previous;
        // SAFETY: a0..a0 + m lies in row r and b0..b0 + m in row r + dr, both in bounds and
        // disjoint; the caller guarantees no one else touches them.
        let lanes = unsafe {
            Lanes {
                a: x.range(a0, m),
                b: x.range(b0, m),
                previous_a: [&p[0][a0..a0 + m], &p[1][a0..a0 + m], &p[2][a0..a0 + m]],
                previous_b: [&p[0][b0..b0 + m], &p[1][b0..b0 + m], &p[2][b0..b0 + m]],
                wa: &self.inv_mass[a0..a0 + m],
                wb: &self.inv_mass[b0..b0 + m],
                rest: &rest[a0..a0 + m],
                lambda: raw_slice(lambda, a0, m),
            }
        };
        project_lanes::<FIRST, LAST>(lanes, k, c);
    }

    /// Springs (r, c) – (r, c + dc) of one row whose ⌊c / dc⌋ has parity `class`: blocks of
    /// 2 dc particles, the first dc joined to the last dc.
    ///
    /// # Safety
    /// No other thread may touch row r of the positions or its λ.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    unsafe fn row_pairs<const FIRST: bool, const LAST: bool>(
        &self,
        x: SharedSoa,
        rest: &[f32],
        lambda: *mut f32,
        r: usize,
        dc: usize,
        class: usize,
        k: f32,
        c: f32,
    ) {
        let cols = self.columns;
        let row = r * cols;
        // SAFETY: row r is in bounds and the caller's alone.
        let ([xs, ys, zs], ls) = unsafe { (x.range(row, cols), raw_slice(lambda, row, cols)) };
        let p = self.previous;
        let span = row..row + cols;
        let (px, py, pz) = (&p[0][span.clone()], &p[1][span.clone()], &p[2][span.clone()]);
        let (w, rest) = (&self.inv_mass[span.clone()], &rest[span]);
        let row = Row { x: [xs, ys, zs], previous: [px, py, pz], w, rest, lambda: ls };
        match dc {
            1 => row.project_pairs::<1, FIRST, LAST>(class, k, c),
            _ => row.project_pairs::<2, FIRST, LAST>(class, k, c),
        }
    }
}

/// One row's arrays, for the springs along it.
struct Row<'a> {
    x: [&'a mut [f32]; 3],
    previous: [&'a [f32]; 3],
    w: &'a [f32],
    rest: &'a [f32],
    lambda: &'a mut [f32],
}

impl Row<'_> {
    /// Springs (c, c + DC) with ⌊c / DC⌋ of parity `class`: blocks of 2 DC particles whose
    /// first DC are joined to their last DC, a fixed interleaving the compiler vectorises.
    #[inline(always)]
    fn project_pairs<const DC: usize, const FIRST: bool, const LAST: bool>(self, class: usize, k: f32, c: f32) {
        let cols = self.rest.len();
        let Row { x: [xs, ys, zs], previous: [px, py, pz], w, rest, lambda } = self;
        let (xs, ys, zs, lambda) = (&mut xs[..cols], &mut ys[..cols], &mut zs[..cols], &mut lambda[..cols]);
        let (px, py, pz, w) = (&px[..cols], &py[..cols], &pz[..cols], &w[..cols]);
        let cols = cols.saturating_sub(DC);
        let mut pair = |i: usize| {
            // SAFETY: every i < cols − DC (both loops below), so i and i + DC are in bounds.
            unsafe {
                let j = i + DC;
                let (xi, yi, zi) = (*xs.get_unchecked(i), *ys.get_unchecked(i), *zs.get_unchecked(i));
                let (xj, yj, zj) = (*xs.get_unchecked(j), *ys.get_unchecked(j), *zs.get_unchecked(j));
                let (wi, wj) = (*w.get_unchecked(i), *w.get_unchecked(j));
                let d = [xj - xi, yj - yi, zj - zi];
                let motion = [
                    xj - *px.get_unchecked(j) - (xi - *px.get_unchecked(i)),
                    yj - *py.get_unchecked(j) - (yi - *py.get_unchecked(i)),
                    zj - *pz.get_unchecked(j) - (zi - *pz.get_unchecked(i)),
                ];
                let l = lambda.get_unchecked_mut(i);
                let start = if FIRST { 0.0 } else { *l };
                let (delta, scale) = constraint_delta(d, motion, *rest.get_unchecked(i), k, c, wi + wj, start);
                if !LAST {
                    *l = start + delta;
                }
                *xs.get_unchecked_mut(i) = xi - d[0] * scale * wi;
                *ys.get_unchecked_mut(i) = yi - d[1] * scale * wi;
                *zs.get_unchecked_mut(i) = zi - d[2] * scale * wi;
                *xs.get_unchecked_mut(j) = xj + d[0] * scale * wj;
                *ys.get_unchecked_mut(j) = yj + d[1] * scale * wj;
                *zs.get_unchecked_mut(j) = zj + d[2] * scale * wj;
            }
        };
        let start = class * DC;
        let blocks = (cols + DC).saturating_sub(start) / (2 * DC);
        for q in 0..blocks {
            for t in 0..DC {
                pair(start + 2 * DC * q + t);
            }
        }
        // A last, partial block.
        let tail = start + 2 * DC * blocks;
        for i in tail..(tail + DC).min(cols) {
            pair(i);
        }
    }
}

/// Projects independent springs a[i] – b[i]: a straight loop the compiler vectorises.
#[inline(always)]
fn project_lanes<const FIRST: bool, const LAST: bool>(l: Lanes, k: f32, c: f32) {
    let m = l.rest.len();
    let Lanes { a: [ax, ay, az], b: [bx, by, bz], previous_a: [pax, pay, paz], previous_b: [pbx, pby, pbz], wa, wb, rest, lambda } = l;
    let (ax, ay, az, bx, by, bz) = (&mut ax[..m], &mut ay[..m], &mut az[..m], &mut bx[..m], &mut by[..m], &mut bz[..m]);
    let (pax, pay, paz, pbx, pby, pbz) = (&pax[..m], &pay[..m], &paz[..m], &pbx[..m], &pby[..m], &pbz[..m]);
    let (wa, wb, lambda) = (&wa[..m], &wb[..m], &mut lambda[..m]);
    for i in 0..m {
        let d = [bx[i] - ax[i], by[i] - ay[i], bz[i] - az[i]];
        let motion = [bx[i] - pbx[i] - (ax[i] - pax[i]), by[i] - pby[i] - (ay[i] - pay[i]), bz[i] - pbz[i] - (az[i] - paz[i])];
        let start = if FIRST { 0.0 } else { lambda[i] };
        let (delta, scale) = constraint_delta(d, motion, rest[i], k, c, wa[i] + wb[i], start);
        if !LAST {
            lambda[i] = start + delta;
        }
        ax[i] -= d[0] * scale * wa[i];
        ay[i] -= d[1] * scale * wa[i];
        az[i] -= d[2] * scale * wa[i];
        bx[i] += d[0] * scale * wb[i];
        by[i] += d[1] * scale * wb[i];
        bz[i] += d[2] * scale * wb[i];
    }
}
