//! Small-step extended position-based dynamics (XPBD).
//!
//! Chosen as Drape's fast method because it (1) stays stable at any stiffness and step
//! (constraint projection cannot overshoot), (2) takes the brief's own parameters — spring
//! stiffness ks as compliance α = 1/ks and damping kd as the XPBD constraint damping — so
//! switching integrators does not change the material, (3) with many substeps of one sweep
//! each it converges to the true stiffness with very little artificial damping (Macklin et
//! al. 2019, "Small steps in physics simulation"), unlike backward Euler, and (4) it
//! parallelises without atomics by graph colouring, with no factorisation to redo when
//! stiffness, pins or the time step change (projective dynamics would need one).

use glam::Vec3;
use rayon::prelude::*;

use super::xpbd_grid::GridSweep;
use super::xpbd_particles::{Acceleration, Finish, Particles};
use super::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::colouring::Colouring;
use crate::control::{Control, Grab};
use crate::forces::{self, ForceBuffers, ForceSet};
use crate::model::{Layout, Model};
use crate::parallel;
use crate::soa::{SharedSoa, Soa};
use crate::spring::SpringKind;
use crate::state::State;
use crate::tethers::Tethers;

/// XPBD with `substeps` substeps per step and `iterations` coloured Gauss-Seidel sweeps per
/// substep (Macklin, Müller & Chentanez 2016, "XPBD: position-based simulation of compliant
/// constrained dynamics", eq. 18 and 26 with damping γ = α β / h, α = 1/ks, β = kd).
#[derive(Debug, Default)]
pub struct Xpbd {
    buffers: ForceBuffers,
    /// The particles as struct-of-arrays during a step.
    particles: Particles,
    lambda: Vec<f32>,
    /// The springs as this step's constraints, in the model's (colour-sorted) order.
    constraints: Vec<Constraint>,
    /// The vectorised sweep, when the model is a regular grid (see [`GridSweep`]).
    grid: Option<GridSweep>,
    /// The layout `grid` was detected for ([`Model::layout`]).
    layout: Option<Layout>,
    /// Never take the grid path (for comparing the two sweeps).
    generic_only: bool,
    /// Rest length of the shortest structural spring.
    shortest_spring: f32,
}

/// Largest motion of a particle per substep, as a fraction of the shortest spring: measured
/// on the benchmark cloth, 0.3 keeps the whip of its free corner under 7 % stretch at
/// N = 256, where 0.5 lets it reach 33 %.
pub const CFL: f32 = 0.3;

impl Integrator for Xpbd {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Xpbd
    }

    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats {
        self.refresh(model);
        let substeps = params.substeps.max(1).max(self.speed_substeps(model, state, dt)).min(params.max_substeps.max(1));
        let iterations = params.iterations.max(1);
        let h = dt / substeps as f32;
        self.prepare(model, h);
        let env = &model.environment;
        let drag = env.air.density > 0.0 && env.air.drag > 0.0;
        let gravity = Acceleration::Gravity { g: env.gravity, damping: env.air.damping };
        let tethers = params.tethers.then(|| model.tethers());
        self.particles.load(model, state);
        self.predict(model, state, control, drag, h);
        for substep in 0..substeps {
            self.solve(model, control, iterations, tethers, h);
            let last = substep + 1 == substeps;
            let next = (!last && !drag).then_some(gravity);
            self.particles.finish(model, Finish { tethers, h, next });
            if !last && drag {
                self.predict(model, state, control, drag, h);
            }
        }
        self.particles.store(state);
        StepStats { substeps, iterations: substeps * iterations, residual: 0.0 }
    }
}

impl Xpbd {
    /// XPBD that always runs the generic coloured sweep, even on a grid (the default picks
    /// the vectorised grid sweep when it applies; both solve the same constraints).
    pub fn generic() -> Self {
        Xpbd { generic_only: true, ..Xpbd::default() }
    }

    /// True when the last step used the vectorised grid sweep.
    pub fn uses_grid_sweep(&self) -> bool {
        self.grid.is_some()
    }

    /// Substeps that keep every free particle moving less than [`CFL`] of the shortest
    /// spring's rest length per substep: Gauss-Seidel sweeps repair a stretch only as fast
    /// as one spring per sweep, so a fast particle — the tip of a swinging cloth cracks like
    /// a whip — must not outrun its springs within one substep (a CFL condition).
    fn speed_substeps(&self, model: &Model, state: &State, dt: f32) -> u32 {
        let shortest = self.shortest_spring;
        let fastest = state
            .velocities
            .iter()
            .zip(&model.fixed)
            .filter(|(_, fixed)| !**fixed)
            .map(|(v, _)| v.length_squared())
            .fold(0.0f32, f32::max)
            .sqrt();
        let needed = fastest * dt / (CFL * shortest);
        if needed.is_finite() { needed.ceil().min(u32::MAX as f32) as u32 } else { 1 }
    }

    /// What depends only on the model's layout: the grid sweep and the shortest spring,
    /// found again when the model is not the one they were found for.
    fn refresh(&mut self, model: &Model) {
        let layout = model.layout();
        if self.layout != Some(layout) {
            self.grid = if self.generic_only { None } else { GridSweep::detect(model) };
            let structural = model.springs.iter().filter(|s| s.kind == SpringKind::Structural);
            self.shortest_spring = structural.map(|s| s.rest).fold(f32::INFINITY, f32::min);
            self.layout = Some(layout);
        }
    }

    /// Builds this step's constraint records (materials may change between steps).
    fn prepare(&mut self, model: &Model, h: f32) {
        if self.grid.is_some() {
            return;
        }
        self.constraints.resize(model.springs.len(), Constraint::default());
        parallel::for_each_mut(&mut self.constraints, |s, out| *out = Constraint::new(model, s, h));
    }

    /// Starts a substep. With aerodynamic drag the external forces depend on the positions
    /// and velocities, so the state is written out and the forces computed from it first;
    /// otherwise gravity and air damping are applied directly.
    fn predict(&mut self, model: &Model, state: &mut State, control: &Control, drag: bool, h: f32) {
        let env = &model.environment;
        if drag {
            self.particles.store(state);
            forces::accumulate(model, &state.positions, &state.velocities, control, ForceSet::EXTERNAL, &mut self.buffers);
            self.particles.predict(model, Acceleration::Forces(&self.buffers.total), h);
        } else {
            self.particles.predict(model, Acceleration::Gravity { g: env.gravity, damping: env.air.damping }, h);
        }
    }

    /// The substep's constraint sweeps, each followed by the grab; tethers between sweeps
    /// (those after the last sweep are projected by [`Particles::finish`]).
    fn solve(&mut self, model: &Model, control: &Control, iterations: u32, tethers: Option<&Tethers>, h: f32) {
        if self.grid.is_none() {
            self.lambda.resize(model.springs.len(), 0.0);
            self.lambda.fill(0.0);
        }
        let mut grab_lambda = Vec3::ZERO;
        for iteration in 0..iterations {
            let p = &mut self.particles;
            match &mut self.grid {
                Some(grid) => grid.sweep(&mut p.x, &p.previous, &p.inv_mass, &model.materials, h, iteration == 0),
                None => project_springs(model, &self.constraints, &mut p.x, &p.previous, &mut self.lambda),
            }
            if let Some(grab) = control.grab {
                project_grab(&grab, p, &mut grab_lambda, h);
            }
            if let Some(tethers) = tethers.filter(|_| iteration + 1 < iterations) {
                p.project_tethers(model, tethers);
            }
        }
    }
}

/// Springs per parallel task in a sweep (a projection costs tens of nanoseconds).
const SWEEP_CHUNK: usize = 1024;
/// Smallest colour swept in parallel.
const PARALLEL_COLOUR: usize = 4096;

/// One coloured Gauss-Seidel sweep over every spring.
fn project_springs(model: &Model, constraints: &[Constraint], x: &mut Soa, previous: &Soa, lambda: &mut [f32]) {
    let colouring: &Colouring = model.colouring();
    // Shared by the tasks of one colour, whose springs touch pairwise disjoint particles
    // (Colouring guarantees it for every colour but the overflow colour, which runs serially).
    let shared = SharedSoa::new(x);
    let lambda_ptr = SharedLambda(lambda.as_mut_ptr());
    for c in 0..colouring.colour_count() {
        // Model::new stores springs sorted by colour: this colour is a contiguous run.
        let range = colouring.ranges[c] as usize..colouring.ranges[c + 1] as usize;
        let run = |s: usize| {
            // SAFETY: springs of one colour touch disjoint particles and have distinct indices.
            unsafe { constraints[s].project(shared, previous, lambda_ptr, s) }
        };
        // Measured on 2 cores: below ~4096 springs a colour is faster on one thread.
        if range.len() < PARALLEL_COLOUR || Colouring::is_overflow(c) {
            range.for_each(run);
        } else {
            range.into_par_iter().with_min_len(SWEEP_CHUNK).for_each(run);
        }
    }
}

#[derive(Clone, Copy)]
struct SharedLambda(*mut f32);
// SAFETY: each spring index is visited by exactly one task per sweep.
unsafe impl Send for SharedLambda {}
unsafe impl Sync for SharedLambda {}

/// XPBD's update of one distance constraint C = l − L0 with compliance 1/ks and damping kd
/// (Macklin et al. 2016, eq. 18 and 26), multiplied through by ks h² so that ks = 0 is well
/// defined: for d = x_b − x_a, the motion m = (x_b − x_b,prev) − (x_a − x_a,prev) and
/// w = w_a + w_b,
/// Δλ = −(ks h² C + λ + kd h (d/l)·m) / ((ks h² + kd h) w + 1), Δx_a = −w_a (d/l) Δλ,
/// Δx_b = +w_b (d/l) Δλ. Returns (Δλ, Δλ / l); `k` = ks h², `c` = kd h.
///
/// Δλ / l is computed with one division, numerator and denominator multiplied by l:
/// Δλ / l = −((k C + λ) l + c d·m) / (((k + c) w + 1) l²) — the division is what bounds the
/// throughput of a vectorised sweep. Plain scalar code (no branches) so that loops over it
/// vectorise; a zero-length spring has no direction and is left as it is.
#[inline(always)]
pub(super) fn constraint_delta(d: [f32; 3], motion: [f32; 3], rest: f32, k: f32, c: f32, w: f32, lambda: f32) -> (f32, f32) {
    let length_squared = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let length = length_squared.sqrt();
    let along_motion = d[0] * motion[0] + d[1] * motion[1] + d[2] * motion[2];
    let numerator = (k * (length - rest) + lambda) * length + c * along_motion;
    let scale = -numerator / (((k + c) * w + 1.0) * length_squared);
    let scale = if length_squared > 0.0 { scale } else { 0.0 };
    (scale * length, scale)
}

/// A spring as this step's constraint, with what stays fixed during a step gathered in one
/// record (28 bytes, read in order).
#[derive(Clone, Copy, Debug, Default)]
struct Constraint {
    a: u32,
    b: u32,
    wa: f32,
    wb: f32,
    rest: f32,
    /// ks h².
    k: f32,
    /// kd h.
    c: f32,
}

impl Constraint {
    fn new(model: &Model, s: usize, h: f32) -> Self {
        let spring = model.springs[s];
        let (wa, wb) = (model.inv_mass[spring.a as usize], model.inv_mass[spring.b as usize]);
        let m = model.materials.get(spring.kind);
        Constraint { a: spring.a, b: spring.b, wa, wb, rest: spring.rest, k: m.stiffness * h * h, c: m.damping * h }
    }

    /// Projects the constraint once ([`constraint_delta`]).
    ///
    /// # Safety
    /// No other thread may touch this constraint's particles or its λ (index `s`) meanwhile.
    #[inline(always)]
    unsafe fn project(&self, x: SharedSoa, previous: &Soa, lambda: SharedLambda, s: usize) {
        let (a, b) = (self.a as usize, self.b as usize);
        // SAFETY: a and b are in range (model invariant) and exclusively ours (caller's contract).
        let (xa, xb, l) = unsafe { (x.get(a), x.get(b), &mut *lambda.0.add(s)) };
        let d = xb - xa;
        let motion = (xb - previous.get(b)) - (xa - previous.get(a));
        let (delta, scale) = constraint_delta(d.to_array(), motion.to_array(), self.rest, self.k, self.c, self.wa + self.wb, *l);
        *l += delta;
        let step = d * scale;
        // SAFETY: as above.
        unsafe {
            x.set(a, xa - step * self.wa);
            x.set(b, xb + step * self.wb);
        }
    }
}

/// Pulls the grabbed particle towards its target: a zero-length spring of stiffness k and
/// damping c, as a vector XPBD constraint C = x − target.
fn project_grab(grab: &Grab, p: &mut Particles, lambda: &mut Vec3, h: f32) {
    let i = grab.particle as usize;
    let w = p.inv_mass[i];
    if w == 0.0 {
        return;
    }
    let (k, c) = (grab.stiffness * h * h, grab.damping * h);
    let x = p.x.get(i);
    let delta = -(k * (x - grab.target) + *lambda + c * (x - p.previous.get(i))) / ((k + c) * w + 1.0);
    *lambda += delta;
    p.x.set(i, x + delta * w);
}
