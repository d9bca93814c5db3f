//! Aerodynamic drag on a regular grid's triangles, as struct-of-arrays: for XPBD's substeps
//! (the force) and the implicit methods' systems (the force and its damping block).
//!
//! The same drag as [`super::drag_share`] summed by [`super::gather_triangles`], without the
//! arrays of vectors and the incidence lists: a row of quads is one straight loop whose
//! corners are contiguous runs of two rows of particles ([`SharedGridDrag::quads`]), each
//! quad's two triangles (alternating diagonals, as the grid builder makes them) into padded
//! per-quad arrays of K terms ([`Terms`]); then each particle gathers its share from its four
//! quads by index arithmetic ([`SharedGridDrag::gather`]). Each triangle's terms are computed
//! by the same formulas in the same order as the per-triangle pass; only the order of the
//! four-to-eight shares each particle sums differs (a rounding of the sum).

use std::ops::Range;

use glam::Vec3;
use rayon::prelude::*;

use super::drag::{drag_damping, drag_force, relative_air};
use crate::environment::Air;
use crate::model::{Model, Topology};
use crate::parallel;
use crate::soa::{SharedSoa, Soa, select};
use crate::solver::diagonal::PARALLEL_PARTICLES;

/// What each triangle gives each of its corners, K numbers: a third of its drag (K = 3,
/// [`FORCE`]), then a third of its damping block c n nᵀ (xx, yy, zz, xy, xz, yz; K = 9,
/// [`FORCE_AND_DAMPING`]; c and n of [`super::drag::triangle_drag_damping`]).
pub type Terms<const K: usize> = [f32; K];

/// The force alone.
pub const FORCE: usize = 3;

/// The force and the damping block.
pub const FORCE_AND_DAMPING: usize = 9;

/// A grid cloth's per-quad drag buffers.
#[derive(Clone, Debug)]
pub struct GridDrag<const K: usize> {
    columns: usize,
    rows: usize,
    /// The terms of each quad's first and second triangle (the grid builder's order), for
    /// (rows + 1) × (columns + 1) quads: quad (r, c) at (r + 1)(columns + 1) + c + 1, a ring of
    /// quads outside the cloth left at zero, so that every particle has four.
    first: [Vec<f32>; K],
    second: [Vec<f32>; K],
}

/// Raw views of a [`GridDrag`] for the parts of a step's phases.
#[derive(Clone, Copy)]
pub struct SharedGridDrag<const K: usize> {
    columns: usize,
    rows: usize,
    first: [*mut f32; K],
    second: [*mut f32; K],
}

// SAFETY: the arrays are only touched through `quads` and `gather`, whose callers guarantee
// that parts writing quad rows run apart from parts reading them.
unsafe impl<const K: usize> Send for SharedGridDrag<K> {}
// SAFETY: as for `Send`.
unsafe impl<const K: usize> Sync for SharedGridDrag<K> {}

/// A pointer to write a per-particle array from parallel tasks through.
#[derive(Clone, Copy)]
struct SharedOut(*mut f32);

// SAFETY: the tasks write disjoint ranges of the array (`GridDrag::per_particle`).
unsafe impl Send for SharedOut {}
// SAFETY: as for `Send`.
unsafe impl Sync for SharedOut {}

impl<const K: usize> GridDrag<K> {
    /// The buffers for `model`, or `None` unless it is a grid whose triangles are the grid
    /// builder's, in its order.
    pub fn detect(model: &Model) -> Option<Self> {
        let Topology::Grid { columns, rows } = model.topology else { return None };
        if columns < 2 || rows < 2 || model.triangles != crate::build::grid::triangles(columns, rows) {
            return None;
        }
        let zero = || std::array::from_fn(|_| vec![0.0; (rows + 1) * (columns + 1)]);
        Some(GridDrag { columns, rows, first: zero(), second: zero() })
    }

    /// Raw views for the phases of one step.
    pub fn shared(&mut self) -> SharedGridDrag<K> {
        let pointers = |arrays: &mut [Vec<f32>; K]| arrays.each_mut().map(|a| a.as_mut_ptr());
        SharedGridDrag { columns: self.columns, rows: self.rows, first: pointers(&mut self.first), second: pointers(&mut self.second) }
    }

    /// The particles whose positions and velocities `part` of `parts` of
    /// [`SharedGridDrag::quads`] reads: the rows of its quads' corners.
    pub fn footprint(&self, part: usize, parts: usize) -> Range<usize> {
        let rows = quad_rows(self.rows, part, parts);
        if rows.is_empty() { 0..0 } else { rows.start * self.columns..(rows.end + 1) * self.columns }
    }

    /// Each particle's terms at positions `x` and velocities `v` in air moving at `wind`,
    /// into `out` (K arrays of one number per particle): both passes, each in parallel from
    /// [`PARALLEL_PARTICLES`] particles on (as the implicit solver's own passes).
    pub fn per_particle(&mut self, x: &mut Soa, v: &mut Soa, wind: Vec3, air: Air, out: &mut [Vec<f32>; K]) {
        let n = self.columns * self.rows;
        for o in out.iter_mut() {
            o.resize(n, 0.0);
        }
        let shared = self.shared();
        let parallel = n >= PARALLEL_PARTICLES;
        // In parallel, the parts of any parallel pass (four per thread).
        let parts = if parallel { parallel::parts_for(parallel::PARALLEL_MIN_ITEMS) } else { 1 };
        let (xs, vs) = (SharedSoa::new(x), SharedSoa::new(v));
        // SAFETY: x and v are only read; the parts write disjoint rows of quads.
        let quads = |part: usize| unsafe { shared.quads(xs, vs, wind, air, part, parts) };
        let outs: [SharedOut; K] = out.each_mut().map(|o| SharedOut(o.as_mut_ptr()));
        let gather = |k: usize| {
            let (start, len) = (k * parallel::RUN, parallel::RUN.min(n - k * parallel::RUN));
            // SAFETY: the runs are disjoint ranges of the particles, in bounds.
            let slices = outs.map(|o| unsafe { std::slice::from_raw_parts_mut(o.0.add(start), len) });
            // SAFETY: every quad was written before, and nothing writes them now.
            unsafe { shared.gather(start, slices) };
        };
        let runs = n.div_ceil(parallel::RUN);
        if parallel {
            (0..parts).into_par_iter().for_each(quads);
            (0..runs).into_par_iter().for_each(gather);
        } else {
            (0..parts).for_each(quads);
            (0..runs).for_each(gather);
        }
    }
}

/// The rows of quads that `part` of `parts` computes, of a grid of `rows` rows of particles.
fn quad_rows(rows: usize, part: usize, parts: usize) -> Range<usize> {
    parallel::piece(rows - 1, part, parts)
}

impl<const K: usize> SharedGridDrag<K> {
    /// The terms of both triangles of every quad in `part`'s rows of quads, at positions `x`
    /// and velocities `v`, in air moving at `wind`.
    ///
    /// # Safety
    /// No one writes `x` or `v` in [`GridDrag::footprint`] meanwhile, and no one touches this
    /// part's rows of quads (their padded rows r + 1).
    pub unsafe fn quads(&self, x: SharedSoa, v: SharedSoa, wind: Vec3, air: Air, part: usize, parts: usize) {
        let (columns, width) = (self.columns, self.columns + 1);
        for r in quad_rows(self.rows, part, parts) {
            let quads = (r + 1) * width + 1;
            // SAFETY: the caller's contract: rows r and r + 1 of the particles are read only;
            // the padded row r + 1 of the quads, columns 1..columns, is this part's.
            let (xa, xb, va, vb, first, second) = unsafe {
                (
                    x.read(r * columns, columns),
                    x.read((r + 1) * columns, columns),
                    v.read(r * columns, columns),
                    v.read((r + 1) * columns, columns),
                    self.first.map(|p| crate::soa::raw_slice(p, quads, columns - 1)),
                    self.second.map(|p| crate::soa::raw_slice(p, quads, columns - 1)),
                )
            };
            crate::simd::wide(
                #[inline(always)]
                || quad_row(r, [xa, xb], [va, vb], wind, air, first, second),
            );
        }
    }

    /// The terms of particles `start..start + out[0].len()` (each its share of every triangle
    /// it is a corner of), into `out`'s K arrays.
    ///
    /// # Safety
    /// No one writes the rows of quads around these particles meanwhile.
    #[inline(always)]
    pub unsafe fn gather(&self, start: usize, mut out: [&mut [f32]; K]) {
        let (columns, width) = (self.columns, self.columns + 1);
        let end = start + out[0].len();
        let mut i = start;
        while i < end {
            let (r, c0) = (i / columns, i % columns);
            let len = (columns - c0).min(end - i);
            // Quads (r, c), (r, c − 1), (r − 1, c), (r − 1, c − 1) of particle (r, c), padded.
            let below = (r + 1) * width + c0 + 1;
            let above = below - width;
            for (k, out) in out.iter_mut().enumerate() {
                let row = |p: *mut f32, at: usize| {
                    // SAFETY: the caller's contract; padded rows r and r + 1, columns c0..c0 + len + 1.
                    unsafe { std::slice::from_raw_parts(p.add(at - 1) as *const f32, len + 1) }
                };
                let (first, second) =
                    ([row(self.first[k], above), row(self.first[k], below)], [row(self.second[k], above), row(self.second[k], below)]);
                let out = &mut out[i - start..i - start + len];
                crate::simd::wide(
                    #[inline(always)]
                    || gather_row(r + c0, first, second, out),
                );
            }
            i += len;
        }
    }
}

/// One row of quads: quad c has corners p00 = a[c], p01 = a[c + 1], p10 = b[c], p11 = b[c + 1]
/// (a, b the rows r and r + 1) and triangles (p00, p10, p11), (p00, p11, p01) where r + c is
/// even, (p00, p10, p01), (p01, p10, p11) where it is odd.
#[inline(always)]
fn quad_row<const K: usize>(
    r: usize,
    x: [[&[f32]; 3]; 2],
    v: [[&[f32]; 3]; 2],
    wind: Vec3,
    air: Air,
    first: [&mut [f32]; K],
    second: [&mut [f32]; K],
) {
    let n = first[0].len();
    let (first, second) = (first.map(|s| &mut s[..n]), second.map(|s| &mut s[..n]));
    let (x, v) = (x.map(|row| row.map(|s| &s[..n + 1])), v.map(|row| row.map(|s| &s[..n + 1])));
    for c in 0..n {
        let even = (r + c) & 1 == 0;
        let ((x0, x1), (v0, v1)) = (quad_corners(x, c, even), quad_corners(v, c, even));
        let (a, b) = (terms::<K>(x0, v0, wind, air), terms::<K>(x1, v1, wind, air));
        for k in 0..K {
            (first[k][c], second[k][c]) = (a[k], b[k]);
        }
    }
}

/// The corners of quad `c`'s two triangles (see [`quad_row`]) in the rows `s` of a vector field.
#[inline(always)]
fn quad_corners(s: [[&[f32]; 3]; 2], c: usize, even: bool) -> ([Vec3; 3], [Vec3; 3]) {
    let (p00, p01, p10, p11) = (at(s[0], c), at(s[0], c + 1), at(s[1], c), at(s[1], c + 1));
    ([p00, p10, pick(even, p11, p01)], [pick(even, p00, p01), pick(even, p11, p10), pick(even, p01, p11)])
}

/// Vector `i` of three component slices.
#[inline(always)]
fn at(s: [&[f32]; 3], i: usize) -> Vec3 {
    Vec3::new(s[0][i], s[1][i], s[2][i])
}

/// `if c { a } else { b }` for vectors, without a branch.
#[inline(always)]
fn pick(c: bool, a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(select(c, a.x, b.x), select(c, a.y, b.y), select(c, a.z, b.z))
}

/// One triangle's [`Terms`] for each corner ([`super::drag::triangle_drag_terms`], the same
/// operations in the same order, without its branch: a degenerate triangle's normal is 0 and
/// so are its drag and its block).
#[inline(always)]
fn terms<const K: usize>(x: [Vec3; 3], v: [Vec3; 3], wind: Vec3, air: Air) -> Terms<K> {
    let cross = (x[1] - x[0]).cross(x[2] - x[0]);
    let twice_area = cross.length();
    let n = cross / select(twice_area > 0.0, twice_area, 1.0);
    let u = relative_air(v, wind);
    let f = drag_force(n, twice_area, u, air) / 3.0;
    let mut terms = [0.0; K];
    terms[..3].copy_from_slice(&f.to_array()[..3.min(K)]);
    if K == FORCE_AND_DAMPING {
        let c = drag_damping(twice_area, u, air) / 3.0;
        let block = [n.x * n.x, n.y * n.y, n.z * n.z, n.x * n.y, n.x * n.z, n.y * n.z].map(|e| c * e);
        terms[3..].copy_from_slice(&block[..K - 3]);
    }
    terms
}

/// One term of a run of particles (r, c0 + k) of one row: `first` and `second` hold the
/// padded quad rows above and below, from column c0 − 1 (`parity` = r + c0). A particle where
/// r + c is even is a corner of both triangles of each of its four quads; one where it is odd,
/// of the triangle of each quad that does not cut its corner.
#[inline(always)]
fn gather_row(parity: usize, first: [&[f32]; 2], second: [&[f32]; 2], out: &mut [f32]) {
    let n = out.len();
    let ([a0, b0], [a1, b1]) = (first.map(|s| &s[..n + 1]), second.map(|s| &s[..n + 1]));
    for k in 0..n {
        let even = (parity + k) & 1 == 0;
        let both = |one: f32, other: f32| one + select(even, other, 0.0);
        // Quad (r, c): first; (r, c − 1): second; (r − 1, c): first; (r − 1, c − 1): second.
        out[k] = both(b0[k + 1], b1[k + 1]) + both(b1[k], b0[k]) + both(a0[k + 1], a1[k + 1]) + both(a1[k], a0[k]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::GridSpec;
    use crate::forces::drag::triangle_drag_terms;

    /// The gathered terms — the force and the damping block — equal the per-triangle pass's
    /// summed through the incidence lists, within the rounding of a sum of at most eight
    /// shares (the shares themselves are the same bits), on grids of several shapes bent out
    /// of their plane (on a flat one the block's off-diagonal terms are all zero, and a block
    /// with two of them swapped passed), gathered in pieces that start and end inside rows.
    #[test]
    fn grid_drag_equals_the_per_triangle_drag() {
        // Under Miri (`scripts/unsafe-checks.sh`) the small grids only: the large one took a minute.
        let sizes: &[(usize, usize)] = if cfg!(miri) { &[(2, 2), (5, 4)] } else { &[(2, 2), (5, 4), (9, 7), (33, 17)] };
        for &(columns, rows) in sizes {
            let built = GridSpec { columns, rows, ..GridSpec::default() }.build().expect("grid");
            let model = built.model;
            let n = model.particle_count();
            let x: Vec<Vec3> = (0..n)
                .map(|i| built.positions[i] + Vec3::new((i as f32 * 0.37).sin(), (i as f32 * 0.11).cos(), (i as f32 * 0.53).sin()) * 0.01)
                .collect();
            let v: Vec<Vec3> = (0..n).map(|i| Vec3::new((i as f32).sin(), -2.0 + (i as f32 * 0.7).cos(), (i as f32 * 1.3).sin())).collect();
            let (wind, air) = (Vec3::new(1.0, 0.0, 3.0), Air { density: 1.2, drag: 1.1, damping: 0.0 });
            // Each triangle's share of its terms, by the per-triangle pass.
            let shares: Vec<[f32; 9]> = model
                .triangles
                .iter()
                .map(|t| {
                    let c = t.map(|i| i as usize);
                    let d = triangle_drag_terms(c.map(|i| x[i]), c.map(|i| v[i]), wind, air).unwrap_or_default();
                    let (f, n, c) = (d.force / 3.0, d.normal, d.damping / 3.0);
                    [f.x, f.y, f.z, c * n.x * n.x, c * n.y * n.y, c * n.z * n.z, c * n.x * n.y, c * n.x * n.z, c * n.y * n.z]
                })
                .collect();
            let (mut xs, mut vs) = (Soa::default(), Soa::default());
            xs.load(&x);
            vs.load(&v);
            let mut force = GridDrag::<FORCE>::detect(&model).expect("a grid");
            let shared = force.shared();
            let parts = 3;
            for part in 0..parts {
                // SAFETY: one thread; nothing else touches the arrays.
                unsafe { shared.quads(SharedSoa::new(&mut xs), SharedSoa::new(&mut vs), wind, air, part, parts) };
            }
            let mut forces: [Vec<f32>; FORCE] = std::array::from_fn(|_| vec![0.0; n]);
            for piece in [0..n / 3, n / 3..n / 3 + 1, n / 3 + 1..n] {
                let out = forces.each_mut().map(|c| &mut c[piece.clone()]);
                // SAFETY: one thread; the quads are written.
                unsafe { shared.gather(piece.start, out) };
            }
            let mut both = GridDrag::<FORCE_AND_DAMPING>::detect(&model).expect("a grid");
            let mut terms: [Vec<f32>; FORCE_AND_DAMPING] = Default::default();
            both.per_particle(&mut xs, &mut vs, wind, air, &mut terms);
            for i in 0..n {
                let incident = model.triangle_incidence().of(i);
                for k in 0..FORCE_AND_DAMPING {
                    let expected: f32 = incident.iter().map(|e| shares[e.element as usize][k]).sum();
                    let bound = 8.0 * f32::EPSILON * incident.iter().map(|e| shares[e.element as usize][k].abs()).sum::<f32>();
                    let got = terms[k][i];
                    assert!((got - expected).abs() <= bound, "{columns}x{rows} particle {i} term {k}: {got} against {expected}");
                    if k < FORCE {
                        assert_eq!(forces[k][i], got, "{columns}x{rows} particle {i}: the force alone differs");
                    }
                }
            }
        }
    }

    #[test]
    fn only_the_grid_builders_triangles_are_taken() {
        let built = GridSpec { columns: 4, rows: 4, ..GridSpec::default() }.build().expect("grid");
        let mut model = built.model;
        assert!(GridDrag::<FORCE>::detect(&model).is_some());
        model.triangles.swap(0, 1);
        assert!(GridDrag::<FORCE>::detect(&model).is_none());
    }
}
