//! The loop the explicit integrators share: compute forces, integrate, collide.
//!
//! Positions and velocities are copied into struct-of-arrays once per step and out once; a
//! substep is the spring-force passes (a grid's vectorised families, or one pass over the
//! springs), the drag pass when the air drags, and one per-particle pass that sums the
//! forces, integrates and collides, then, where the last step left contacts to hold, one
//! serial pass projecting them ([`HeldContacts::project_moving`]) — all one parallel region
//! of ordered phases ([`parallel::phases_local`]), whose parts touch disjoint particles or
//! springs, so results do not depend on the thread count.
//!
//! The held contacts are the last step's self-contacts and sharp-edge contacts, as XPBD
//! holds them: the stages that answer them run once per step, and the hundred-odd substeps
//! between would otherwise pull the cloth back through them (the `table` preset under
//! symplectic Euler rose to 41 % stretch, its corners' chords pushed out after every step and
//! pulled back in by every step's substeps).

use std::ops::Range;
use std::sync::Mutex;

use glam::Vec3;

use crate::contact;
use crate::control::Control;
use crate::forces::grid::{self, GridForces, SharedForces};
use crate::forces::{self, gather_springs};
use crate::model::{Layout, Model};
use crate::parallel;
use crate::self_collision::HeldContacts;
use crate::soa::{SharedSoa, Soa, select};
use crate::state::State;

/// How velocities and positions are updated from accelerations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Scheme {
    /// x ← x + h v, v ← v + h a (both from the start of the substep).
    Forward,
    /// v ← v + h a, x ← x + h v (the new velocity): symplectic.
    Symplectic,
}

/// The explicit integrators' working state.
#[derive(Debug, Default)]
pub(crate) struct Explicit {
    x: Soa,
    v: Soa,
    /// Spring, drag and grab force per particle: summed during a substep, zero between.
    sum: Soa,
    /// The vectorised spring passes, when the model is a regular grid.
    grid: Option<GridForces>,
    /// The layout `grid` was detected for.
    layout: Option<Layout>,
    /// Force of each spring on its first particle (no grid).
    spring: Vec<Vec3>,
    /// A third of each triangle's drag (with drag on).
    triangle: Vec<Vec3>,
    /// What each part of each phase of a substep touches (phase × parts + part).
    footprints: Vec<Range<usize>>,
    /// The last step's contacts, held inside this step's substeps.
    pub(crate) held: HeldContacts,
}

/// One phase of a substep.
#[derive(Clone, Copy, Debug)]
enum Phase {
    /// One spring-force pass.
    Springs(usize),
    /// Every triangle's drag.
    Drag,
    /// Sum, integrate, collide.
    Integrate,
    /// The held contacts (part 0).
    Contacts,
}

impl Explicit {
    /// Runs `substeps` equal substeps of `dt / substeps`.
    pub(crate) fn run(&mut self, model: &Model, state: &mut State, control: &Control, scheme: Scheme, dt: f32, substeps: u32) {
        let substeps = substeps.max(1);
        let h = dt / substeps as f32;
        self.fit(model, state);
        let drag = forces::drag_on(model);
        let spring_passes = if self.grid.is_some() { grid::PASSES } else { 1 };
        let contacts = !self.held.is_empty();
        let integrate = spring_passes + usize::from(drag);
        let per_substep = integrate + 1 + usize::from(contacts);
        let phase_of = |k: usize| match k {
            k if k < spring_passes => Phase::Springs(k),
            k if drag && k == spring_passes => Phase::Drag,
            k if k == integrate => Phase::Integrate,
            _ => Phase::Contacts,
        };
        let parts = parallel::parts_for(model.springs.len());
        let n = model.particle_count();
        // What a part touches: rows of a grid pass, runs of particles, or (the springs or
        // triangles of a mesh, gathered per particle afterwards) anything.
        let footprint = |grid: &Option<GridForces>, phase: usize, part: usize| match phase_of(phase) {
            Phase::Springs(pass) => grid.as_ref().map_or(0..usize::MAX, |g| g.pass_footprint(pass, part, parts)),
            Phase::Drag | Phase::Contacts => 0..usize::MAX,
            Phase::Integrate => parallel::runs_span(n, part, parts),
        };
        self.footprints.clear();
        self.footprints.extend((0..per_substep * parts).map(|t| footprint(&self.grid, t / parts, t % parts)));
        let Explicit { x, v, sum, grid, spring, triangle, footprints, held, .. } = self;
        let held = Mutex::new(held);
        let (sx, sv) = (SharedSoa::new(x), SharedSoa::new(v));
        let (spring_out, triangle_out) = (ElementForces(spring.as_mut_ptr()), ElementForces(triangle.as_mut_ptr()));
        let (spring, triangle) = (&*spring, &*triangle);
        let grid: Option<SharedForces> = grid.as_mut().map(|g| g.shared(sum));
        let total = SharedSoa::new(sum);
        let substep = Substep { model, control, scheme, h, total, x: sx, v: sv, n };
        // Every substep has the same phases: phase k of the run is phase k mod per_substep of its substep.
        let footprint = |phase: usize, part: usize| {
            let of_substep = phase % per_substep;
            footprints[of_substep * parts + part].clone()
        };
        parallel::phases_local(substeps as usize * per_substep, parts, footprint, |phase, part| {
            // SAFETY: a part runs after the earlier parts that touch its particles (its
            // footprint); parts of a force phase write disjoint rows of the sums (grid), or
            // disjoint springs or triangles, and read x and v, which only the integrate
            // phase writes, in disjoint runs of particles, and the contacts phase, on part 0,
            // whose footprint is every particle.
            unsafe {
                match phase_of(phase % per_substep) {
                    Phase::Springs(pass) => match &grid {
                        Some(grid) => grid.add(pass, part, parts, sx, sv, &model.materials),
                        None => substep.springs(spring_out, part, parts),
                    },
                    Phase::Drag => substep.drag(triangle_out, part, parts),
                    Phase::Integrate => substep.integrate(grid.is_none(), spring, drag.then_some(triangle), part, parts),
                    Phase::Contacts if part == 0 => {
                        let mut held = held.lock().unwrap_or_else(|e| e.into_inner());
                        held.project_moving((|i| sx.get(i), |i, p| sx.set(i, p)), (|i| sv.get(i), |i, u| sv.set(i, u)));
                    }
                    Phase::Contacts => {}
                }
            }
        });
        x.store(&mut state.positions);
        v.store(&mut state.velocities);
    }

    /// Loads the state and sizes the buffers (the grid passes found again for a new layout).
    fn fit(&mut self, model: &Model, state: &State) {
        let layout = model.layout();
        if self.layout != Some(layout) {
            self.grid = GridForces::detect(model);
            self.layout = Some(layout);
        }
        self.x.load(&state.positions);
        self.v.load(&state.velocities);
        self.sum.zero(model.particle_count());
        let springs = if self.grid.is_some() { 0 } else { model.springs.len() };
        self.spring.resize(springs, Vec3::ZERO);
        self.triangle.resize(if forces::drag_on(model) { model.triangles.len() } else { 0 }, Vec3::ZERO);
    }
}

/// A raw pointer to a per-element force buffer, written by the parts of one phase.
#[derive(Clone, Copy)]
struct ElementForces(*mut Vec3);
// SAFETY: the parts of a phase write disjoint elements, and no phase reads what another phase
// running at the same time writes (the phases' footprints).
unsafe impl Send for ElementForces {}
// SAFETY: as for `Send`.
unsafe impl Sync for ElementForces {}

/// What every phase of a substep works on.
#[derive(Clone, Copy)]
struct Substep<'a> {
    model: &'a Model,
    control: &'a Control,
    scheme: Scheme,
    h: f32,
    /// Force sums per particle.
    total: SharedSoa,
    x: SharedSoa,
    v: SharedSoa,
    n: usize,
}

// SAFETY: the raw views are used by parts on disjoint data (see the methods' contracts).
unsafe impl Send for Substep<'_> {}
// SAFETY: as for `Send`.
unsafe impl Sync for Substep<'_> {}

impl Substep<'_> {
    /// Force of this part's springs on their first particles.
    ///
    /// # Safety
    /// Concurrent calls must be distinct parts of one phase; no one writes x or v meanwhile.
    unsafe fn springs(&self, out: ElementForces, part: usize, parts: usize) {
        // SAFETY: the caller's contract.
        let (x, v) = unsafe { (self.x.read(0, self.n), self.v.read(0, self.n)) };
        for s in parallel::piece(self.model.springs.len(), part, parts) {
            let f = forces::spring_force(self.model, s, |i| Vec3::new(x[0][i], x[1][i], x[2][i]), |i| Vec3::new(v[0][i], v[1][i], v[2][i]));
            // SAFETY: s is this part's alone and in bounds.
            unsafe { *out.0.add(s) = f };
        }
    }

    /// A third of the drag of this part's triangles.
    ///
    /// # Safety
    /// As [`Substep::springs`].
    unsafe fn drag(&self, out: ElementForces, part: usize, parts: usize) {
        // SAFETY: the caller's contract.
        let (x, v) = unsafe { (self.x.read(0, self.n), self.v.read(0, self.n)) };
        let wind = self.control.wind_velocity;
        for t in parallel::piece(self.model.triangles.len(), part, parts) {
            let f =
                forces::drag_share(self.model, t, wind, |i| Vec3::new(x[0][i], x[1][i], x[2][i]), |i| Vec3::new(v[0][i], v[1][i], v[2][i]));
            // SAFETY: t is this part's alone and in bounds.
            unsafe { *out.0.add(t) = f };
        }
    }

    /// For this part's particles: the total force f = m g − c m v + the sums (springs from
    /// the grid passes, or gathered from `springs`; drag gathered from `triangles`; the grab),
    /// zero for fixed particles; then the scheme's update with a = f / m; then contacts. The
    /// sums are left at zero for the next substep.
    ///
    /// # Safety
    /// Concurrent calls must be distinct parts of one phase, with no other phase running.
    unsafe fn integrate(&self, gather: bool, springs: &[Vec3], triangles: Option<&[Vec3]>, part: usize, parts: usize) {
        for run in parallel::runs(self.n, part, parts) {
            // SAFETY: the caller's contract; each run compiled with the CPU's widest vectors
            // ([`crate::simd`]).
            crate::simd::wide(
                #[inline(always)]
                || unsafe { self.integrate_run(gather, springs, triangles, run) },
            );
        }
    }

    /// [`Substep::integrate`] for one run of particles.
    ///
    /// # Safety
    /// As [`Substep::integrate`], and the run is this part's.
    #[inline(always)]
    unsafe fn integrate_run(&self, gather: bool, springs: &[Vec3], triangles: Option<&[Vec3]>, run: Range<usize>) {
        let (model, h) = (self.model, self.h);
        let env = &model.environment;
        let grab = self.control.grab;
        let (start, len) = (run.start, run.len());
        // SAFETY: runs are disjoint ranges of particles in bounds, each in one part.
        let [mut x, mut v, total] = [self.x, self.v, self.total].map(|s| unsafe { s.range(start, len) });
        let end = start + len;
        if gather || triangles.is_some() || grab.is_some_and(|g| (start..end).contains(&(g.particle as usize))) {
            for i in start..end {
                let at = |s: &[&mut [f32]; 3]| Vec3::new(s[0][i - start], s[1][i - start], s[2][i - start]);
                let springs = if gather { gather_springs(model, springs, i) } else { Vec3::ZERO };
                let extra = forces::element_forces(model, i, springs, triangles, grab.as_ref(), at(&x), at(&v));
                for (axis, e) in extra.to_array().into_iter().enumerate() {
                    total[axis][i - start] += e;
                }
            }
        }
        let (fixed, mass, inv_mass) = (&model.fixed[start..end], &model.mass[start..end], &model.inv_mass[start..end]);
        for axis in 0..3 {
            let (g, damping) = (env.gravity[axis], env.air.damping);
            let (x, v, f) = (&mut x[axis][..len], &mut v[axis][..len], &mut total[axis][..len]);
            for i in 0..len {
                let force = forces::body_force_along(g, damping, mass[i], v[i]) + f[i];
                let dv = select(fixed[i], 0.0, force * (inv_mass[i] * h));
                match self.scheme {
                    Scheme::Forward => (x[i], v[i]) = (x[i] + v[i] * h, v[i] + dv),
                    Scheme::Symplectic => {
                        v[i] += dv;
                        x[i] += v[i] * h;
                    }
                }
                f[i] = 0.0;
            }
        }
        let ([xs, ys, zs], [vx, vy, vz]) = (&mut x, &mut v);
        contact::resolve_run(env, fixed, [xs, ys, zs], [vx, vy, vz], super::impacts(model, h, h));
    }
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};

    use crate::integrators::explicit_euler::ExplicitEuler;
    use crate::self_collision::Other;
    use crate::{Control, GridSpec, IntegrationParameters, Integrator, IntegratorKind, Plane, State};

    /// A flat sheet at rest (its springs at rest length: no force) held, particle by
    /// particle, on a solid's plane y = 1 − h that slides along x at 1 m/s with friction μ,
    /// under forward and symplectic Euler, one step of 1/60 s at their stability bound. Each
    /// substep's gravity g h is the approach velocity the held contacts remove, so the sheet
    /// stays on the plane (to f32 rounding; falling freely it would sink g dt² / 2 = 1.4 mm)
    /// and leaves the step with at most one substep's fall, g h, of normal velocity (forward
    /// Euler moves with the substep's old velocity before it projects) plus what the f32
    /// heights cannot show: a motion v h under half an ulp of y = 1 rounds away, so a speed up
    /// to ulp(1) / h goes unseen (free fall: g dt = 0.16 m/s), while friction, μ times each removed approach, accelerates it towards the
    /// plane's velocity at μ g: v_x = μ g dt within μ times the normal velocity still to remove.
    #[test]
    fn held_contacts_keep_a_sheet_on_a_sliding_plane_with_coulomb_friction() {
        let (h, mu, dt, g) = (0.004, 0.5, 1.0 / 60.0, 9.81);
        for kind in [IntegratorKind::ForwardEuler, IntegratorKind::SymplecticEuler] {
            let spec = GridSpec { size: Vec2::splat(0.3), columns: 4, rows: 4, mass: 0.05, center: Vec3::Y, plane: Plane::Xz };
            let mut blueprint = spec.build().unwrap();
            let env = &mut blueprint.model.environment;
            (env.sphere.enabled, env.ground.enabled, env.air.density, env.air.damping) = (false, false, 0.0, 0.0);
            env.gravity = Vec3::new(0.0, -g, 0.0);
            let (model, mut state) = (blueprint.model, State::new(blueprint.positions, Vec3::ZERO));
            let mut integrator = ExplicitEuler::new(kind);
            let held = integrator.held_contacts().unwrap();
            held.start(h, state.positions.len());
            for (i, x) in state.positions.iter().enumerate() {
                let other = Other { point: *x - Vec3::Y * h, velocity: Vec3::X, friction: mu };
                held.push_against([i, i, i, i], [1.0, 0.0, 0.0, 0.0], Vec3::Y, other, h, &model.inv_mass);
            }
            let (control, params) = (Control::default(), IntegrationParameters::default());
            let substeps = integrator.step(&model, &mut state, &control, &params, dt).substeps;
            assert!(substeps > 1, "{kind}: at its stability bound, {substeps} substeps");
            let sub = dt / substeps as f32;
            for (x, v) in state.positions.iter().zip(&state.velocities) {
                assert!((x.y - 1.0).abs() < 2e-6, "{kind}: the sheet left its plane by {} mm", (x.y - 1.0) * 1e3);
                let unresolved = g * sub + f32::EPSILON / sub;
                assert!(v.y <= 0.0 && -v.y <= unresolved, "{kind}: {} m/s along the normal after the step", v.y);
                let expected = mu * g * dt;
                assert!((v.x - expected).abs() <= mu * unresolved + 1e-6, "{kind}: slides at {} m/s, μ g t = {expected}", v.x);
            }
        }
    }
}
