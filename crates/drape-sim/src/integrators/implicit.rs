//! The implicit integrators: backward Euler (one linearised step, Baraff & Witkin 1998) and
//! BDF2 with Newton iterations to a tolerance (the method that gives the material's own cloth), on one
//! loop and one multigrid-preconditioned solver.
//!
//! **Time discretisation.** The second-order backward differentiation formula with variable
//! steps (Hairer & Wanner, "Solving ODEs II", §III.5; for cloth Choi & Ko 2002): with
//! ω = h_n / h_{n−1},
//!
//!   x̂ = ((1 + ω)² x_n − ω² x_{n−1}) / (1 + 2ω),  v̂ likewise,  h_e = h (1 + ω) / (1 + 2ω),
//!   v_{n+1} = (x_{n+1} − x̂) / h_e,   M (v_{n+1} − v̂) = h_e f(x_{n+1}, v_{n+1}).
//!
//! ω = 0 is backward Euler: always for [`Method::BackwardEuler`], and for BDF2's first step
//! and for particles the state was changed for from outside (a reset, self-collision). BDF2 damps the stiff stretching
//! modes as backward Euler does, but its error in the slow ones — the swing of the whole
//! cloth — is of second order, so a swinging cloth keeps its energy at the frame step where
//! backward Euler loses much of it.
//!
//! **Solve.** x_{n+1} minimises the incremental potential ½ ‖x − x̂ − h_e v̂‖²_M / h_e² + E(x)
//! (Martin et al. 2011; Gast et al. 2015), E the springs' energy plus the work of the other
//! forces. A Newton iteration solves (c M + h_e D + h_e² K) Δx = h_e² f − M (x − x̂ − h_e v̂)
//! with the exact spring stiffness and damping blocks (transverse term clamped under
//! compression, so the system is positive definite; ∂f/∂x of the damping force left out, as
//! in Baraff & Witkin) and c = 1 + h_e · air damping, by conjugate gradients preconditioned by
//! a multigrid V-cycle ([`crate::solver::multigrid`]) on grids and ropes, by block Jacobi
//! elsewhere. Gravity, air drag and wind are evaluated at each iterate; spring damping, air
//! damping and the grab spring enter the Jacobian.
//!
//! - **Backward Euler** takes one Newton iteration from x_n per substep — Baraff & Witkin's
//!   linearised step, (M + h D + h² K) Δx = h M v_n + h² f(x_n, 0), the damping at v = 0
//!   corrected exactly by h D since it is linear in v — and solves it to `cg_tolerance`
//!   (relative to the larger of ‖b‖ and the cloth's weight h² ‖M g‖). Starting from the
//!   inertial prediction x_n + h v_n instead damps a swing less (reach −0.91 against −0.72 on
//!   the benchmark at N = 32) but tears the benchmark at N = 128 in its third step: a
//!   prediction that stretches the cloth near the pins linearises it where it is stiffest.
//! - **BDF2** iterates from the inertial prediction plus the last substep's acceleration along
//!   gravity, with up to [`LINEAR_ITERATIONS`] CG iterations per Newton iteration (an inexact
//!   Newton method), until the error the iterate is estimated to carry is at most `tolerance`
//!   in both of two measures, or `max_iterations` are spent: the strain of every structural
//!   spring (l / L0), and every particle's position relative to how far the cloth moved in the
//!   substep (at least its free fall, h_e² g), which may be [`MOTION_FACTOR`] times larger —
//!   the second catches the slow, nearly rigid motions (a swing) that change no strain. Each is estimated from the last two iterations'
//!   changes as for a linearly converging iteration ([`remaining_error`]); what the f32
//!   positions cannot resolve is left out. A resting cloth's first guess is
//!   exact (its equilibrium is a fixed point of every iteration), so a cloth at rest hangs at
//!   the material's own stretch however few iterations a step takes. A substep that spends
//!   `max_iterations` without reaching the tolerance makes the next steps take twice as many
//!   substeps (up to [`MAX_SUBSTEP_FACTOR`] times the scene's `substeps`, the least); they
//!   halve again once every substep of a step converges within half of them.

use glam::Vec3;

use super::contact_filter::ContactFilter;
use super::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::contact;
use crate::control::Control;
use crate::forces;
use crate::forces::grid_drag::{FORCE_AND_DAMPING, GridDrag};
use crate::model::{Layout, Model};
use crate::parallel;
use crate::soa::Soa;
use crate::solver::Operator;
use crate::solver::multigrid::{Hierarchy, SystemScale};
use crate::solver::pcg::{self, PcgResult, PcgWorkspace};
use crate::state::State;

/// Most conjugate-gradient iterations per Newton iteration (fewer where the forcing term is
/// met first). A linear solve that stops too early costs Newton iterations and substeps;
/// one that goes on costs CG iterations the next Newton correction would make moot: 6 took
/// fewer iterations and less time than 2 on the benchmark at every size (figures in the
/// commit log).
pub const LINEAR_ITERATIONS: u32 = 6;

/// Relative residual at which a Newton iteration's linear solve stops (an inexact Newton
/// method's forcing term, Eisenstat & Walker 1996): the outer iterations correct the rest.
const FORCING: f32 = 0.25;

/// How much larger than the strain tolerance the position error may be, relative to the
/// substep's motion: with the default tolerance, 3 % of how far the cloth moved. Measured on
/// a hanging cloth's swing (N = 12): 10 keeps its period within 0.3 % of the converged
/// explicit solution's, where the strain measure alone left it 5.7 % slow; 1 and 3 cost two
/// and one and a half times as many iterations on the benchmark for no gain there.
const MOTION_FACTOR: f32 = 10.0;

/// Most times the scene's substeps the adaptive rule may take.
pub const MAX_SUBSTEP_FACTOR: u32 = 64;

/// Which implicit method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// One linearised backward Euler step per substep.
    #[default]
    BackwardEuler,
    /// BDF2, Newton iterations to a tolerance.
    Bdf2,
}

/// An implicit integrator ([`Method`]).
#[derive(Debug, Default)]
pub struct Implicit {
    scheme: Method,
    /// The state one substep back, x_{n−1} and v_{n−1}, and the substep h_{n−1} from it.
    previous: Option<(Soa, Soa, f32)>,
    /// What the last step handed back, to tell a state changed from outside.
    handed: (Vec<Vec3>, Vec<Vec3>),
    /// Multiplier of the scene's substeps chosen by the adaptive rule.
    factor: u32,
    operator: Option<Operator>,
    hierarchy: Option<Hierarchy>,
    /// The layout and fixed particles the operator and hierarchy were built for.
    built: Option<(Layout, Vec<bool>)>,
    /// The state at the start of the substep.
    xn: Soa,
    vn: Soa,
    /// v̂ (fixed particles: their velocity).
    v_hat: Soa,
    /// x − (x̂ + h_e v̂), the iterate's offset from the inertial target, kept apart from x so
    /// that velocities and inertia are computed from small numbers: (x − x̂) / h_e from f32
    /// positions would be quantised to ulp(x) / h_e (a few mm/s at 10 m with h = 1 ms).
    offset: Soa,
    x: Soa,
    v: Soa,
    force: Soa,
    rhs: Soa,
    dx: Soa,
    /// Each triangle's drag and its damping.
    drag: Vec<forces::drag::TriangleDrag>,
    /// On grids, the drag's terms computed by rows of quads, and each particle's.
    grid_drag: Option<GridDrag<FORCE_AND_DAMPING>>,
    drag_terms: [Vec<f32>; FORCE_AND_DAMPING],
    /// Each structural spring's length at the last iterate.
    lengths: Vec<f32>,
    /// Each particle's drag (backward Euler: plus D v_n, its share of the drag's damping
    /// times v_n).
    drag_force: Vec<Vec3>,
    pcg: PcgWorkspace,
    partials: Vec<f64>,
    /// Particles a solve holds where they are ([`Self::strain_error`]: those touching a
    /// collider); empty: none.
    held: Vec<bool>,
    /// Rest length of the shortest structural spring.
    shortest: f32,
    /// The substep's resting contacts, constraints of its solve.
    contacts: ContactFilter,
    /// A product with the system (scratch of the constraints' solve).
    product: Soa,
    /// S (b − A z), the right-hand side of the constraints' solve.
    free_rhs: Soa,
    /// The constraints' prescribed correction z.
    prescribed: Soa,
}

/// What one substep did.
#[derive(Clone, Copy, Debug, Default)]
struct Outcome {
    iterations: u32,
    linear_iterations: u32,
    /// The largest strain change of the last iteration.
    residual: f32,
}

impl Integrator for Implicit {
    fn kind(&self) -> IntegratorKind {
        match self.scheme {
            Method::BackwardEuler => IntegratorKind::BackwardEuler,
            Method::Bdf2 => IntegratorKind::Bdf2,
        }
    }

    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats {
        self.refresh(model, state);
        let factor = self.factor.max(1);
        let least = params.substeps.max(1);
        let substeps = least.saturating_mul(factor).min(params.max_substeps.max(least));
        let h = dt / substeps as f32;
        let max_iterations = params.max_iterations.max(1);
        let mut stats = StepStats { substeps, measured: true, ..StepStats::default() };
        let mut hardest = 0;
        self.xn.load(&state.positions);
        self.vn.load(&state.velocities);
        for _ in 0..substeps {
            let outcome = self.substep(model, control, params, h);
            stats.iterations += outcome.iterations;
            stats.linear_iterations += outcome.linear_iterations;
            stats.residual = stats.residual.max(outcome.residual);
            hardest = hardest.max(outcome.iterations);
        }
        self.xn.store(&mut state.positions);
        self.vn.store(&mut state.velocities);
        self.factor = if self.scheme == Method::BackwardEuler {
            1
        } else if stats.residual > params.tolerance && hardest >= max_iterations {
            (factor * 2).min(MAX_SUBSTEP_FACTOR)
        } else if 2 * hardest <= max_iterations {
            (factor / 2).max(1)
        } else {
            factor
        };
        self.handed.0.clone_from(&state.positions);
        self.handed.1.clone_from(&state.velocities);
        stats
    }

    fn given_planes(&mut self) -> Option<&mut Vec<(u32, crate::contact::RestingPlane)>> {
        Some(self.contacts.given())
    }
}

impl Implicit {
    /// Backward Euler.
    pub fn backward_euler() -> Self {
        Implicit { scheme: Method::BackwardEuler, ..Implicit::default() }
    }

    /// BDF2 with Newton iterations.
    pub fn bdf2() -> Self {
        Implicit { scheme: Method::Bdf2, ..Implicit::default() }
    }

    /// How many times the scene's substeps the next step takes (the adaptive rule).
    pub fn substep_factor(&self) -> u32 {
        self.factor.max(1)
    }

    /// The history the next substep extrapolates from (BDF2's x_{n−1}, v_{n−1}, h_{n−1}; none
    /// before the first step or for backward Euler), in the form [`crate::reference::bdf2_step`] takes.
    pub fn history(&self) -> Option<crate::reference::Bdf2History> {
        let (x, v, step) = self.previous.as_ref().filter(|_| self.scheme == Method::Bdf2)?;
        let (mut positions, mut velocities) = (vec![Vec3::ZERO; x.x.len()], vec![Vec3::ZERO; v.x.len()]);
        x.store(&mut positions);
        v.store(&mut velocities);
        Some(crate::reference::Bdf2History { positions, velocities, step: *step })
    }

    /// How far `end`, where another method took the cloth in a step `dt` from `start`, is from
    /// the material's own cloth: the largest change of a structural spring's strain that one
    /// Newton correction of the backward Euler equations of that step,
    /// M (x − x_n − dt v_n) = dt² f(x, v) with v = (x − x_n) / dt, would make to `end` (the
    /// correction solved as a BDF2 iteration solves its own, by at most `LINEAR_ITERATIONS`
    /// multigrid-preconditioned CG iterations to the forcing term `FORCING`). For a cloth at
    /// rest that is the strain still between it and the material's equilibrium; in motion it
    /// also counts what separates the other method's time discretisation from backward Euler's
    /// at `dt` (chiefly backward Euler's damping of fast stretch waves). Particles touching a
    /// collider are taken as held there (the contact's force is not in the equations), and so
    /// are the particles `also_held` (held by contacts of another kind: a collider's sharp
    /// edges), fixed ones where `end` has them; what f32 positions cannot resolve is left
    /// out, as in BDF2.
    pub fn strain_error(&mut self, model: &Model, control: &Control, start: &State, end: &[Vec3], dt: f32, also_held: &[u32]) -> f32 {
        self.rebuild(model);
        let n = model.particle_count();
        for v in [&mut self.v_hat, &mut self.offset, &mut self.x, &mut self.v, &mut self.dx] {
            v.resize(n);
        }
        self.xn.load(&start.positions);
        self.vn.load(&start.velocities);
        let margin = 0.05 * model.environment.collision.thickness + 1e-5;
        for (i, &e) in end.iter().enumerate().take(n) {
            let (x, v) = (self.xn.get(i), self.vn.get(i));
            self.v_hat.set(i, v);
            self.x.set(i, e);
            self.offset.set(i, if model.fixed[i] { Vec3::ZERO } else { e - x - v * dt });
        }
        let scale = SystemScale { inertia: 1.0 + dt * model.environment.air.damping, damping: dt, stiffness: dt * dt };
        self.lengths.clear();
        self.strain_change(model);
        self.velocities(model, dt);
        self.contacts.clear(); // the particles touching a collider are held whole instead
        self.assemble(model, control, scale, dt);
        let env = &model.environment;
        self.held.clear();
        if env.ground.enabled || env.has_solids() {
            self.held.extend(end.iter().take(n).map(|&e| contact::touching(env, e, margin)));
            for &i in also_held.iter().filter(|&&i| (i as usize) < n) {
                self.held[i as usize] = true;
            }
        }
        self.solve(model, FORCING, 0.0, LINEAR_ITERATIONS);
        self.held.clear();
        let (_, _, rounding) = self.correction(model);
        (self.strain_change(model) - 2.0 * rounding / self.shortest).max(0.0)
    }

    /// Rebuilds the operator and the multigrid hierarchy when the layout or the pins are not
    /// those they were built for (and forgets the history then).
    fn rebuild(&mut self, model: &Model) {
        let fits = self.built.as_ref().is_some_and(|(layout, fixed)| *layout == model.layout() && *fixed == model.fixed);
        if !fits {
            let operator = Operator::for_model(model);
            self.hierarchy = Hierarchy::build(model, &operator);
            self.operator = Some(operator);
            self.built = Some((model.layout(), model.fixed.clone()));
            let structural = model.springs.iter().filter(|s| s.kind == crate::SpringKind::Structural);
            self.shortest = structural.map(|s| s.rest).fold(f32::INFINITY, f32::min);
            if !(self.shortest.is_finite() && self.shortest > 0.0) {
                self.shortest = 1.0;
            }
            self.previous = None;
            self.lengths.clear();
            self.grid_drag = GridDrag::detect(model);
        }
    }

    /// Rebuilds what depends on the layout and the pins ([`Self::rebuild`]), and forgets the
    /// history when the state is not the one the last step handed back.
    fn refresh(&mut self, model: &Model, state: &State) {
        self.rebuild(model);
        let n = model.particle_count();
        if self.handed.0.len() != n || self.handed.1.len() != n {
            self.previous = None;
            return;
        }
        // A particle moved from outside since the last step (by self-collision, a reset or the
        // user) gets the history of a particle that was moving as it now does, as after a
        // contact: x_{n−1} = x_n − h v_n, v_{n−1} = v_n.
        if let Some(history) = self.previous.as_mut() {
            for i in 0..n {
                let (x, v) = (state.positions[i], state.velocities[i]);
                if !model.fixed[i] && (x != self.handed.0[i] || v != self.handed.1[i]) {
                    restart_history(history, i, x, v);
                }
            }
        }
    }

    fn substep(&mut self, model: &Model, control: &Control, params: &IntegrationParameters, h: f32) -> Outcome {
        let n = model.particle_count();
        for v in [&mut self.v_hat, &mut self.offset, &mut self.x, &mut self.v, &mut self.dx] {
            v.resize(n);
        }
        let he = self.predict(model, h);
        self.contacts.find(model, &self.xn, &self.vn, super::impacts(model, h, he).resting_speed);
        let scale = SystemScale { inertia: 1.0 + he * model.environment.air.damping, damping: he, stiffness: he * he };
        let mut outcome = Outcome::default();
        match self.scheme {
            Method::BackwardEuler => {
                // One linearised step, solved to the CG tolerance.
                self.velocities(model, he);
                self.assemble(model, control, scale, he);
                let floor = (he * he) as f64 * self.weight(model);
                self.contacts.select(&self.x, &self.rhs);
                let result = self.solve(model, params.cg_tolerance, floor, params.cg_max_iterations.max(1));
                self.contacts.update(&self.product);
                outcome =
                    Outcome { iterations: result.iterations, linear_iterations: result.iterations, residual: result.relative_residual };
            }
            Method::Bdf2 => {
                self.strain_change(model);
                let (mut last_change, mut last_step) = (f32::INFINITY, f32::INFINITY);
                let floor = he * he * model.environment.gravity.length();
                loop {
                    self.velocities(model, he);
                    self.assemble(model, control, scale, he);
                    if outcome.iterations == 0 {
                        self.contacts.select(&self.x, &self.rhs);
                    }
                    outcome.linear_iterations += self.solve(model, FORCING, 0.0, LINEAR_ITERATIONS).iterations;
                    outcome.iterations += 1;
                    self.contacts.update(&self.product);
                    let (step, motion, rounding) = self.correction(model);
                    // What f32 positions cannot resolve does not count (a tolerance below it
                    // could never be met).
                    let change = (self.strain_change(model) - 2.0 * rounding / self.shortest).max(0.0);
                    let step = (step - rounding).max(0.0);
                    let moved = remaining_error(step, last_step) / motion.max(floor) / MOTION_FACTOR;
                    outcome.residual = remaining_error(change, last_change).max(moved);
                    (last_change, last_step) = (change, step);
                    if outcome.residual <= params.tolerance || outcome.iterations >= params.max_iterations.max(1) {
                        break;
                    }
                }
            }
        }
        self.velocities(model, he);
        // The history, then the new state, then contacts.
        let previous = self.previous.get_or_insert_with(Default::default);
        previous.0.clone_from(&self.xn);
        previous.1.clone_from(&self.vn);
        previous.2 = h;
        std::mem::swap(&mut self.xn, &mut self.x);
        std::mem::swap(&mut self.vn, &mut self.v);
        self.contacts.respond(model, &self.xn, &mut self.vn, h, he, |i, x, v| restart_history(previous, i, x, v));
        self.collide(model, h, he);
        outcome
    }

    /// Contacts of the new state (friction scaled to the substep's time, see
    /// [`contact::resolve_particle_scaled`]). A contact is an impulse that BDF2's two-step history knows
    /// nothing of (extrapolating through it would bounce a particle off the ground with the
    /// sum of its incoming and outgoing speeds), so a particle that a contact moves gets the
    /// history of a particle that was moving as it now does: x_{n−1} = x_n − h v_n,
    /// v_{n−1} = v_n.
    fn collide(&mut self, model: &Model, h: f32, he: f32) {
        let env = &model.environment;
        if !(env.ground.enabled || env.has_solids()) {
            return;
        }
        let resting = super::impacts(model, h, he);
        let history = self.previous.as_mut().expect("the history is recorded before contacts");
        for i in 0..model.particle_count() {
            let (x, v) = (self.xn.get(i), self.vn.get(i));
            if model.fixed[i] || !contact::may_touch(env, x) {
                continue;
            }
            let (mut after_x, mut after_v) = (x, v);
            contact::resolve_particle_scaled(env, &mut after_x, &mut after_v, resting, h / he);
            if (after_x, after_v) != (x, v) {
                self.xn.set(i, after_x);
                self.vn.set(i, after_v);
                restart_history(history, i, after_x, after_v);
            }
        }
    }

    /// x̂, x̂ + h_e v̂ and the initial guess for a substep h; returns h_e.
    fn predict(&mut self, model: &Model, h: f32) -> f32 {
        // Backward Euler keeps no history: every step is a first step.
        let previous = self.previous.as_ref().filter(|_| self.scheme == Method::Bdf2);
        let (omega, h_prev) = match previous {
            Some((_, _, h_prev)) => (h / h_prev, *h_prev),
            None => (0.0, h),
        };
        let (a, b) = ((1.0 + omega).powi(2) / (1.0 + 2.0 * omega), omega * omega / (1.0 + 2.0 * omega));
        let he = h * (1.0 + omega) / (1.0 + 2.0 * omega);
        let g = model.environment.gravity;
        let g2 = g.length_squared();
        let (xn, vn) = (&self.xn, &self.vn);
        for i in 0..model.particle_count() {
            let (x, v) = (xn.get(i), vn.get(i));
            if model.fixed[i] {
                // Fixed particles move on with the velocity that brings them to their targets.
                self.v_hat.set(i, v);
                self.offset.set(i, Vec3::ZERO);
                self.x.set(i, x + v * h);
                continue;
            }
            let (x_hat, v_hat, along) = match previous {
                Some((xp, vp, _)) => {
                    // The last substep's acceleration along gravity, between 0 and g, starts
                    // the iterations (Chen et al. 2024, "Vertex block descent", §3.4): a falling
                    // cloth starts in free fall, a resting one exactly where it rests.
                    let acceleration = (v - vp.get(i)) / h_prev;
                    let along = if g2 > 0.0 { g * (acceleration.dot(g) / g2).clamp(0.0, 1.0) } else { Vec3::ZERO };
                    (x * a - xp.get(i) * b, v * a - vp.get(i) * b, along)
                }
                None if self.scheme == Method::BackwardEuler => (x, v, Vec3::ZERO),
                None => (x, v, g),
            };
            // Backward Euler starts from x_n itself (offset −h v_n): one Newton iteration from
            // there is Baraff & Witkin's step, with the stiffness of the state it starts from.
            let offset = if self.scheme == Method::BackwardEuler { -v * he } else { along * (he * he) };
            self.v_hat.set(i, v_hat);
            self.offset.set(i, offset);
            self.x.set(i, x_hat + v_hat * he + offset);
        }
        he
    }

    /// v(x) = (x − x̂) / h_e = v̂ + offset / h_e for free particles; fixed ones keep v̂.
    fn velocities(&mut self, model: &Model, he: f32) {
        for (v, (offset, v_hat)) in [
            (&mut self.v.x, (&self.offset.x, &self.v_hat.x)),
            (&mut self.v.y, (&self.offset.y, &self.v_hat.y)),
            (&mut self.v.z, (&self.offset.z, &self.v_hat.z)),
        ] {
            parallel::for_each_mut(v, |i, v| *v = if model.fixed[i] { v_hat[i] } else { v_hat[i] + offset[i] / he });
        }
    }

    /// The system at the current iterate and its right-hand side h_e² f − M (x − x̂ − h_e v̂).
    fn assemble(&mut self, model: &Model, control: &Control, scale: SystemScale, he: f32) {
        let operator = self.operator.as_mut().expect("refresh builds the operator");
        operator.assemble(model, &self.x, Some(&self.v), scale, Some(&mut self.force));
        let drag = forces::drag_on(model);
        if drag {
            // Drag is not in the forces of the operator: backward Euler's one iteration takes
            // it at v_n (an explicit force, as in Baraff & Witkin), BDF2 at each iterate.
            // A third of each triangle's force and of its damping in the normal direction to
            // each corner; the damping goes into the system, so that a light cloth in a strong
            // wind is as stable as the springs are (explicit drag needs h below
            // 2 m / (rho c_d A |u|)). Backward Euler also linearises the drag about v_n, where
            // it was evaluated: f(v_n) − D (v − v_n) at v = v(x_n) = 0 adds D v_n.
            self.drag_force.clear();
            self.drag_force.resize(model.particle_count(), Vec3::ZERO);
            if self.grid_drag.is_some() {
                self.quad_drag(model, control.wind_velocity, he);
            } else {
                self.triangle_drag(model, control.wind_velocity, he);
            }
        }
        self.finish_assembly(model, control, scale, he, drag);
    }

    /// The drag's share of [`Self::assemble`] on a grid: each particle's terms summed by rows
    /// of quads ([`GridDrag`]; the same terms as [`Self::triangle_drag`]'s, in another order).
    fn quad_drag(&mut self, model: &Model, wind: Vec3, he: f32) {
        let (Some(operator), Some(grid_drag)) = (self.operator.as_mut(), self.grid_drag.as_mut()) else { return };
        let backward_euler = self.scheme == Method::BackwardEuler;
        let v = if backward_euler { &mut self.v_hat } else { &mut self.v };
        grid_drag.per_particle(&mut self.x, v, wind, model.environment.air, &mut self.drag_terms);
        let (terms, diagonal) = (&self.drag_terms, operator.diagonal_mut());
        for (i, force) in self.drag_force.iter_mut().enumerate() {
            let [xx, yy, zz, xy, xz, yz] = std::array::from_fn(|k| terms[3 + k][i]);
            diagonal.accumulate(i, [xx, yy, zz, xy, xz, yz].map(|e| he * e));
            *force = Vec3::new(terms[0][i], terms[1][i], terms[2][i]);
            if backward_euler {
                let u = self.v_hat.get(i);
                *force += Vec3::new(xx * u.x + xy * u.y + xz * u.z, xy * u.x + yy * u.y + yz * u.z, xz * u.x + yz * u.y + zz * u.z);
            }
        }
    }

    /// The drag's share of [`Self::assemble`] triangle by triangle (meshes).
    fn triangle_drag(&mut self, model: &Model, wind: Vec3, he: f32) {
        let operator = self.operator.as_mut().expect("refresh builds the operator");
        let v = if self.scheme == Method::BackwardEuler { &self.v_hat } else { &self.v };
        let x = &self.x;
        self.drag.resize(model.triangles.len(), Default::default());
        parallel::for_each_mut(&mut self.drag, |t, d| {
            *d = forces::drag_terms(model, t, wind, |i| x.get(i), |i| v.get(i)).unwrap_or_default()
        });
        let diagonal = operator.diagonal_mut();
        for (t, terms) in model.triangles.iter().zip(&self.drag) {
            let (n, c) = (terms.normal, terms.damping / 3.0);
            let block = [n.x * n.x, n.y * n.y, n.z * n.z, n.x * n.y, n.x * n.z, n.y * n.z].map(|e| he * c * e);
            for i in t.map(|i| i as usize) {
                diagonal.accumulate(i, block);
                self.drag_force[i] += terms.force / 3.0;
                if self.scheme == Method::BackwardEuler {
                    self.drag_force[i] += c * n.dot(self.v_hat.get(i)) * n;
                }
            }
        }
    }

    /// The rest of [`Self::assemble`]: the diagonal's inertia and grab, and the right-hand side.
    fn finish_assembly(&mut self, model: &Model, control: &Control, scale: SystemScale, he: f32, drag: bool) {
        let operator = self.operator.as_mut().expect("refresh builds the operator");
        operator.diagonal_mut().finish(|i| model.mass[i] * scale.inertia);
        let grab = control.grab.filter(|g| !model.fixed[g.particle as usize]);
        if let Some(grab) = grab {
            operator.diagonal_mut().add(grab.particle as usize, he * grab.damping + he * he * grab.stiffness);
        }
        let env = &model.environment;
        self.rhs.resize(model.particle_count());
        let (x, v, offset, force) = (&self.x, &self.v, &self.offset, &self.force);
        for i in 0..model.particle_count() {
            if model.fixed[i] {
                self.rhs.set(i, Vec3::ZERO);
                continue;
            }
            let m = model.mass[i];
            // The drag here is per particle (with backward Euler's D v_n), so it is added apart.
            let elements = forces::element_forces(model, i, force.get(i), None, grab.as_ref(), x.get(i), v.get(i));
            let drag_force = if drag { self.drag_force[i] } else { Vec3::ZERO };
            let f = forces::body_force(env, m, v.get(i)) + elements + drag_force;
            self.rhs.set(i, f * (he * he) - offset.get(i) * m);
        }
        if let Some(hierarchy) = &mut self.hierarchy {
            hierarchy.assemble(self.operator.as_ref().expect("refresh builds the operator"), scale);
        }
    }

    /// ‖M g‖ over the free particles.
    fn weight(&self, model: &Model) -> f64 {
        let m2: f64 = model.mass.iter().zip(&model.fixed).filter(|(_, f)| !**f).map(|(&m, _)| (m as f64).powi(2)).sum();
        (m2 * model.environment.gravity.length_squared() as f64).sqrt()
    }

    /// One Newton correction: Δx from the system to a residual of `tolerance` relative to the
    /// larger of ‖b‖ and `floor`, in at most `iterations` CG iterations; x += Δx.
    fn solve(&mut self, model: &Model, tolerance: f32, floor: f64, iterations: u32) -> PcgResult {
        if !self.contacts.is_empty() {
            self.contacts.fit_diagonal(self.operator.as_mut().expect("refresh builds the operator").diagonal_mut());
        }
        let operator = self.operator.as_ref().expect("refresh builds the operator");
        let n = model.particle_count();
        self.dx.zero(n);
        // The resting contacts' prescribed corrections z: the free part y solves
        // S A S y = S (b − A z), and Δx = z + y ([`ContactFilter`]).
        let contacts = &mut self.contacts;
        self.product.resize(n);
        if !contacts.is_empty() {
            contacts.prescribe(&self.x, &mut self.dx);
            operator.apply(model, &self.dx, &mut self.product);
            self.free_rhs.clone_from(&self.rhs);
            let (b, az) = (&mut self.free_rhs, &self.product);
            for (b, az) in [(&mut b.x, &az.x), (&mut b.y, &az.y), (&mut b.z, &az.z)] {
                parallel::for_each_mut(b, |i, b| *b -= az[i]);
            }
            contacts.record(&self.free_rhs);
            contacts.filter(&mut self.free_rhs);
            std::mem::swap(&mut self.dx, &mut self.prescribed); // z kept aside; y starts at 0
            self.dx.zero(n);
        }
        let contacts = &self.contacts;
        // Held particles: their rows and columns filtered out of every vector the iteration
        // forms (Baraff & Witkin 1998, §5.3), so their correction stays zero.
        let held = &self.held;
        let filter = |v: &mut Soa| {
            for (i, _) in held.iter().enumerate().filter(|(_, h)| **h) {
                v.set(i, Vec3::ZERO);
            }
            contacts.filter(v);
        };
        for (i, _) in held.iter().enumerate().filter(|(_, h)| **h) {
            self.rhs.set(i, Vec3::ZERO);
        }
        let rhs = if contacts.is_empty() { &self.rhs } else { &self.free_rhs };
        let mut apply = |p: &Soa, q: &mut Soa| {
            operator.apply(model, p, q);
            filter(q);
        };
        let result = match &mut self.hierarchy {
            Some(hierarchy) => {
                let mut v_cycle = |r: &Soa, z: &mut Soa| {
                    hierarchy.precondition_filtered(model, operator, &filter, r, z);
                    filter(z);
                };
                pcg::solve(&mut apply, &mut v_cycle, rhs, &mut self.dx, tolerance, floor, iterations, &mut self.pcg)
            }
            None => {
                let mut jacobi = |r: &Soa, z: &mut Soa| {
                    operator.diagonal().jacobi(1.0, r, z);
                    filter(z);
                };
                pcg::solve(&mut apply, &mut jacobi, rhs, &mut self.dx, tolerance, floor, iterations, &mut self.pcg)
            }
        };
        if !self.contacts.is_empty() {
            // A y for the constraints' forces, then Δx = z + y.
            operator.apply(model, &self.dx, &mut self.product);
            let z = &self.prescribed;
            for (dx, z) in [(&mut self.dx.x, &z.x), (&mut self.dx.y, &z.y), (&mut self.dx.z, &z.z)] {
                parallel::for_each_mut(dx, |i, dx| *dx += z[i]);
            }
        }
        for (x, (offset, dx)) in [
            (&mut self.x.x, (&mut self.offset.x, &self.dx.x)),
            (&mut self.x.y, (&mut self.offset.y, &self.dx.y)),
            (&mut self.x.z, (&mut self.offset.z, &self.dx.z)),
        ] {
            parallel::for_each_mut(x, |i, x| *x += dx[i]);
            parallel::for_each_mut(offset, |i, o| *o += dx[i]);
        }
        result
    }

    /// The largest Newton correction of a free particle, how far the free particles have
    /// moved in the substep (both the largest over the particles), and the rounding of the
    /// positions (4 ulp of the largest coordinate), m.
    fn correction(&mut self, model: &Model) -> (f32, f32, f32) {
        let (dx, x, xn) = (&self.dx, &self.x, &self.xn);
        let step = parallel::max(dx.x.len(), &mut self.partials, |i| if model.fixed[i] { 0.0 } else { dx.get(i).length_squared() as f64 });
        let moved =
            parallel::max(
                x.x.len(),
                &mut self.partials,
                |i| if model.fixed[i] { 0.0 } else { (x.get(i) - xn.get(i)).length_squared() as f64 },
            );
        let largest = parallel::max(x.x.len(), &mut self.partials, |i| x.get(i).abs().max_element() as f64);
        (step.sqrt() as f32, moved.sqrt() as f32, 4.0 * f32::EPSILON * largest as f32)
    }

    /// The largest change of a structural spring's strain since the last call.
    fn strain_change(&mut self, model: &Model) -> f32 {
        match self.operator.as_ref().expect("refresh builds the operator") {
            Operator::Grid(grid) => grid.strain_change(&self.x, &mut self.lengths),
            Operator::Springs(_) => {
                let fresh = self.lengths.len() != model.springs.len();
                self.lengths.resize(model.springs.len(), 0.0);
                let mut worst = 0.0f32;
                for (s, last) in model.springs.iter().zip(&mut self.lengths) {
                    if s.kind != crate::SpringKind::Structural {
                        continue;
                    }
                    let l = self.x.get(s.a as usize).distance(self.x.get(s.b as usize));
                    worst = worst.max(((l - *last) / s.rest).abs());
                    *last = l;
                }
                if fresh { f32::INFINITY } else { worst }
            }
        }
    }
}

/// The error left after an iteration that changed its measure by `change`, the one before by
/// `last`: for an iteration converging linearly with rate ρ = change / last, the rest of the
/// geometric series, change · ρ / (1 − ρ) (Aitken's estimate), with ρ at most [`MAX_RATE`];
/// at least the change itself (after the first iteration, or while the changes grow).
fn remaining_error(change: f32, last: f32) -> f32 {
    let rate = change / last;
    if !(rate.is_finite() && rate < 1.0) {
        return change;
    }
    let rate = rate.min(MAX_RATE);
    change.max(change * rate / (1.0 - rate))
}

/// Largest convergence rate [`remaining_error`] assumes (a rate near 1 would make every
/// estimate unbounded).
const MAX_RATE: f32 = 0.9;

/// Gives particle `i` of the BDF2 history (x_{n−1}, v_{n−1}, h_{n−1}) the past of a particle
/// that was moving as it now does, x_{n−1} = x − h_{n−1} v, v_{n−1} = v: after a contact, or
/// a change from outside the integrator, extrapolating through the real past would be wrong.
fn restart_history(history: &mut (Soa, Soa, f32), i: usize, x: Vec3, v: Vec3) {
    history.0.set(i, x - v * history.2);
    history.1.set(i, v);
}
