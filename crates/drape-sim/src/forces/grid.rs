//! Spring-damper forces of a regular grid in struct-of-arrays form.
//!
//! The same forces as [`super::spring_forces`] + [`super::gather_springs`], computed family by
//! family ([`GridFamilies`]): for each row, the forces of the family's springs a → a + offset
//! in one straight, vectorised loop over contiguous `f32` slices, added at once to the row of
//! first particles and subtracted from the row of second ones. Rows whose springs reach the
//! same particles are never summed at the same time (the classes of
//! [`crate::grid_families::for_class_rows`]), so there are no atomics, and the order of the
//! sums is fixed, so the result does not depend on the thread count.

use glam::Vec3;

use super::spring::spring_force_scale;
use crate::grid_families::{GridFamilies, SharedSoa, Soa, for_class_rows};
use crate::model::Model;

/// Fewest springs in a class before its rows are summed in parallel.
const PARALLEL_CLASS: usize = 4096;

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

impl GridForces {
    /// The force pass for `model`, or `None` when its springs are not a grid's families.
    pub fn detect(model: &Model) -> Option<GridForces> {
        let grid = GridFamilies::detect(model)?;
        let mut zero = Soa::default();
        zero.zero(model.particle_count());
        let on_first = vec![zero; grid.families.len()];
        Some(GridForces { grid, on_first, ..GridForces::default() })
    }

    /// Computes the total spring force on every particle at positions `x`, velocities `v`.
    pub fn compute(&mut self, model: &Model, x: &[Vec3], v: &[Vec3]) {
        self.x.load(x);
        self.v.load(v);
        self.sum.zero(x.len());
        let (columns, rows) = (self.grid.columns, self.grid.rows);
        let sum = SharedSoa::new(&mut self.sum);
        for (family, on_first) in self.grid.families.iter().zip(&mut self.on_first) {
            let m = model.materials.get(family.kind);
            let offset = family.offset(columns);
            let out = SharedSoa::new(on_first);
            let (xs, vs, rest) = (&self.x, &self.v, &family.rest[..]);
            let row = |r: usize| {
                let (a0, len) = family.row_span(r, columns);
                // SAFETY: row r's span of the family's own output is this task's alone; the
                // class rule keeps the rows of first and second particles of concurrent tasks
                // apart (dr = 0: one row per task; dr > 0: rows r and r + dr, and r + dr is in
                // the other class).
                unsafe {
                    let mut f = out.range(a0, len);
                    row_forces(&mut f, xs, vs, &rest[a0..a0 + len], a0, a0 + offset, m.stiffness, m.damping);
                    for (s, f) in sum.range(a0, len).into_iter().zip(&f) {
                        s.iter_mut().zip(f.iter()).for_each(|(s, f)| *s += f);
                    }
                    for (s, f) in sum.range(a0 + offset, len).into_iter().zip(&f) {
                        s.iter_mut().zip(f.iter()).for_each(|(s, f)| *s -= f);
                    }
                }
            };
            let classes = if family.dr == 0 { 1 } else { 2 };
            for class in 0..classes {
                let springs = family.row_count(rows) * columns / classes;
                for_class_rows(family.row_count(rows), family.dr, class, springs, PARALLEL_CLASS, row);
            }
        }
    }

    /// Total spring force on particle i (after [`GridForces::compute`]).
    #[inline]
    pub fn on(&self, i: usize) -> Vec3 {
        self.sum.get(i)
    }
}

/// Forces of the springs a0 + i → b0 + i, i < len, on their first particles.
#[allow(clippy::too_many_arguments)]
fn row_forces([fx, fy, fz]: &mut [&mut [f32]; 3], x: &Soa, v: &Soa, rest: &[f32], a0: usize, b0: usize, ks: f32, kd: f32) {
    let len = rest.len();
    let (fx, fy, fz) = (&mut fx[..len], &mut fy[..len], &mut fz[..len]);
    let (ax, ay, az) = (&x.x[a0..a0 + len], &x.y[a0..a0 + len], &x.z[a0..a0 + len]);
    let (bx, by, bz) = (&x.x[b0..b0 + len], &x.y[b0..b0 + len], &x.z[b0..b0 + len]);
    let (ux, uy, uz) = (&v.x[a0..a0 + len], &v.y[a0..a0 + len], &v.z[a0..a0 + len]);
    let (wx, wy, wz) = (&v.x[b0..b0 + len], &v.y[b0..b0 + len], &v.z[b0..b0 + len]);
    for i in 0..len {
        let d = [bx[i] - ax[i], by[i] - ay[i], bz[i] - az[i]];
        let dv = [wx[i] - ux[i], wy[i] - uy[i], wz[i] - uz[i]];
        let t = spring_force_scale(d, dv, rest[i], ks, kd);
        fx[i] = d[0] * t;
        fy[i] = d[1] * t;
        fz[i] = d[2] * t;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::GridSpec;
    use crate::forces::{gather_springs, spring_forces};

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
