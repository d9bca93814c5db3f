//! Geometric multigrid for the implicit step's linear systems on grids and ropes.
//!
//! The systems A = c M + h D + h² K (mass, spring damping and stiffness blocks) of backward
//! Euler and of the BDF2 Newton iterations are stiff where the cloth is large: their condition
//! number grows with N², so block-Jacobi conjugate gradients need O(N) iterations. A V-cycle
//! over a hierarchy of coarser cloths smooths the error on every scale at once, so that
//! preconditioned CG needs a number of iterations that grows little with N (Briggs, Henson &
//! McCormick 2000, "A Multigrid Tutorial", ch. 3–4; measured in the tests below).
//!
//! Each coarse level is the cloth *rediscretised* on every other row and column (the last
//! row and column always kept): the same spring families between coarse particles, rest
//! lengths from the rest shape, masses summed through the interpolation, and each family's
//! stiffness and damping scaled so that a uniform strain stores the same energy on both
//! levels (Σ L² per family is conserved: the same per-spring stiffness on a sheet, half of it
//! per level along a rope). A coarse spring's block is the mean of the blocks of the finer
//! springs it spans, so that where the fine cloth folds or wrinkles at the scale of a coarse
//! cell the coarse level sees the fine springs' directions and stiffness, not those of the
//! chord between its ends (the coarse operator of Galerkin's P^T A P along each spring's path,
//! without its cross terms).
//! Corrections are interpolated bilinearly (linearly along a rope); residuals are restricted
//! with the transpose. Smoothing is damped block Jacobi, [`SWEEPS`] sweeps before and after
//! the coarse correction, so the V-cycle is a symmetric positive definite preconditioner for
//! CG; the coarsest level (at most [`COARSEST`] particles a side) is solved directly.

use glam::Vec3;

use super::dense::DenseCholesky;
use super::diagonal::{Diagonal, pieces};
use super::grid_system::{GridSystem, SystemFamily};
use super::operator::Operator;
use crate::model::Model;
use crate::soa::{SharedSoa, Soa};

/// Largest side of the coarsest grid, solved directly.
pub const COARSEST: usize = 5;

/// Damping factor of the block-Jacobi smoother: below 2 / λ_max(D⁻¹A) (λ_max ≤ 2 for these
/// diagonally dominated stencils) and near the value that best damps the upper part of the
/// spectrum (measured: CG iterations to 10⁻⁶ on a hanging cloth, N = 64, ω = 0.5–0.8).
const OMEGA: f32 = 0.7;

/// Block-Jacobi sweeps before and after each coarse correction (one sweep each: 36 CG
/// iterations to 10⁻⁶ on a hanging cloth at N = 64; two: 24, for twice the smoothing work;
/// inside Newton's iterations, which take two CG iterations each, one sweep was cheaper
/// overall).
pub const SWEEPS: usize = 1;

/// How an implicit system is built from a cloth: A = inertia · M + damping · D + stiffness · K.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SystemScale {
    /// Factor of the mass on the diagonal (1 + h · air damping).
    pub inertia: f32,
    /// Factor of the spring damping blocks.
    pub damping: f32,
    /// Factor of the spring stiffness blocks.
    pub stiffness: f32,
}

/// One coarse level of a [`Hierarchy`].
#[derive(Clone, Debug, Default)]
struct Level {
    system: GridSystem,
    mass: Vec<f32>,
    /// The particle of the next finer level each particle sits on.
    fine_index: Vec<u32>,
    /// For each particle of the next finer level, its interpolation from this one: up to
    /// four (particle, weight), unused slots with weight 0.
    prolong: Vec<[(u32, f32); 4]>,
    /// The transpose of `prolong`, per particle here: offsets into (finer particle, weight).
    restrict_offsets: Vec<u32>,
    restrict: Vec<(u32, f32)>,
    /// Scratch: right-hand side, solution, residual.
    r: Soa,
    z: Soa,
    t: Soa,
}

/// Coarse levels of a grid or rope, built once per layout and pin set and linearised again
/// by every [`Hierarchy::assemble`].
#[derive(Clone, Debug, Default)]
pub struct Hierarchy {
    levels: Vec<Level>,
    coarsest: DenseCholesky,
    /// The fine level's scratch residual.
    fine_t: Soa,
    /// The fixed flags the levels were built for.
    fixed: Vec<bool>,
}

/// Coarse indices along one side of `n` particles: every other one and the last, or all of
/// them when the side is already small.
fn coarse_side(n: usize) -> Vec<usize> {
    if n <= COARSEST {
        return (0..n).collect();
    }
    let mut side: Vec<usize> = (0..n).step_by(2).collect();
    if side.last() != Some(&(n - 1)) {
        side.push(n - 1);
    }
    side
}

/// Linear interpolation along one side: for each fine index, its (coarse index, weight) pairs.
fn side_weights(n: usize, side: &[usize]) -> Vec<[(usize, f32); 2]> {
    let mut w = vec![[(0, 1.0), (0, 0.0)]; n];
    for (k, pair) in side.windows(2).enumerate() {
        let (lo, hi) = (pair[0], pair[1]);
        for (i, slot) in w.iter_mut().enumerate().take(hi + 1).skip(lo) {
            let t = (i - lo) as f32 / (hi - lo) as f32;
            *slot = if i == lo {
                [(k, 1.0), (k, 0.0)]
            } else if i == hi {
                [(k + 1, 1.0), (k + 1, 0.0)]
            } else {
                [(k, 1.0 - t), (k + 1, t)]
            };
        }
    }
    w
}

impl Hierarchy {
    /// The coarse levels under the fine grid `fine` of `model`, or `None` when `model` is not
    /// a grid or rope, or is already small enough to solve directly.
    pub fn build(model: &Model, fine: &Operator) -> Option<Hierarchy> {
        let Operator::Grid(fine) = fine else { return None };
        if fine.columns <= COARSEST && fine.rows <= COARSEST {
            return None;
        }
        let kinds: Vec<_> = fine.families.iter().map(|f| (f.kind, f.dr, f.dc)).collect();
        let mut levels: Vec<Level> = Vec::new();
        let (mut columns, mut rows) = (fine.columns, fine.rows);
        let (mut rest, mut mass, mut fixed) = (model.rest.clone(), model.mass.clone(), model.fixed.clone());
        let mut energy = family_energy(&kinds, columns, rows, &rest);
        let mut factor: Vec<f64> = fine.families.iter().map(|f| f.scale as f64).collect();
        loop {
            let (cs, rs) = (coarse_side(columns), coarse_side(rows));
            let (cc, rc) = (cs.len(), rs.len());
            let (cw, rw) = (side_weights(columns, &cs), side_weights(rows, &rs));
            let n = cc * rc;
            let fine_index: Vec<u32> = rs.iter().flat_map(|&r| cs.iter().map(move |&c| (r * columns + c) as u32)).collect();
            let mut prolong = vec![[(0u32, 0.0f32); 4]; columns * rows];
            for (fr, rws) in rw.iter().enumerate() {
                for (fc, cws) in cw.iter().enumerate() {
                    let slots = &mut prolong[fr * columns + fc];
                    for (k, ((ri, wr), (ci, wc))) in rws.iter().flat_map(|a| cws.iter().map(move |b| (*a, *b))).enumerate() {
                        slots[k] = ((ri * cc + ci) as u32, wr * wc);
                    }
                }
            }
            let (restrict_offsets, restrict) = transpose(&prolong, n);
            let coarse_rest: Vec<Vec3> = fine_index.iter().map(|&f| rest[f as usize]).collect();
            let mut coarse_mass = vec![0.0f32; n];
            for (f, slots) in prolong.iter().enumerate() {
                for &(c, w) in slots {
                    coarse_mass[c as usize] += w * mass[f];
                }
            }
            let coarse_fixed: Vec<bool> = fine_index.iter().map(|&f| fixed[f as usize]).collect();
            let coarse_energy = family_energy(&kinds, cc, rc, &coarse_rest);
            let coarse_factor: Vec<f64> = (0..kinds.len())
                .map(|f| if coarse_energy[f] > 0.0 { factor[f] * energy[f] / coarse_energy[f] } else { factor[f] })
                .collect();
            let families = kinds
                .iter()
                .enumerate()
                .map(|(f, &(kind, dr, dc))| {
                    SystemFamily::new(kind, dr, dc, family_rest(dr, dc, cc, rc, &coarse_rest), coarse_factor[f] as f32)
                })
                .collect();
            levels.push(Level {
                system: GridSystem::new(cc, rc, families, &coarse_fixed),
                mass: coarse_mass.clone(),
                fine_index,
                prolong,
                restrict_offsets,
                restrict,
                ..Level::default()
            });
            if cc <= COARSEST && rc <= COARSEST {
                break;
            }
            (columns, rows, rest, mass, fixed, energy, factor) =
                (cc, rc, coarse_rest, coarse_mass, coarse_fixed, coarse_energy, coarse_factor);
        }
        Some(Hierarchy { levels, coarsest: DenseCholesky::default(), fine_t: Soa::default(), fixed: model.fixed.clone() })
    }

    /// True when the hierarchy was built for `model`'s fixed particles.
    pub fn fits(&self, model: &Model) -> bool {
        self.fixed == model.fixed
    }

    /// Number of coarse levels.
    pub fn depth(&self) -> usize {
        self.levels.len()
    }

    /// Builds every coarse level's system from the next finer one's, starting from the fine
    /// grid system `fine` as assembled (blocks averaged along the coarse springs,
    /// [`GridSystem::coarsen`]), with the inertia factor of `s`.
    pub fn assemble(&mut self, fine: &Operator, s: SystemScale) {
        let Operator::Grid(fine) = fine else { return };
        for l in 0..self.levels.len() {
            let (finer, rest) = self.levels.split_at_mut(l);
            let level = &mut rest[0];
            let from = finer.last().map_or(fine, |f| &f.system);
            let Level { system, mass, fine_index, .. } = level;
            system.coarsen(from, fine_index);
            system.diagonal.finish(|i| mass[i] * s.inertia);
        }
        let last = &self.levels.last().expect("a hierarchy has a coarse level").system;
        self.coarsest.factor(last);
    }

    /// z = V r: one V-cycle from the fine level `fine` of `model` (as the caller assembled
    /// it), the multigrid preconditioner.
    pub fn precondition(&mut self, model: &Model, fine: &Operator, r: &Soa, z: &mut Soa) {
        self.precondition_filtered(model, fine, &|_| {}, r, z);
    }

    /// [`Self::precondition`] for the system filtered by `filter` (a projection that removes
    /// constrained directions, Baraff & Witkin's S): the fine level's smoothing sweeps and
    /// coarse correction are each filtered, so the cycle smooths S A S.
    pub fn precondition_filtered(&mut self, model: &Model, fine: &Operator, filter: &dyn Fn(&mut Soa), r: &Soa, z: &mut Soa) {
        let apply = |x: &Soa, y: &mut Soa| {
            fine.apply(model, x, y);
            filter(y);
        };
        cycle(&mut self.levels, &mut self.coarsest, fine.diagonal(), &apply, filter, r, z, &mut self.fine_t);
    }
}

/// One V-cycle at a level with diagonal `diagonal` (its system applied by `apply`) over the
/// coarser `levels`: z = S r; z += P V (R (r − A z)); z += S (r − A z), S being [`SWEEPS`]
/// damped block-Jacobi sweeps, each followed by `filter` (and so is the coarse correction).
#[allow(clippy::too_many_arguments)]
fn cycle(
    levels: &mut [Level],
    coarsest: &mut DenseCholesky,
    diagonal: &Diagonal,
    apply: &dyn Fn(&Soa, &mut Soa),
    filter: &dyn Fn(&mut Soa),
    r: &Soa,
    z: &mut Soa,
    t: &mut Soa,
) {
    let n = diagonal.len();
    t.resize(n);
    for sweep in 0..SWEEPS {
        if sweep == 0 {
            diagonal.jacobi(OMEGA, r, z);
        } else {
            apply(z, t);
            diagonal.relax_with(OMEGA, r, t, z);
        }
        filter(z);
    }
    let Some((next, rest)) = levels.split_first_mut() else { return };
    apply(z, t);
    // The residual r − A z, restricted into the coarse right-hand side.
    {
        let Level { restrict_offsets, restrict, system, r: rc, .. } = next;
        rc.resize(system.len());
        let shared = SharedSoa::new(rc);
        let free = &system.diagonal.free;
        pieces(free.len(), |start, end| {
            for c in start..end {
                let sum: Vec3 = restrict[restrict_offsets[c] as usize..restrict_offsets[c + 1] as usize]
                    .iter()
                    .map(|&(f, w)| (r.get(f as usize) - t.get(f as usize)) * w)
                    .sum();
                // SAFETY: each piece writes its own coarse particles.
                unsafe { shared.set(c, sum * free[c]) };
            }
        });
    }
    if rest.is_empty() {
        coarsest.solve(&next.r, &mut next.z);
    } else {
        let Level { system, r: rc, z: zc, t: tc, .. } = next;
        let apply = |x: &Soa, y: &mut Soa| system.apply(x, y);
        cycle(rest, coarsest, &system.diagonal, &apply, &|_| {}, rc, zc, tc);
    }
    let (prolong, zc, free) = (&next.prolong, &next.z, &diagonal.free);
    let shared = SharedSoa::new(z);
    pieces(n, |start, end| {
        for i in start..end {
            let correction: Vec3 = prolong[i].iter().map(|&(c, w)| zc.get(c as usize) * w).sum();
            // SAFETY: each piece writes its own particles.
            unsafe { shared.set(i, shared.get(i) + correction * free[i]) };
        }
    });
    filter(z);
    for _ in 0..SWEEPS {
        apply(z, t);
        diagonal.relax_with(OMEGA, r, t, z);
        filter(z);
    }
}

/// Rest lengths per first particle of the family (dr, dc) on a columns × rows grid with rest
/// shape `rest` (NaN where the family has no spring).
fn family_rest(dr: usize, dc: isize, columns: usize, rows: usize, rest: &[Vec3]) -> Vec<f32> {
    let mut out = vec![f32::NAN; columns * rows];
    for r in 0..rows.saturating_sub(dr) {
        for c in 0..columns {
            let c2 = c as isize + dc;
            if c2 >= 0 && c2 < columns as isize {
                let (a, b) = (r * columns + c, (r + dr) * columns + c2 as usize);
                out[a] = rest[a].distance(rest[b]);
            }
        }
    }
    out
}

/// Σ L² of the rest shape per family (kind, dr, dc) on a columns × rows grid.
fn family_energy(families: &[(crate::SpringKind, usize, isize)], columns: usize, rows: usize, rest: &[Vec3]) -> Vec<f64> {
    families
        .iter()
        .map(|&(_, dr, dc)| family_rest(dr, dc, columns, rows, rest).iter().filter(|l| !l.is_nan()).map(|&l| (l as f64).powi(2)).sum())
        .collect()
}

/// The transpose of an interpolation table, as offsets and (fine particle, weight) entries
/// per coarse particle.
fn transpose(prolong: &[[(u32, f32); 4]], coarse: usize) -> (Vec<u32>, Vec<(u32, f32)>) {
    let mut counts = vec![0u32; coarse + 1];
    for slots in prolong {
        for &(c, w) in slots {
            if w != 0.0 {
                counts[c as usize + 1] += 1;
            }
        }
    }
    for c in 0..coarse {
        counts[c + 1] += counts[c];
    }
    let mut fill = counts.clone();
    let mut entries = vec![(0u32, 0.0f32); counts[coarse] as usize];
    for (f, slots) in prolong.iter().enumerate() {
        for &(c, w) in slots {
            if w != 0.0 {
                entries[fill[c as usize] as usize] = (f as u32, w);
                fill[c as usize] += 1;
            }
        }
    }
    (counts, entries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::{GridSpec, PinSpec, Plane};
    use crate::solver::pcg::{self, PcgWorkspace};
    use crate::{IntegratorKind, Simulation};

    /// A benchmark-like cloth hanging from two corners after `steps` steps, with the system of
    /// a 1/90 s implicit step there.
    fn hanging(n: usize, steps: usize) -> (Simulation, Operator, Soa, SystemScale) {
        let spec = GridSpec { columns: n, rows: n, plane: Plane::Xz, center: Vec3::new(0.0, 1.0, 0.0), ..GridSpec::default() };
        let mut sim = Simulation::new(spec.build().unwrap(), &PinSpec::UpperCorners, Vec3::ZERO, IntegratorKind::Bdf2).unwrap();
        sim.model.materials.structural.stiffness = 5000.0;
        sim.model.materials.shear.stiffness = 5000.0;
        sim.model.materials.bending.stiffness = 500.0;
        sim.model.environment.sphere.enabled = false;
        for _ in 0..steps {
            sim.step(1.0 / 60.0).unwrap();
        }
        let h = 1.0 / 90.0;
        let s = SystemScale { inertia: 1.0, damping: h, stiffness: h * h };
        let mut x = Soa::default();
        x.load(&sim.state.positions);
        let mut op = Operator::for_model(&sim.model);
        op.assemble(&sim.model, &x, None, s, None);
        let mass = &sim.model.mass;
        op.diagonal_mut().finish(|i| mass[i]);
        (sim, op, x, s)
    }

    /// CG iterations to a relative residual of 10⁻⁶.
    fn iterations(n: usize, steps: usize, multigrid: bool) -> u32 {
        let (sim, op, _, s) = hanging(n, steps);
        let model = &sim.model;
        let mut b = Soa::default();
        b.zero(model.particle_count());
        for i in 0..model.particle_count() {
            if !model.fixed[i] {
                b.set(i, Vec3::new((i % 7) as f32 - 3.0, 1.0, ((i * 13) % 5) as f32 - 2.0) * 1e-6);
            }
        }
        let mut solution = Soa::default();
        solution.zero(b.x.len());
        let mut ws = PcgWorkspace::default();
        let mut apply = |p: &Soa, q: &mut Soa| op.apply(model, p, q);
        let result = if multigrid {
            let mut hierarchy = Hierarchy::build(model, &op).expect("a grid has a hierarchy");
            hierarchy.assemble(&op, s);
            let mut v = |r: &Soa, z: &mut Soa| hierarchy.precondition(model, &op, r, z);
            pcg::solve(&mut apply, &mut v, &b, &mut solution, 1e-6, 0.0, 5000, &mut ws)
        } else {
            let mut jacobi = |r: &Soa, z: &mut Soa| op.diagonal().jacobi(1.0, r, z);
            pcg::solve(&mut apply, &mut jacobi, &b, &mut solution, 1e-6, 0.0, 5000, &mut ws)
        };
        assert!(result.relative_residual <= 1e-6, "{result:?}");
        result.iterations
    }

    /// Multigrid-preconditioned CG needs a number of iterations that grows far slower than
    /// block Jacobi's, which doubles with N (its condition number grows as N²). Measured from
    /// N = 16 to 64: 12 → 15 on the flat cloth, 33 → 63 on the cloth a swing into its fall,
    /// where block Jacobi takes 436 and 1600 at N = 64. Asserted: multigrid grows by at most
    /// 2.5 times from N = 16 to 64 (N^0.66; block Jacobi grows by about 4) and needs fewer
    /// than a tenth of block Jacobi's iterations at N = 64. (On the folded cloth the point
    /// smoother meets strong anisotropy — taut lines of springs — which is why the growth is
    /// not nil.)
    #[test]
    fn multigrid_cg_iterations_grow_far_slower_than_block_jacobi() {
        for steps in [0, 30] {
            let (small, large) = (iterations(16, steps, true), iterations(64, steps, true));
            let (jacobi_small, jacobi) = (iterations(16, steps, false), iterations(64, steps, false));
            eprintln!("after {steps} steps: multigrid {small} (N = 16), {large} (N = 64); block Jacobi {jacobi_small}, {jacobi}");
            assert!(large as f32 <= 2.5 * small as f32, "after {steps} steps: {small} -> {large}");
            assert!(jacobi as f32 >= 3.0 * jacobi_small as f32, "after {steps} steps: block Jacobi {jacobi_small} -> {jacobi}");
            assert!(10 * large < jacobi, "after {steps} steps: multigrid {large}, block Jacobi {jacobi}");
        }
    }
}

#[cfg(test)]
mod timing {
    use super::*;
    use crate::build::{GridSpec, Plane};
    use std::time::Instant;

    #[test]
    #[ignore]
    fn time_kernels() {
        for n in [64usize, 128, 256] {
            let spec = GridSpec { columns: n, rows: n, plane: Plane::Xz, ..GridSpec::default() };
            let b = spec.build().unwrap();
            let model = b.model;
            let mut x = Soa::default();
            x.load(&b.positions);
            let mut v = Soa::default();
            v.zero(n * n);
            let s = SystemScale { inertia: 1.0, damping: 0.01, stiffness: 1e-4 };
            let mut op = Operator::for_model(&model);
            let mut f = Soa::default();
            let t = Instant::now();
            for _ in 0..100 {
                op.assemble(&model, &x, Some(&v), s, Some(&mut f));
            }
            let ta = t.elapsed().as_secs_f64() / 100.0;
            op.diagonal_mut().finish(|i| model.mass[i]);
            let mut y = Soa::default();
            let t = Instant::now();
            for _ in 0..100 {
                op.apply(&model, &x, &mut y);
            }
            let tp = t.elapsed().as_secs_f64() / 100.0;
            let mut h = Hierarchy::build(&model, &op).unwrap();
            let t = Instant::now();
            for _ in 0..20 {
                h.assemble(&op, s);
            }
            let th = t.elapsed().as_secs_f64() / 20.0;
            let mut z = Soa::default();
            z.zero(n * n);
            let t = Instant::now();
            for _ in 0..20 {
                h.precondition(&model, &op, &x, &mut z);
            }
            let tv = t.elapsed().as_secs_f64() / 20.0;
            eprintln!(
                "N = {n}: assemble {:.3} ms, apply {:.3} ms, coarse assemble {:.3} ms, V-cycle {:.3} ms ({} springs)",
                ta * 1e3,
                tp * 1e3,
                th * 1e3,
                tv * 1e3,
                model.springs.len()
            );
        }
    }
}
