//! Plain reference steps: the loop every integrator follows — compute forces, integrate,
//! collide, apply constraints — written once per method over the generic model, with arrays
//! of vectors and one loop per stage: no struct-of-arrays, no grid passes, no scheduler, no
//! SIMD. This is the place to read what a step does; the fast paths in
//! [`crate::integrators`] are tested against these steps (`tests/reference.rs`): bit for bit
//! where they do the same arithmetic in the same order (a cloth given as a mesh), within a
//! derived tolerance where they sum the spring forces in another order (a grid's vectorised
//! passes).
//!
//! Backward Euler's reference solves its linear system with plain conjugate gradients in
//! f64 (no preconditioner, no struct-of-arrays): the fast path (multigrid-preconditioned, f32)
//! agrees within the two solves' residuals and the rounding of the system, a bound the test
//! derives from [`LinearSolve`]. BDF2's reference ([`bdf2_step`]) iterates Newton's method on
//! the same equations with that solve to the positions' rounding; the fast path, stopping at
//! its tolerance, agrees within the error that tolerance allows. Both take the particles
//! resting on a surface into their solves as constraints, as the fast paths do
//! ([`crate::integrators::contact_filter`]: which particles, their planes and the active
//! set's rules are that module's; the filtered solve is plain CG here).

use glam::{DVec3, Mat3, Vec3};

use crate::contact;
use crate::control::Control;
use crate::forces::spring::{SpringFrame, damping_block, outer, stiffness_block};
use crate::forces::{self, ForceBuffers, ForceSet};
use crate::integrators::contact_filter::ContactFilter;
use crate::integrators::{constraint_delta, grab_delta, impacts};
use crate::model::Model;
use crate::soa::Soa;
use crate::state::State;

/// `substeps` substeps of forward (`symplectic = false`) or symplectic Euler over `dt`:
/// a = f(x, v) / m, then forward: x += h v, v += h a; symplectic: v += h a, x += h v; then
/// contacts. Fixed particles move with their velocity and are not accelerated.
pub fn explicit_step(model: &Model, state: &mut State, control: &Control, symplectic: bool, dt: f32, substeps: u32) {
    let h = dt / substeps.max(1) as f32;
    let State { positions: x, velocities: v, .. } = state;
    let mut springs = vec![Vec3::ZERO; model.springs.len()];
    let mut drag = vec![Vec3::ZERO; model.triangles.len()];
    for _ in 0..substeps.max(1) {
        // 1. Forces: each spring's on its first particle, each triangle's drag share.
        for (s, f) in springs.iter_mut().enumerate() {
            *f = forces::spring_force(model, s, |i| x[i], |i| v[i]);
        }
        let drag_on = forces::drag_on(model);
        if drag_on {
            for (t, f) in drag.iter_mut().enumerate() {
                *f = forces::drag_share(model, t, control.wind_velocity, |i| x[i], |i| v[i]);
            }
        }
        // 2. Integrate, gathering each particle's forces.
        for i in 0..model.particle_count() {
            let dv = if model.fixed[i] {
                Vec3::ZERO
            } else {
                let elements = forces::element_forces(
                    model,
                    i,
                    forces::gather_springs(model, &springs, i),
                    drag_on.then_some(&drag[..]),
                    control.grab.as_ref(),
                    x[i],
                    v[i],
                );
                (forces::body_force(&model.environment, model.mass[i], v[i]) + elements) * (model.inv_mass[i] * h)
            };
            if symplectic {
                v[i] += dv;
                x[i] += v[i] * h;
            } else {
                (x[i], v[i]) = (x[i] + v[i] * h, v[i] + dv);
            }
        }
        // 3. Collide.
        contact::resolve(&model.environment, &model.fixed, x, v, impacts(model, h, h));
    }
}

/// `substeps` XPBD substeps over `dt` with `iterations` Gauss–Seidel sweeps each (Macklin et
/// al. 2016, 2019), without tethers: predict x* = x + h v + h² a_ext; project every spring
/// (in the model's order, which is colour by colour) and the grab, `iterations` times; then
/// v += (x − x*) / h and contacts.
pub fn xpbd_step(model: &Model, state: &mut State, control: &Control, dt: f32, substeps: u32, iterations: u32) {
    let h = dt / substeps.max(1) as f32;
    let n = model.particle_count();
    let (mut previous, mut predicted) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    let mut lambda = vec![0.0f32; model.springs.len()];
    let mut buffers = ForceBuffers::default();
    let env = &model.environment;
    for _ in 0..substeps.max(1) {
        // 1. Forces from outside the cloth (springs and grab are constraints here).
        let drag_on = forces::drag_on(model);
        if drag_on {
            forces::accumulate(model, &state.positions, &state.velocities, control, ForceSet::EXTERNAL, &mut buffers);
        }
        // 2. Integrate: the inertial prediction.
        let State { positions: x, velocities: v, .. } = &mut *state;
        for i in 0..n {
            if !model.fixed[i] {
                let dv = if drag_on { buffers.total[i] * (model.inv_mass[i] * h) } else { (env.gravity - env.air.damping * v[i]) * h };
                v[i] += dv;
            }
            (previous[i], x[i]) = (x[i], x[i] + v[i] * h);
            predicted[i] = x[i];
        }
        // 3. Constraints.
        let mut grab_lambda = Vec3::ZERO;
        for iteration in 0..iterations.max(1) {
            for (s, spring) in model.springs.iter().enumerate() {
                let (a, b) = (spring.a as usize, spring.b as usize);
                let (wa, wb) = (model.inv_mass[a], model.inv_mass[b]);
                let m = model.materials.get(spring.kind);
                let d = x[b] - x[a];
                let motion = (x[b] - previous[b]) - (x[a] - previous[a]);
                let start = if iteration == 0 { 0.0 } else { lambda[s] };
                let (k, c) = (m.stiffness * h * h, m.damping * h);
                let (delta, scale) = constraint_delta(d.to_array(), motion.to_array(), spring.rest, k, c, wa + wb, start);
                lambda[s] = start + delta;
                (x[a], x[b]) = (x[a] - d * scale * wa, x[b] + d * scale * wb);
            }
            if let Some(grab) = control.grab.filter(|g| model.inv_mass.get(g.particle as usize).is_some_and(|&w| w > 0.0)) {
                let i = grab.particle as usize;
                let w = model.inv_mass[i];
                let delta = grab_delta(&grab, x[i], previous[i], grab_lambda, w, h);
                grab_lambda += delta;
                x[i] += delta * w;
            }
        }
        // 4. Velocities from the constraints' corrections; collide.
        for i in 0..n {
            if !model.fixed[i] {
                v[i] += (x[i] - predicted[i]) / h;
            }
        }
        contact::resolve(env, &model.fixed, x, v, impacts(model, h, h));
    }
}

/// What the linear solve of a [`backward_euler_step`] substep (the last one) worked with, for
/// bounding how far another solve of the same system may land from it.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearSolve {
    /// CG iterations taken.
    pub iterations: u32,
    /// ‖b‖₂ of the system A Δx = b.
    pub rhs_norm: f64,
    /// ‖Δx‖₂ of the solution.
    pub solution_norm: f64,
    /// max over the rows of Σ|A_ij| (≥ ‖A‖₂, A being symmetric).
    pub matrix_norm: f64,
    /// min over the free particles of m (≤ λ_min(A): A = M (1 + h c) + positive semi-definite
    /// terms).
    pub smallest_mass: f64,
    /// ‖b − A Δx‖₂ / ‖b‖₂ reached.
    pub relative_residual: f64,
}

/// `substeps` linearised backward Euler substeps over `dt` (Baraff & Witkin 1998): with
/// forces f at x_n (the free particles' velocities taken as zero, as damping is linear in v;
/// drag at v_n, linearised about it), stiffness K = −∂f/∂x and damping D = −∂f/∂v,
/// solve (M (1 + h c_air) + h D + h² K) Δx = h² f + h M v_n for the free particles, then
/// x = x_n + Δx, v = Δx / h; fixed particles move with their velocity. Then contacts. The
/// linear solve stops at a relative residual `tolerance` (plain CG, at most 100 000
/// iterations).
pub fn backward_euler_step(model: &Model, state: &mut State, control: &Control, dt: f32, substeps: u32, tolerance: f64) -> LinearSolve {
    let h = dt / substeps.max(1) as f32;
    let mut report = LinearSolve::default();
    for _ in 0..substeps.max(1) {
        let (x, v) = (&state.positions, &state.velocities);
        // The iterate x = x_n is the velocity (x − x_n) / h = 0 for the free particles.
        let u: Vec<Vec3> = (0..x.len()).map(|i| if model.fixed[i] { v[i] } else { Vec3::ZERO }).collect();
        let (system, f) = implicit_system(model, x, &u, Drag::LinearisedAbout(v), control, h);
        let b =
            (0..x.len()).map(|i| if model.fixed[i] { Vec3::ZERO } else { f[i] * (h * h) + v[i] * (model.mass[i] * h) }).collect::<Vec<_>>();
        let mut contacts = ContactFilter::default();
        contacts.find(model, &soa(x), &soa(v), impacts(model, h, h).resting_speed);
        contacts.select(&soa(x), &soa(&b));
        let (dx, solve, ay) = system.solve_constrained(&b, &mut contacts, x, tolerance);
        report = solve;
        contacts.update(&soa(&ay));
        let State { positions: x, velocities: v, .. } = &mut *state;
        for i in 0..model.particle_count() {
            if model.fixed[i] {
                x[i] += v[i] * h;
            } else {
                x[i] += dx[i];
                v[i] = dx[i] / h;
            }
        }
        let mut velocities = soa(v);
        contacts.respond(model, &soa(x), &mut velocities, h, h, |_, _, _| {});
        velocities.store(v);
        contact::resolve(&model.environment, &model.fixed, x, v, impacts(model, h, h));
    }
    report
}

/// BDF2's history: the state one substep back, x_{n−1} and v_{n−1}, and that substep h_{n−1}.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bdf2History {
    /// x_{n−1}.
    pub positions: Vec<Vec3>,
    /// v_{n−1}.
    pub velocities: Vec<Vec3>,
    /// h_{n−1}, s.
    pub step: f32,
}

/// What a [`bdf2_step`]'s Newton iterations did (over all its substeps).
#[derive(Clone, Copy, Debug, Default)]
pub struct NewtonSolve {
    /// Newton iterations taken, over the substeps.
    pub iterations: u32,
    /// The largest correction of a free particle in a substep's last Newton iteration, the
    /// largest over the substeps, m: an iteration converging quadratically leaves less.
    pub last_correction: f32,
    /// Whether every substep's corrections came down to the positions' rounding.
    pub converged: bool,
}

/// `substeps` variable-step BDF2 substeps over `dt` (Hairer & Wanner II §III.5), solved by
/// Newton's method to the positions' rounding. With ω = h / h_{n−1} (0 without a history:
/// backward Euler), x̂ = ((1 + ω)² x_n − ω² x_{n−1}) / (1 + 2ω), v̂ likewise and
/// h_e = h (1 + ω) / (1 + 2ω), x_{n+1} solves
///
///   G(x) = h_e² f(x, v(x)) − M (x − x̂ − h_e v̂) = 0,  v(x) = (x − x̂) / h_e,
///
/// f the springs (with their damping), gravity, air damping, drag and wind, and the grab.
/// Each Newton iteration solves (M (1 + h_e c_air) + h_e D + h_e² K) Δx = G(x) (the exact
/// spring blocks, the drag's normal damping; the drag's and damping's ∂/∂x left out, which
/// changes the iterations' path, not the root) by plain CG to `tolerance` in f64, from
/// x = x̂ + h_e v̂ plus the last substep's acceleration along gravity (clamped to [0, g]; g
/// without a history) times h_e², as the fast path starts, until the correction is within 4 ulp of the largest coordinate (at most 100
/// iterations). The iterate is kept as its offset from x̂ + h_e v̂, so that v(x) is computed
/// from small numbers. Fixed particles move with their velocity. Then contacts, friction
/// scaled by h / h_e; a particle that a contact moved gets the history of a particle that was
/// moving as it now does, x_{n−1} = x − h v, v_{n−1} = v (BDF2 must not extrapolate through
/// the impulse).
pub fn bdf2_step(
    model: &Model,
    state: &mut State,
    history: &mut Option<Bdf2History>,
    control: &Control,
    dt: f32,
    substeps: u32,
    tolerance: f64,
) -> NewtonSolve {
    let h = dt / substeps.max(1) as f32;
    let n = model.particle_count();
    let mut report = NewtonSolve { converged: true, ..NewtonSolve::default() };
    for _ in 0..substeps.max(1) {
        // 1. Predict: x̂, v̂, h_e from the history.
        let (omega, previous) = match history.as_ref() {
            Some(past) => (h / past.step, Some(past)),
            None => (0.0, None),
        };
        let (a, b) = ((1.0 + omega).powi(2) / (1.0 + 2.0 * omega), omega * omega / (1.0 + 2.0 * omega));
        let he = h * (1.0 + omega) / (1.0 + 2.0 * omega);
        let (xn, vn) = (&state.positions, &state.velocities);
        let extrapolate = |now: &[Vec3], past: fn(&Bdf2History) -> &Vec<Vec3>, i: usize| match previous {
            Some(p) => now[i] * a - past(p)[i] * b,
            None => now[i],
        };
        let v_hat: Vec<Vec3> = (0..n).map(|i| if model.fixed[i] { vn[i] } else { extrapolate(vn, |p| &p.velocities, i) }).collect();
        let target: Vec<Vec3> =
            (0..n).map(|i| if model.fixed[i] { xn[i] + vn[i] * h } else { extrapolate(xn, |p| &p.positions, i) + v_hat[i] * he }).collect();
        // 2. Newton iterations on G(x) = 0 over the offset x − (x̂ + h_e v̂).
        // The first iterate: the prediction plus the last substep's acceleration along
        // gravity, clamped to [0, g] (g without a history), as the fast path starts — which
        // resting contacts the solve takes is decided there ([`ContactFilter::select`]).
        let g = model.environment.gravity;
        let g2 = g.length_squared();
        let along = |i: usize| match previous {
            Some(p) if g2 > 0.0 => g * (((vn[i] - p.velocities[i]) / p.step).dot(g) / g2).clamp(0.0, 1.0),
            Some(_) => Vec3::ZERO,
            None => g,
        };
        let mut offset: Vec<Vec3> = (0..n).map(|i| if model.fixed[i] { Vec3::ZERO } else { along(i) * (he * he) }).collect();
        let mut x: Vec<Vec3> = (0..n).map(|i| target[i] + offset[i]).collect();
        let mut v = v_hat.clone();
        let (mut converged, mut last) = (false, 0.0f32);
        let mut contacts = ContactFilter::default();
        contacts.find(model, &soa(xn), &soa(vn), impacts(model, h, he).resting_speed);
        for iteration in 0..100 {
            for i in (0..n).filter(|&i| !model.fixed[i]) {
                v[i] = v_hat[i] + offset[i] / he;
            }
            let (system, f) = implicit_system(model, &x, &v, Drag::AtIterate, control, he);
            let g: Vec<Vec3> =
                (0..n).map(|i| if model.fixed[i] { Vec3::ZERO } else { f[i] * (he * he) - offset[i] * model.mass[i] }).collect();
            if iteration == 0 {
                contacts.select(&soa(&x), &soa(&g));
            }
            let (dx, _, ay) = system.solve_constrained(&g, &mut contacts, &x, tolerance);
            report.iterations += 1;
            let mut largest = (0.0f32, 0.0f32);
            for i in (0..n).filter(|&i| !model.fixed[i]) {
                offset[i] += dx[i];
                x[i] = target[i] + offset[i];
                largest = (largest.0.max(dx[i].length()), largest.1.max(x[i].abs().max_element()));
            }
            last = largest.0;
            contacts.update(&soa(&ay));
            if largest.0 <= 4.0 * f32::EPSILON * largest.1 {
                converged = true;
                break;
            }
        }
        report.converged &= converged;
        report.last_correction = report.last_correction.max(last);
        for i in (0..n).filter(|&i| !model.fixed[i]) {
            v[i] = v_hat[i] + offset[i] / he;
        }
        // 3. The history, the new state, then contacts.
        let past = Bdf2History {
            positions: std::mem::replace(&mut state.positions, x),
            velocities: std::mem::replace(&mut state.velocities, v),
            step: h,
        };
        let past = history.insert(past);
        let resting = impacts(model, h, he);
        let State { positions: x, velocities: v, .. } = &mut *state;
        let mut velocities = soa(v);
        contacts.respond(model, &soa(x), &mut velocities, h, he, |i, x, v| {
            past.positions[i] = x - v * h;
            past.velocities[i] = v;
        });
        velocities.store(v);
        for i in 0..n {
            if model.fixed[i] || !contact::may_touch(&model.environment, x[i]) {
                continue;
            }
            let before = (x[i], v[i]);
            contact::resolve_particle_scaled(&model.environment, &mut x[i], &mut v[i], resting, h / he);
            if (x[i], v[i]) != before {
                past.positions[i] = x[i] - v[i] * h;
                past.velocities[i] = v[i];
            }
        }
    }
    report
}

/// Where an implicit step takes the drag: at the iterate's velocity (BDF2), or at v_n and
/// linearised about it (backward Euler's one iteration: f(v_n) − D (v − v_n), with v = 0 for
/// the free particles at x_n, adds D v_n).
enum Drag<'a> {
    AtIterate,
    LinearisedAbout(&'a [Vec3]),
}

/// The forces f(x, v) on every particle (gravity, air damping, springs with their damping,
/// drag, grab) and the system M (1 + h c_air) + h D + h² K at (x, v): each spring's exact
/// stiffness and damping blocks, the drag's damping c n nᵀ (a third of each triangle's on each
/// corner), the grab's h c + h² k.
fn implicit_system<'a>(model: &'a Model, x: &[Vec3], v: &[Vec3], drag: Drag, control: &Control, h: f32) -> (System<'a>, Vec<Vec3>) {
    let n = model.particle_count();
    let env = &model.environment;
    let mut f: Vec<Vec3> = (0..n).map(|i| forces::body_force(env, model.mass[i], v[i])).collect();
    let mut diagonal: Vec<Mat3> = (0..n).map(|i| Mat3::from_diagonal(Vec3::splat(model.mass[i] * (1.0 + h * env.air.damping)))).collect();
    let mut springs = Vec::with_capacity(model.springs.len());
    for (s, spring) in model.springs.iter().enumerate() {
        let (a, b) = (spring.a as usize, spring.b as usize);
        let m = model.materials.get(spring.kind);
        let force = forces::spring_force(model, s, |i| x[i], |i| v[i]);
        (f[a], f[b]) = (f[a] + force, f[b] - force);
        let frame = SpringFrame::new(x[a], x[b]);
        let block = damping_block(frame, m.damping) * h + stiffness_block(frame, spring.rest, m.stiffness) * (h * h);
        diagonal[a] += block;
        diagonal[b] += block;
        springs.push((a, b, block));
    }
    if forces::drag_on(model) {
        let at = match drag {
            Drag::AtIterate => v,
            Drag::LinearisedAbout(about) => about,
        };
        for (t, corners) in model.triangles.iter().enumerate() {
            let Some(terms) = forces::drag_terms(model, t, control.wind_velocity, |i| x[i], |i| at[i]) else { continue };
            let (normal, c) = (terms.normal, terms.damping / 3.0);
            for i in corners.map(|i| i as usize) {
                f[i] += terms.force / 3.0;
                if let Drag::LinearisedAbout(about) = drag {
                    f[i] += c * normal.dot(about[i]) * normal;
                }
                diagonal[i] += outer(normal) * (h * c);
            }
        }
    }
    if let Some(grab) = control.grab.filter(|g| !model.fixed[g.particle as usize]) {
        let i = grab.particle as usize;
        f[i] += forces::grab_force(&grab, x[i], v[i]);
        diagonal[i] += Mat3::from_diagonal(Vec3::splat(h * grab.damping + h * h * grab.stiffness));
    }
    (System { model, diagonal, springs }, f)
}

/// A = diag blocks + Σ over springs of their block B on (a, a), (b, b) and −B on (a, b), (b, a),
/// restricted to the free particles.
struct System<'a> {
    model: &'a Model,
    diagonal: Vec<Mat3>,
    springs: Vec<(usize, usize, Mat3)>,
}

impl System<'_> {
    /// A p for p zero on the fixed particles.
    fn times(&self, p: &[DVec3]) -> Vec<DVec3> {
        let mut q: Vec<DVec3> = self.diagonal.iter().zip(p).map(|(d, p)| d.as_dmat3() * *p).collect();
        for &(a, b, block) in &self.springs {
            let block = block.as_dmat3();
            q[a] -= block * p[b];
            q[b] -= block * p[a];
        }
        for (q, &fixed) in q.iter_mut().zip(&self.model.fixed) {
            if fixed {
                *q = DVec3::ZERO;
            }
        }
        q
    }

    /// Δx with A Δx = b under the resting contacts' constraints at the iterate `at`
    /// ([`ContactFilter`]): their prescribed correction z, and the free part y from
    /// S A S y = S (b − A z) by [`Self::solve`] with the filter; Δx = z + y. Also returns A y
    /// (the constraints' forces follow from it, [`ContactFilter::update`]).
    fn solve_constrained(
        &self,
        b: &[Vec3],
        contacts: &mut ContactFilter,
        at: &[Vec3],
        tolerance: f64,
    ) -> (Vec<Vec3>, LinearSolve, Vec<Vec3>) {
        let mut z = soa(&vec![Vec3::ZERO; b.len()]);
        contacts.prescribe(&soa(at), &mut z);
        let z: Vec<DVec3> = (0..b.len()).map(|i| z.get(i).as_dvec3()).collect();
        let az = self.times(&z);
        let free: Vec<Vec3> = b.iter().zip(&az).map(|(b, az)| (b.as_dvec3() - *az).as_vec3()).collect();
        contacts.record(&soa(&free));
        let (y, report) = self.solve(&free, tolerance, &|v| contacts.filter_f64(v));
        let ay = self.times(&y.iter().map(|y| y.as_dvec3()).collect::<Vec<_>>()).iter().map(|q| q.as_vec3()).collect();
        let dx = y.iter().zip(&z).map(|(y, z)| (y.as_dvec3() + *z).as_vec3()).collect();
        (dx, report, ay)
    }

    /// Δx with S A S Δx = S b (S the projection `filter`) to a relative residual `tolerance`
    /// by plain conjugate gradients.
    fn solve(&self, b: &[Vec3], tolerance: f64, filter: &dyn Fn(&mut [DVec3])) -> (Vec<Vec3>, LinearSolve) {
        let dot = |a: &[DVec3], b: &[DVec3]| a.iter().zip(b).map(|(a, b)| a.dot(*b)).sum::<f64>();
        let mut b: Vec<DVec3> = b.iter().map(|b| b.as_dvec3()).collect();
        filter(&mut b);
        let mut x = vec![DVec3::ZERO; b.len()];
        let (mut r, mut p) = (b.clone(), b.clone());
        let (b2, mut r2) = (dot(&b, &b), dot(&b, &b));
        let mut iterations = 0;
        while r2 > tolerance * tolerance * b2 && iterations < 100_000 {
            let mut q = self.times(&p);
            filter(&mut q);
            let pq = dot(&p, &q);
            if pq.is_nan() || pq <= 0.0 {
                break; // at f64's rounding of A p: the residual can go no lower
            }
            let alpha = r2 / pq;
            x.iter_mut().zip(&p).for_each(|(x, p)| *x += *p * alpha);
            r.iter_mut().zip(&q).for_each(|(r, q)| *r -= *q * alpha);
            let next = dot(&r, &r);
            p.iter_mut().zip(&r).for_each(|(p, r)| *p = *r + *p * (next / r2));
            r2 = next;
            iterations += 1;
        }
        let free = |i: &usize| !self.model.fixed[*i];
        // Row sums of |A| (couplings to fixed particles included: a bound only grows).
        let mut rows: Vec<f64> = self.diagonal.iter().map(|d| row_sum(*d)).collect();
        for &(a, b, block) in &self.springs {
            rows[a] += row_sum(block);
            rows[b] += row_sum(block);
        }
        let report = LinearSolve {
            iterations,
            rhs_norm: b2.sqrt(),
            solution_norm: dot(&x, &x).sqrt(),
            matrix_norm: (0..b.len()).filter(free).map(|i| rows[i]).fold(0.0, f64::max),
            smallest_mass: (0..b.len()).filter(free).map(|i| self.model.mass[i] as f64).fold(f64::INFINITY, f64::min),
            relative_residual: if b2 > 0.0 { (r2 / b2).sqrt() } else { 0.0 },
        };
        (x.iter().map(|x| x.as_vec3()).collect(), report)
    }
}

/// The largest absolute row sum of a 3 × 3 block.
fn row_sum(m: Mat3) -> f64 {
    let t = m.as_dmat3().abs().transpose();
    [t.x_axis, t.y_axis, t.z_axis].map(|row| row.x + row.y + row.z).into_iter().fold(0.0, f64::max)
}

/// `v` as struct-of-arrays (what [`ContactFilter`] reads and writes).
fn soa(v: &[Vec3]) -> Soa {
    let mut s = Soa::default();
    s.load(v);
    s
}
