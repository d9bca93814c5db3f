//! XPBD's spring sweep specialised to a regular grid, laid out for SIMD.
//!
//! On a grid every spring belongs to a *family* — its kind and its row/column offset
//! (dr, dc): (0, 1), (1, 0), (1, ±1), (0, 2), (2, 0) — and a family splits into two classes
//! whose springs share no particle: rows with ⌊r / dr⌋ even or odd for dr > 0, columns with
//! ⌊c / dc⌋ even or odd along a row for dr = 0. Within a class the springs of one row are
//! independent and sit at consecutive indices, so with positions stored as struct-of-arrays
//! the projection of a whole row is a straight loop over contiguous `f32` slices that the
//! compiler vectorises (4 or 8 springs per instruction), and rows of a class run in
//! parallel. The arithmetic per spring is exactly the generic sweep's
//! ([`super::xpbd::constraint_delta`]); only the order of the Gauss-Seidel sweep differs
//! (class by class instead of colour by colour), and it is fixed, so results do not depend
//! on the thread count.

use glam::Vec3;
use rayon::prelude::*;

use super::xpbd::constraint_delta;
use crate::model::{Model, Topology};
use crate::spring::{Materials, SpringKind};

/// Fewest springs in a class before its rows are projected in parallel.
const PARALLEL_CLASS: usize = 4096;

/// The grid's springs by family, positions as struct-of-arrays, and XPBD multipliers.
#[derive(Debug, Default)]
pub(super) struct GridSweep {
    columns: usize,
    rows: usize,
    families: Vec<Family>,
    x: Soa,
    previous: Soa,
    inv_mass: Vec<f32>,
}

/// One spring family: springs (r, c) – (r + dr, c + dc) for every r, c where both exist.
#[derive(Debug)]
struct Family {
    kind: SpringKind,
    dr: usize,
    dc: isize,
    /// Rest length of the spring starting at particle a (indexed by a).
    rest: Vec<f32>,
    /// XPBD multiplier of the spring starting at particle a.
    lambda: Vec<f32>,
}

/// Positions as three `f32` arrays.
#[derive(Debug, Default)]
struct Soa {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl Soa {
    fn load(&mut self, v: &[Vec3]) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.x.extend(v.iter().map(|p| p.x));
        self.y.extend(v.iter().map(|p| p.y));
        self.z.extend(v.iter().map(|p| p.z));
    }

    fn store(&self, v: &mut [Vec3]) {
        for (i, p) in v.iter_mut().enumerate() {
            *p = Vec3::new(self.x[i], self.y[i], self.z[i]);
        }
    }
}

impl GridSweep {
    /// The grid layout of `model`'s springs, or `None` when they are not exactly the grid
    /// families (a mesh, a rope, or springs added by hand): then the generic sweep runs.
    pub(super) fn detect(model: &Model) -> Option<GridSweep> {
        let Topology::Grid { columns, rows } = model.topology else { return None };
        let n = columns * rows;
        if model.particle_count() != n {
            return None;
        }
        let mut families: Vec<Family> = Vec::new();
        let mut counts: Vec<usize> = Vec::new();
        for s in &model.springs {
            let (a, b) = (s.a.min(s.b) as usize, s.a.max(s.b) as usize);
            let (ra, ca, rb, cb) = (a / columns, a % columns, b / columns, b % columns);
            let (dr, dc) = (rb - ra, cb as isize - ca as isize);
            if !matches!((dr, dc), (0, 1) | (0, 2) | (1, 0) | (2, 0) | (1, 1) | (1, -1)) {
                return None;
            }
            let f = match families.iter().position(|f| f.kind == s.kind && f.dr == dr && f.dc == dc) {
                Some(f) => f,
                None => {
                    families.push(Family { kind: s.kind, dr, dc, rest: vec![f32::NAN; n], lambda: vec![0.0; n] });
                    counts.push(0);
                    families.len() - 1
                }
            };
            if !families[f].rest[a].is_nan() {
                return None; // a duplicate spring
            }
            families[f].rest[a] = s.rest;
            counts[f] += 1;
        }
        let complete = families.iter().zip(&counts).all(|(f, &count)| count == (rows - f.dr.min(rows)) * (columns - f.dc.unsigned_abs()));
        complete.then_some(GridSweep { columns, rows, families, ..GridSweep::default() })
    }

    /// Starts a substep: copies positions and the substep's start positions in, clears λ.
    pub(super) fn begin(&mut self, model: &Model, x: &[Vec3], previous: &[Vec3]) {
        self.x.load(x);
        self.previous.load(previous);
        self.inv_mass.clear();
        self.inv_mass.extend_from_slice(&model.inv_mass);
        for f in &mut self.families {
            f.lambda.fill(0.0);
        }
    }

    /// Writes the projected positions back.
    pub(super) fn end(&self, x: &mut [Vec3]) {
        self.x.store(x);
    }

    /// Reloads positions changed outside the sweep (by the grab or the tethers).
    pub(super) fn reload(&mut self, x: &[Vec3]) {
        self.x.load(x);
    }

    /// One Gauss-Seidel sweep over every spring, family by family, class by class.
    pub(super) fn sweep(&mut self, materials: &Materials, h: f32) {
        let (columns, rows) = (self.columns, self.rows);
        let x = Shared { x: self.x.x.as_mut_ptr(), y: self.x.y.as_mut_ptr(), z: self.x.z.as_mut_ptr() };
        let ctx = Context { previous: &self.previous, inv_mass: &self.inv_mass, columns };
        for family in &mut self.families {
            let m = materials.get(family.kind);
            let (k, c) = (m.stiffness * h * h, m.damping * h);
            let lambda = family.lambda.as_mut_ptr() as usize;
            let (dr, dc, rest) = (family.dr, family.dc, &family.rest[..]);
            for class in 0..2 {
                // Rows holding this class's springs, and about how many springs it has.
                let row_count = rows - dr.min(rows);
                let in_class = move |r: &usize| dr == 0 || (r / dr) % 2 == class;
                let springs = if dr == 0 { rows * columns / 2 } else { row_count * columns / 2 };
                let run = |r: usize| {
                    let lambda = lambda as *mut f32;
                    // SAFETY: within a class, the rows' springs touch pairwise disjoint
                    // particles (see the module documentation), and each spring's λ and rest
                    // are indexed by its own first particle.
                    unsafe {
                        if dr == 0 {
                            ctx.row_pairs(x, rest, lambda, r, dc as usize, class, k, c);
                        } else {
                            ctx.row_to_row(x, rest, lambda, r, dr, dc, k, c);
                        }
                    }
                };
                if springs < PARALLEL_CLASS {
                    (0..row_count).filter(in_class).for_each(run);
                } else {
                    (0..row_count).into_par_iter().with_min_len(8).filter(in_class).for_each(run);
                }
            }
        }
    }
}

/// Raw pointers to the position arrays, shared by the tasks of one class.
#[derive(Clone, Copy)]
struct Shared {
    x: *mut f32,
    y: *mut f32,
    z: *mut f32,
}
// SAFETY: tasks of one class write disjoint particles (module documentation).
unsafe impl Send for Shared {}
unsafe impl Sync for Shared {}

/// What every row projection reads.
#[derive(Clone, Copy)]
struct Context<'a> {
    previous: &'a Soa,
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
    /// Springs from row r to row r + dr (dr > 0): two disjoint contiguous runs.
    ///
    /// # Safety
    /// No other thread may touch rows r and r + dr of the positions, or the λ of row r.
    #[allow(clippy::too_many_arguments)]
    unsafe fn row_to_row(&self, x: Shared, rest: &[f32], lambda: *mut f32, r: usize, dr: usize, dc: isize, k: f32, c: f32) {
        let cols = self.columns;
        let (c0, c1) = if dc < 0 { (dc.unsigned_abs(), cols) } else { (0, cols - dc as usize) };
        let a0 = r * cols + c0;
        let b0 = ((r + dr) * cols + c0) as isize + dc;
        let (m, b0) = (c1 - c0, b0 as usize);
        let p = self.previous;
        // SAFETY: a0..a0 + m lies in row r and b0..b0 + m in row r + dr, both in bounds and
        // disjoint; the caller guarantees no one else touches them.
        let lanes = unsafe {
            Lanes {
                a: [slice(x.x, a0, m), slice(x.y, a0, m), slice(x.z, a0, m)],
                b: [slice(x.x, b0, m), slice(x.y, b0, m), slice(x.z, b0, m)],
                previous_a: [&p.x[a0..a0 + m], &p.y[a0..a0 + m], &p.z[a0..a0 + m]],
                previous_b: [&p.x[b0..b0 + m], &p.y[b0..b0 + m], &p.z[b0..b0 + m]],
                wa: &self.inv_mass[a0..a0 + m],
                wb: &self.inv_mass[b0..b0 + m],
                rest: &rest[a0..a0 + m],
                lambda: slice(lambda, a0, m),
            }
        };
        project_lanes(lanes, k, c);
    }

    /// Springs (r, c) – (r, c + dc) of one row whose ⌊c / dc⌋ has parity `class`: blocks of
    /// 2 dc particles, the first dc joined to the last dc.
    ///
    /// # Safety
    /// No other thread may touch row r of the positions or its λ.
    #[allow(clippy::too_many_arguments)]
    unsafe fn row_pairs(&self, x: Shared, rest: &[f32], lambda: *mut f32, r: usize, dc: usize, class: usize, k: f32, c: f32) {
        let cols = self.columns;
        let row = r * cols;
        // SAFETY: row r is in bounds and the caller's alone.
        let (xs, ys, zs, ls) = unsafe { (slice(x.x, row, cols), slice(x.y, row, cols), slice(x.z, row, cols), slice(lambda, row, cols)) };
        let p = self.previous;
        let span = row..row + cols;
        let (px, py, pz) = (&p.x[span.clone()], &p.y[span.clone()], &p.z[span.clone()]);
        let (w, rest) = (&self.inv_mass[span.clone()], &rest[span]);
        let row = Row { x: [xs, ys, zs], previous: [px, py, pz], w, rest, lambda: ls };
        match dc {
            1 => row.project_pairs::<1>(class, k, c),
            _ => row.project_pairs::<2>(class, k, c),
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
    fn project_pairs<const DC: usize>(self, class: usize, k: f32, c: f32) {
        let cols = self.rest.len();
        let Row { x: [xs, ys, zs], previous: [px, py, pz], w, rest, lambda } = self;
        let (xs, ys, zs, lambda) = (&mut xs[..cols], &mut ys[..cols], &mut zs[..cols], &mut lambda[..cols]);
        let (px, py, pz, w) = (&px[..cols], &py[..cols], &pz[..cols], &w[..cols]);
        let cols = cols.saturating_sub(DC);
        // SAFETY (both loops): every i < cols − DC, so i and i + DC are in bounds.
        let mut pair = |i: usize| unsafe {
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
            let (delta, scale) = constraint_delta(d, motion, *rest.get_unchecked(i), k, c, wi + wj, *l);
            *l += delta;
            *xs.get_unchecked_mut(i) = xi - d[0] * scale * wi;
            *ys.get_unchecked_mut(i) = yi - d[1] * scale * wi;
            *zs.get_unchecked_mut(i) = zi - d[2] * scale * wi;
            *xs.get_unchecked_mut(j) = xj + d[0] * scale * wj;
            *ys.get_unchecked_mut(j) = yj + d[1] * scale * wj;
            *zs.get_unchecked_mut(j) = zj + d[2] * scale * wj;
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

/// # Safety
/// `ptr[start..start + len]` must be in bounds and not aliased for the slice's lifetime.
unsafe fn slice<'a>(ptr: *mut f32, start: usize, len: usize) -> &'a mut [f32] {
    unsafe { std::slice::from_raw_parts_mut(ptr.add(start), len) }
}

/// Projects independent springs a[i] – b[i]: a straight loop the compiler vectorises.
fn project_lanes(l: Lanes, k: f32, c: f32) {
    let m = l.rest.len();
    let Lanes { a: [ax, ay, az], b: [bx, by, bz], previous_a: [pax, pay, paz], previous_b: [pbx, pby, pbz], wa, wb, rest, lambda } = l;
    let (ax, ay, az, bx, by, bz) = (&mut ax[..m], &mut ay[..m], &mut az[..m], &mut bx[..m], &mut by[..m], &mut bz[..m]);
    let (pax, pay, paz, pbx, pby, pbz) = (&pax[..m], &pay[..m], &paz[..m], &pbx[..m], &pby[..m], &pbz[..m]);
    let (wa, wb, lambda) = (&wa[..m], &wb[..m], &mut lambda[..m]);
    for i in 0..m {
        let d = [bx[i] - ax[i], by[i] - ay[i], bz[i] - az[i]];
        let motion = [bx[i] - pbx[i] - (ax[i] - pax[i]), by[i] - pby[i] - (ay[i] - pay[i]), bz[i] - pbz[i] - (az[i] - paz[i])];
        let (delta, scale) = constraint_delta(d, motion, rest[i], k, c, wa[i] + wb[i], lambda[i]);
        lambda[i] += delta;
        ax[i] -= d[0] * scale * wa[i];
        ay[i] -= d[1] * scale * wa[i];
        az[i] -= d[2] * scale * wa[i];
        bx[i] += d[0] * scale * wb[i];
        by[i] += d[1] * scale * wb[i];
        bz[i] += d[2] * scale * wb[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::{GridSpec, MeshSpec};

    #[test]
    fn grids_are_detected_and_meshes_are_not() {
        let grid = GridSpec { columns: 7, rows: 5, ..GridSpec::default() }.build().unwrap();
        let sweep = GridSweep::detect(&grid.model).expect("a grid's springs form the six families");
        assert_eq!(sweep.families.len(), 6);
        let mesh = MeshSpec { positions: grid.positions.clone(), triangles: grid.model.triangles.clone(), uv: Vec::new(), mass: 1.0 };
        assert!(GridSweep::detect(&mesh.build().unwrap().model).is_none());
        let mut missing = grid.model.clone();
        missing.springs.pop();
        assert!(GridSweep::detect(&missing).is_none(), "an incomplete family falls back to the generic sweep");
    }
}
