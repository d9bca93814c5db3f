//! Aerodynamic drag on a regular grid's triangles, as struct-of-arrays, for XPBD's substeps.
//!
//! The same drag as [`super::drag_share`] summed by [`super::gather_triangles`], without the
//! arrays of vectors and the incidence lists: a row of quads is one straight loop whose
//! corners are contiguous runs of two rows of particles ([`SharedGridDrag::quads`]), each
//! quad's two triangles (alternating diagonals, as the grid builder makes them) into padded
//! per-quad arrays; then each particle gathers its share from its four quads by index
//! arithmetic ([`SharedGridDrag::gather`]). Each triangle's force is computed by the same
//! formula in the same order as the per-triangle pass; only the order of the four-to-eight
//! terms each particle sums differs (a rounding of the sum).

use std::ops::Range;

use glam::Vec3;

use super::drag::{drag_force, relative_air};
use crate::environment::Air;
use crate::model::{Model, Topology};
use crate::parallel;
use crate::soa::{SharedSoa, Soa, select};

/// A grid cloth's per-quad drag buffers.
#[derive(Clone, Debug, Default)]
pub struct GridDrag {
    columns: usize,
    rows: usize,
    /// A third of the drag on each quad's first and second triangle (the grid builder's
    /// order), for (rows + 1) × (columns + 1) quads: quad (r, c) at (r + 1)(columns + 1) + c + 1,
    /// a ring of quads outside the cloth left at zero, so that every particle has four.
    first: Soa,
    second: Soa,
}

/// Raw views of a [`GridDrag`] for the parts of a step's phases.
#[derive(Clone, Copy)]
pub struct SharedGridDrag {
    columns: usize,
    rows: usize,
    first: SharedSoa,
    second: SharedSoa,
}

// SAFETY: the arrays are only touched through `quads` and `gather`, whose callers guarantee
// that parts writing quad rows run apart from parts reading them.
unsafe impl Send for SharedGridDrag {}
// SAFETY: as for `Send`.
unsafe impl Sync for SharedGridDrag {}

impl GridDrag {
    /// The buffers for `model`, or `None` unless it is a grid whose triangles are the grid
    /// builder's, in its order.
    pub fn detect(model: &Model) -> Option<GridDrag> {
        let Topology::Grid { columns, rows } = model.topology else { return None };
        if columns < 2 || rows < 2 || model.triangles != crate::build::grid::triangles(columns, rows) {
            return None;
        }
        let mut zero = Soa::default();
        zero.zero((rows + 1) * (columns + 1));
        Some(GridDrag { columns, rows, first: zero.clone(), second: zero })
    }

    /// Raw views for the phases of one step.
    pub fn shared(&mut self) -> SharedGridDrag {
        SharedGridDrag {
            columns: self.columns,
            rows: self.rows,
            first: SharedSoa::new(&mut self.first),
            second: SharedSoa::new(&mut self.second),
        }
    }

    /// The particles whose positions and velocities `part` of `parts` of
    /// [`SharedGridDrag::quads`] reads: the rows of its quads' corners.
    pub fn footprint(&self, part: usize, parts: usize) -> Range<usize> {
        let rows = quad_rows(self.rows, part, parts);
        if rows.is_empty() { 0..0 } else { rows.start * self.columns..(rows.end + 1) * self.columns }
    }
}

/// The rows of quads that `part` of `parts` computes, of a grid of `rows` rows of particles.
fn quad_rows(rows: usize, part: usize, parts: usize) -> Range<usize> {
    parallel::piece(rows - 1, part, parts)
}

impl SharedGridDrag {
    /// A third of the drag on both triangles of every quad in `part`'s rows of quads, at
    /// positions `x` and velocities `v`, in air moving at `wind`.
    ///
    /// # Safety
    /// No one writes `x` or `v` in [`GridDrag::footprint`] meanwhile, and no one touches this
    /// part's rows of quads (their padded rows r + 1).
    pub unsafe fn quads(&self, x: SharedSoa, v: SharedSoa, wind: Vec3, air: Air, part: usize, parts: usize) {
        let (columns, width) = (self.columns, self.columns + 1);
        for r in quad_rows(self.rows, part, parts) {
            // SAFETY: the caller's contract: rows r and r + 1 of the particles are read only;
            // the padded row r + 1 of the quads, columns 1..columns, is this part's.
            let (xa, xb, va, vb, first, second) = unsafe {
                (
                    x.read(r * columns, columns),
                    x.read((r + 1) * columns, columns),
                    v.read(r * columns, columns),
                    v.read((r + 1) * columns, columns),
                    self.first.range((r + 1) * width + 1, columns - 1),
                    self.second.range((r + 1) * width + 1, columns - 1),
                )
            };
            crate::simd::wide(
                #[inline(always)]
                || quad_row(r, [xa, xb], [va, vb], wind, air, first, second),
            );
        }
    }

    /// The drag on particles `start..start + out[0].len()` (each its share of every triangle
    /// it is a corner of), into `out`'s three components.
    ///
    /// # Safety
    /// No one writes the rows of quads around these particles meanwhile.
    #[inline(always)]
    pub unsafe fn gather(&self, start: usize, out: [&mut [f32]; 3]) {
        let (columns, width) = (self.columns, self.columns + 1);
        let end = start + out[0].len();
        let mut i = start;
        while i < end {
            let (r, c0) = (i / columns, i % columns);
            let len = (columns - c0).min(end - i);
            // Quads (r, c), (r, c − 1), (r − 1, c), (r − 1, c − 1) of particle (r, c), padded.
            let below = (r + 1) * width + c0 + 1;
            let above = below - width;
            for axis in 0..3 {
                // SAFETY: the caller's contract; padded rows r and r + 1, columns c0..c0 + len + 1.
                let (first, second) = unsafe {
                    (
                        [self.first.axis(axis, above - 1, len + 1), self.first.axis(axis, below - 1, len + 1)],
                        [self.second.axis(axis, above - 1, len + 1), self.second.axis(axis, below - 1, len + 1)],
                    )
                };
                let out = &mut out[axis][i - start..i - start + len];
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
fn quad_row(r: usize, x: [[&[f32]; 3]; 2], v: [[&[f32]; 3]; 2], wind: Vec3, air: Air, first: [&mut [f32]; 3], second: [&mut [f32]; 3]) {
    let n = first[0].len();
    let [f0, f1, f2] = first;
    let [s0, s1, s2] = second;
    let (f0, f1, f2, s0, s1, s2) = (&mut f0[..n], &mut f1[..n], &mut f2[..n], &mut s0[..n], &mut s1[..n], &mut s2[..n]);
    let (x, v) = (x.map(|row| row.map(|s| &s[..n + 1])), v.map(|row| row.map(|s| &s[..n + 1])));
    for c in 0..n {
        let even = (r + c) & 1 == 0;
        let ((x0, x1), (v0, v1)) = (quad_corners(x, c, even), quad_corners(v, c, even));
        let a = share(x0, v0, wind, air);
        let b = share(x1, v1, wind, air);
        (f0[c], f1[c], f2[c]) = (a.x, a.y, a.z);
        (s0[c], s1[c], s2[c]) = (b.x, b.y, b.z);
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

/// A third of one triangle's drag ([`super::drag::triangle_drag`], the same operations in the
/// same order, without its branch: a degenerate triangle's normal is 0 and so is its drag).
#[inline(always)]
fn share(x: [Vec3; 3], v: [Vec3; 3], wind: Vec3, air: Air) -> Vec3 {
    let cross = (x[1] - x[0]).cross(x[2] - x[0]);
    let twice_area = cross.length();
    let normal = cross / select(twice_area > 0.0, twice_area, 1.0);
    drag_force(normal, twice_area, relative_air(v, wind), air) / 3.0
}

/// One component of the drag on a run of particles (r, c0 + k) of one row: `first` and
/// `second` hold the padded quad rows above and below, from column c0 − 1 (`parity` = r + c0).
/// A particle where r + c is even is a corner of both triangles of each of its four quads;
/// one where it is odd, of the triangle of each quad that does not cut its corner.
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
    use crate::forces::{drag_share, gather_triangles};

    /// The gathered drag equals the per-triangle pass's within the rounding of a sum of at
    /// most eight shares (the shares themselves are the same bits).
    #[test]
    fn grid_drag_equals_the_per_triangle_drag() {
        // Under Miri (`scripts/unsafe-checks.sh`) the small grids only: the large one took a minute.
        let sizes: &[(usize, usize)] = if cfg!(miri) { &[(2, 2), (5, 4), (9, 7)] } else { &[(2, 2), (5, 4), (9, 7), (33, 17)] };
        for &(columns, rows) in sizes {
            let built = GridSpec { columns, rows, ..GridSpec::default() }.build().expect("grid");
            let model = built.model;
            let n = model.particle_count();
            let x: Vec<Vec3> =
                (0..n).map(|i| built.positions[i] + Vec3::new((i as f32 * 0.37).sin(), (i as f32 * 0.11).cos(), 0.3) * 0.01).collect();
            let v: Vec<Vec3> = (0..n).map(|i| Vec3::new((i as f32).sin(), -2.0 + (i as f32 * 0.7).cos(), (i as f32 * 1.3).sin())).collect();
            let (wind, air) = (Vec3::new(1.0, 0.0, 3.0), Air { density: 1.2, drag: 1.1, damping: 0.0 });
            let shares: Vec<Vec3> = (0..model.triangles.len()).map(|t| drag_share_in(&model, t, wind, air, &x, &v)).collect();
            let mut drag = GridDrag::detect(&model).expect("a grid");
            let shared = drag.shared();
            let (mut xs, mut vs) = (Soa::default(), Soa::default());
            xs.load(&x);
            vs.load(&v);
            let parts = 3;
            for part in 0..parts {
                // SAFETY: one thread; nothing else touches the arrays.
                unsafe { shared.quads(SharedSoa::new(&mut xs), SharedSoa::new(&mut vs), wind, air, part, parts) };
            }
            let mut out = Soa::default();
            out.zero(n);
            // Pieces that start and end inside rows.
            for piece in [0..n / 3, n / 3..n / 3 + 1, n / 3 + 1..n] {
                let [ox, oy, oz] = [&mut out.x, &mut out.y, &mut out.z].map(|c| &mut c[piece.clone()]);
                // SAFETY: one thread; the quads are written.
                unsafe { shared.gather(piece.start, [ox, oy, oz]) };
            }
            for i in 0..n {
                let expected = gather_triangles(&model, &shares, i);
                let bound =
                    8.0 * f32::EPSILON * model.triangle_incidence().of(i).iter().map(|e| shares[e.element as usize].abs()).sum::<Vec3>();
                let got = out.get(i);
                assert!(((got - expected).abs() - bound).max_element() <= 0.0, "{columns}x{rows} particle {i}: {got} against {expected}");
            }
        }
    }

    fn drag_share_in(model: &Model, t: usize, wind: Vec3, air: Air, x: &[Vec3], v: &[Vec3]) -> Vec3 {
        let mut model = model.clone();
        model.environment.air = air;
        drag_share(&model, t, wind, |i| x[i], |i| v[i])
    }

    #[test]
    fn only_the_grid_builders_triangles_are_taken() {
        let built = GridSpec { columns: 4, rows: 4, ..GridSpec::default() }.build().expect("grid");
        let mut model = built.model;
        assert!(GridDrag::detect(&model).is_some());
        model.triangles.swap(0, 1);
        assert!(GridDrag::detect(&model).is_none());
    }
}
