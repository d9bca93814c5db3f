//! Spring-damper forces of a regular grid in struct-of-arrays form.
//!
//! The same forces as [`super::spring_forces`] + [`super::gather_springs`], computed family by
//! family ([`GridFamilies`]): for each row, the forces of the family's springs a → a + offset
//! in one straight, vectorised loop over contiguous `f32` slices, added at once to the row of
//! first particles and subtracted from the row of second ones.
//!
//! The rows are taken in blocks of [`BLOCK_ROWS`], every family of a row before the next row,
//! so that a block's positions, velocities and sums stay in the L1 cache while all its springs
//! are summed. A block's springs reach at most two rows past it (the longest row offset), so
//! the blocks of one colour — even blocks, then odd ones — never touch the same sums: two
//! passes sum every spring once, with no atomics, and the order of the sums is fixed by the
//! blocks alone, so the result does not depend on the thread count.

use glam::Vec3;

use super::spring::spring_force_scale;
use crate::grid_families::{GridFamilies, MAX_FAMILIES};
use crate::model::Model;
use crate::parallel;
use crate::soa::{SharedSoa, Soa};
use crate::spring::Materials;

/// The grid's families, positions and velocities as struct-of-arrays, and the forces.
#[derive(Clone, Debug, Default)]
pub struct GridForces {
    grid: GridFamilies,
    x: Soa,
    v: Soa,
    /// Per family: force on the first particle of the spring starting at a.
    on_first: Vec<Soa>,
    /// Total spring force on each particle.
    sum: Soa,
}

/// Rows per block of the force passes: at least the longest row offset (2), so that a block's
/// springs never reach the next block of its colour.
pub const BLOCK_ROWS: usize = 4;

/// Passes that sum every spring's force once: the even blocks of rows, then the odd ones.
pub const PASSES: usize = 2;

/// The rows of the blocks that `part` of `parts` of `pass` sums (the pass's blocks of
/// [`BLOCK_ROWS`] rows, split into consecutive pieces).
fn pass_rows(rows: usize, pass: usize, part: usize, parts: usize) -> impl Iterator<Item = usize> {
    let in_pass = rows.div_ceil(BLOCK_ROWS).saturating_sub(pass).div_ceil(PASSES);
    parallel::piece(in_pass, part, parts).flat_map(move |j| {
        let start = (PASSES * j + pass) * BLOCK_ROWS;
        start..(start + BLOCK_ROWS).min(rows)
    })
}

impl GridForces {
    /// The force pass for `model`, or `None` when its springs are not a grid's families.
    pub fn detect(model: &Model) -> Option<GridForces> {
        let grid = GridFamilies::detect(model)?;
        let mut zero = Soa::default();
        zero.zero(model.particle_count());
        let on_first = vec![zero.clone(); grid.families.len()];
        Some(GridForces { grid, on_first, sum: zero, ..GridForces::default() })
    }

    /// Computes the total spring force on every particle at positions `x`, velocities `v`.
    pub fn compute(&mut self, model: &Model, x: &[Vec3], v: &[Vec3]) {
        self.x.load(x);
        self.v.load(v);
        self.sum.zero(x.len());
        let (mut xs, mut vs) = (std::mem::take(&mut self.x), std::mem::take(&mut self.v));
        let (sx, sv) = (SharedSoa::new(&mut xs), SharedSoa::new(&mut vs));
        let mut sum = std::mem::take(&mut self.sum);
        let shared = self.shared(&mut sum);
        let parts = parallel::parts_for(model.springs.len());
        let footprint = |pass, part| pass_footprint(shared.grid, pass, part, parts);
        parallel::phases_local(PASSES, parts, footprint, |pass, part| {
            // SAFETY: parts of a pass run on disjoint rows after the earlier parts on theirs; x
            // and v are only read.
            unsafe { shared.add(pass, part, parts, sx, sv, &model.materials) }
        });
        (self.x, self.v, self.sum) = (xs, vs, sum);
    }

    /// Total spring force on particle i (after [`GridForces::compute`]).
    #[inline]
    pub fn on(&self, i: usize) -> Vec3 {
        self.sum.get(i)
    }

    /// The particles a part of a pass touches ([`crate::parallel::phases_local`]).
    pub(crate) fn pass_footprint(&self, pass: usize, part: usize, parts: usize) -> std::ops::Range<usize> {
        pass_footprint(&self.grid, pass, part, parts)
    }

    /// The passes that add every spring's force into `sum` (one vector per particle).
    pub(crate) fn shared(&mut self, sum: &mut Soa) -> SharedForces<'_> {
        let outputs = std::array::from_fn(|f| self.on_first.get_mut(f).map(SharedSoa::new));
        SharedForces { grid: &self.grid, sum: SharedSoa::new(sum), outputs, n: sum.x.len() }
    }
}

/// The particles that `part` of `parts` of `pass` touches: from the first row of its blocks to
/// two rows past the last (what their springs reach).
fn pass_footprint(grid: &GridFamilies, pass: usize, part: usize, parts: usize) -> std::ops::Range<usize> {
    let mut rows = pass_rows(grid.rows, pass, part, parts);
    let Some(first) = rows.next() else { return 0..0 };
    let last = rows.last().unwrap_or(first);
    let reach = grid.groups.iter().map(|(dr, _)| *dr).max().unwrap_or(0);
    first * grid.columns..(last + reach + 1).min(grid.rows) * grid.columns
}

/// [`GridForces`] shared by the parts of a step's phases.
pub(crate) struct SharedForces<'a> {
    grid: &'a GridFamilies,
    /// What the forces are added into.
    sum: SharedSoa,
    /// Each family's own per-spring output.
    outputs: [Option<SharedSoa>; MAX_FAMILIES],
    n: usize,
}

// SAFETY: parts of one pass write disjoint rows (see `SharedForces::add`), so the views may go
// to and be shared between the threads running them.
unsafe impl Send for SharedForces<'_> {}
// SAFETY: as for `Send`.
unsafe impl Sync for SharedForces<'_> {}

impl SharedForces<'_> {
    /// Adds the forces of the springs starting in this part's blocks of one pass to the sums.
    ///
    /// # Safety
    /// Concurrent calls must be distinct parts of one pass; no one may write `x` or `v`, or
    /// touch the sums otherwise, meanwhile.
    pub(crate) unsafe fn add(&self, pass: usize, part: usize, parts: usize, x: SharedSoa, v: SharedSoa, materials: &Materials) {
        let grid = self.grid;
        let columns = grid.columns;
        let sum = self.sum;
        // SAFETY: the caller's contract (x and v are read only).
        let (xs, vs) = unsafe { (x.read(0, self.n), v.read(0, self.n)) };
        // The rows compiled with the CPU's widest vectors ([`crate::simd`]).
        crate::simd::wide(
            #[inline(always)]
            || {
                for r in pass_rows(grid.rows, pass, part, parts) {
                    for (dr, members) in grid.groups.iter().filter(|(dr, _)| r + dr < grid.rows) {
                        for &f in members {
                            let family = &grid.families[f];
                            let m = materials.get(family.kind);
                            let (a0, len) = family.row_span(r, columns);
                            let offset = family.offset(columns);
                            let springs = RowSprings::new(xs, vs, &family.rest[a0..a0 + len], a0, a0 + offset, m.stiffness, m.damping);
                            // SAFETY: row r's span of the family's own output is this part's
                            // alone, and so are the sums of rows r to r + dr: concurrent parts
                            // hold other blocks of this pass's colour, which are a block apart
                            // ([`BLOCK_ROWS`] ≥ dr).
                            unsafe {
                                if *dr > 0 {
                                    // The two runs lie in different rows: one pass forces and sums them.
                                    springs.add_into(sum.range(a0, len), sum.range(a0 + offset, len));
                                } else {
                                    // The runs overlap (b = a + dc): forces first, then one pass
                                    // over the row's sums.
                                    let mut f = self.outputs[f].expect("one output per family").range(a0, len);
                                    springs.write(&mut f);
                                    add_along_row(sum.range(a0, len + offset), &f, offset);
                                }
                            }
                        }
                    }
                }
            },
        );
    }
}

/// Adds to a row's sums the forces `f` of its springs (p, p + dc) on their first particles and
/// subtracts them from their second ones: sum[p] = sum[p] + f[p] − f[p − dc] (those that
/// exist), in that order, in one pass that the compiler vectorises (f is only read).
#[inline(always)]
fn add_along_row(sum: [&mut [f32]; 3], f: &[&mut [f32]; 3], dc: usize) {
    for (s, f) in sum.into_iter().zip(f) {
        let len = f.len();
        let (s, f) = (&mut s[..len + dc], &f[..len]);
        for p in 0..dc.min(len) {
            s[p] += f[p];
        }
        for p in dc..len {
            s[p] = (s[p] + f[p]) - f[p - dc];
        }
        for p in len.max(dc)..len + dc {
            s[p] -= f[p - dc];
        }
    }
}

/// The springs a0 + i → b0 + i, i < len, of one row: what their forces are computed from.
struct RowSprings<'a> {
    a: [&'a [f32]; 3],
    b: [&'a [f32]; 3],
    va: [&'a [f32]; 3],
    vb: [&'a [f32]; 3],
    rest: &'a [f32],
    ks: f32,
    kd: f32,
}

impl<'a> RowSprings<'a> {
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn new(x: [&'a [f32]; 3], v: [&'a [f32]; 3], rest: &'a [f32], a0: usize, b0: usize, ks: f32, kd: f32) -> Self {
        let len = rest.len();
        let run = |s: [&'a [f32]; 3], start: usize| s.map(|c| &c[start..start + len]);
        RowSprings { a: run(x, a0), b: run(x, b0), va: run(v, a0), vb: run(v, b0), rest, ks, kd }
    }

    /// Force of spring i on its first particle ([`spring_force_scale`]).
    #[inline(always)]
    fn force(&self, i: usize) -> [f32; 3] {
        let d = [self.b[0][i] - self.a[0][i], self.b[1][i] - self.a[1][i], self.b[2][i] - self.a[2][i]];
        let dv = [self.vb[0][i] - self.va[0][i], self.vb[1][i] - self.va[1][i], self.vb[2][i] - self.va[2][i]];
        let t = spring_force_scale(d, dv, self.rest[i], self.ks, self.kd);
        [d[0] * t, d[1] * t, d[2] * t]
    }

    /// Writes each spring's force on its first particle into `f`.
    #[inline(always)]
    fn write(&self, f: &mut [&mut [f32]; 3]) {
        let len = self.rest.len();
        let [fx, fy, fz] = f;
        let (fx, fy, fz) = (&mut fx[..len], &mut fy[..len], &mut fz[..len]);
        for i in 0..len {
            [fx[i], fy[i], fz[i]] = self.force(i);
        }
    }

    /// Adds each spring's force to its first particle's sum and subtracts it from its second's
    /// (the two runs must not overlap).
    #[inline(always)]
    fn add_into(&self, [ax, ay, az]: [&mut [f32]; 3], [bx, by, bz]: [&mut [f32]; 3]) {
        let len = self.rest.len();
        let (ax, ay, az, bx, by, bz) = (&mut ax[..len], &mut ay[..len], &mut az[..len], &mut bx[..len], &mut by[..len], &mut bz[..len]);
        for i in 0..len {
            let f = self.force(i);
            ax[i] += f[0];
            ay[i] += f[1];
            az[i] += f[2];
            bx[i] -= f[0];
            by[i] -= f[1];
            bz[i] -= f[2];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::GridSpec;
    use crate::forces::{gather_springs, spring_forces};

    #[test]
    fn blocks_cover_every_row_once_and_parts_of_a_pass_never_meet() {
        let cloth = GridSpec { columns: 5, rows: 23, ..GridSpec::default() }.build().unwrap();
        let grid = GridFamilies::detect(&cloth.model).unwrap();
        for parts in 1..=7 {
            let mut rows: Vec<usize> =
                (0..PASSES).flat_map(|pass| (0..parts).flat_map(move |part| pass_rows(23, pass, part, parts))).collect();
            rows.sort();
            assert_eq!(rows, (0..23).collect::<Vec<_>>(), "{parts} parts");
            for pass in 0..PASSES {
                let footprints: Vec<_> = (0..parts).map(|part| pass_footprint(&grid, pass, part, parts)).collect();
                for (part, f) in footprints.iter().enumerate() {
                    // Every spring starting in the part's rows reaches at most two rows on.
                    for r in pass_rows(23, pass, part, parts) {
                        assert!(f.start <= r * 5 && (r + 3).min(23) * 5 <= f.end, "{parts} parts, pass {pass}, row {r}: {f:?}");
                    }
                    for g in &footprints[part + 1..] {
                        assert!(f.end <= g.start || g.is_empty(), "{parts} parts, pass {pass}: {f:?} meets {g:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn grid_pass_gives_the_generic_forces() {
        let mut cloth = GridSpec { columns: 9, rows: 7, ..GridSpec::default() }.build().unwrap();
        cloth.model.materials.shear.damping = 0.7;
        // A deterministic wobble of every position and velocity.
        let wobble = |i: usize, k: f32| ((i as f32 * 12.9898 + k).sin() * 43758.545).fract() - 0.5;
        let x: Vec<Vec3> = cloth
            .positions
            .iter()
            .enumerate()
            .map(|(i, p)| *p + 0.02 * Vec3::new(wobble(i, 1.0), wobble(i, 2.0), wobble(i, 3.0)))
            .collect();
        let v: Vec<Vec3> = (0..x.len()).map(|i| Vec3::new(wobble(i, 4.0), wobble(i, 5.0), wobble(i, 6.0))).collect();
        let mut grid = GridForces::detect(&cloth.model).unwrap();
        grid.compute(&cloth.model, &x, &v);
        let mut per_spring = vec![Vec3::ZERO; cloth.model.springs.len()];
        spring_forces(&cloth.model, &x, &v, &mut per_spring);
        for i in 0..x.len() {
            let generic = gather_springs(&cloth.model, &per_spring, i);
            assert!((grid.on(i) - generic).length() <= 1e-4 * generic.length().max(1.0), "particle {i}: {} vs {generic}", grid.on(i));
        }
    }
}
