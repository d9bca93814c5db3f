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

use super::{IntegrationParameters, Integrator, IntegratorKind, StepStats};
use crate::colouring::Colouring;
use crate::contact;
use crate::control::{Control, Grab};
use crate::forces::{self, ForceBuffers, ForceSet};
use crate::model::Model;
use crate::parallel;
use crate::state::State;

/// XPBD with `substeps` substeps per step and `iterations` coloured Gauss-Seidel sweeps per
/// substep (Macklin, Müller & Chentanez 2016, "XPBD: position-based simulation of compliant
/// constrained dynamics", eq. 18 and 26 with damping γ = α β / h, α = 1/ks, β = kd).
#[derive(Debug, Default)]
pub struct Xpbd {
    buffers: ForceBuffers,
    /// Positions at the start of the substep.
    previous: Vec<Vec3>,
    /// Positions predicted from velocities, before constraints.
    predicted: Vec<Vec3>,
    lambda: Vec<f32>,
}

impl Integrator for Xpbd {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Xpbd
    }

    fn step(&mut self, model: &Model, state: &mut State, control: &Control, params: &IntegrationParameters, dt: f32) -> StepStats {
        let substeps = params.substeps.max(1);
        let iterations = params.iterations.max(1);
        let h = dt / substeps as f32;
        for _ in 0..substeps {
            self.substep(model, state, control, iterations, h);
        }
        StepStats { substeps, iterations: substeps * iterations, residual: 0.0 }
    }
}

impl Xpbd {
    fn substep(&mut self, model: &Model, state: &mut State, control: &Control, iterations: u32, h: f32) {
        let n = model.particle_count();
        self.previous.resize(n, Vec3::ZERO);
        self.predicted.resize(n, Vec3::ZERO);
        self.lambda.resize(model.springs.len(), 0.0);
        self.lambda.fill(0.0);

        forces::accumulate(model, &state.positions, &state.velocities, control, ForceSet::EXTERNAL, &mut self.buffers);
        self.predict(model, state, h);
        let mut grab_lambda = Vec3::ZERO;
        for _ in 0..iterations {
            project_springs(model, &mut state.positions, &self.previous, &mut self.lambda, h);
            if let Some(grab) = control.grab {
                project_grab(model, &grab, &mut state.positions, &self.previous, &mut grab_lambda, h);
            }
        }
        // v = (x − x_prev) / h, written as v_pred + (x − x_pred) / h: the same in exact
        // arithmetic, but free of the f32 rounding of x_prev + h v at large coordinates,
        // which otherwise quantises v to ulp(x) / h every substep.
        let predicted = &self.predicted;
        let fixed = &model.fixed;
        let positions = &state.positions;
        parallel::for_each_mut(&mut state.velocities, |i, v| {
            if !fixed[i] {
                *v += (positions[i] - predicted[i]) / h;
            }
        });
        contact::resolve(&model.environment, fixed, &mut state.positions, &mut state.velocities, super::resting_speed(model, h));
    }

    /// v += h f_ext / m; x_prev = x; x += h v; x_pred = x (fixed particles drift with their
    /// velocity).
    fn predict(&mut self, model: &Model, state: &mut State, h: f32) {
        let force = &self.buffers.total;
        let inv_mass = &model.inv_mass;
        parallel::for_each_mut2(&mut self.previous, &mut state.velocities, |i, prev, v| {
            *v += force[i] * (inv_mass[i] * h);
            *prev = state.positions[i];
        });
        let velocities = &state.velocities;
        parallel::for_each_mut2(&mut state.positions, &mut self.predicted, |i, x, pred| {
            *x += velocities[i] * h;
            *pred = *x;
        });
    }
}

/// Raw pointer to the positions, shared by the tasks of one colour.
#[derive(Clone, Copy)]
struct SharedPositions(*mut Vec3);
// SAFETY: only used within one colour, whose springs touch pairwise disjoint particles
// (Colouring guarantees it for every colour but the overflow colour, which runs serially).
unsafe impl Send for SharedPositions {}
unsafe impl Sync for SharedPositions {}

/// Springs per parallel task in a sweep (a projection costs tens of nanoseconds).
const SWEEP_CHUNK: usize = 1024;
/// Smallest colour swept in parallel.
const PARALLEL_COLOUR: usize = 4096;

/// One coloured Gauss-Seidel sweep over every spring.
fn project_springs(model: &Model, x: &mut [Vec3], previous: &[Vec3], lambda: &mut [f32], h: f32) {
    let colouring: &Colouring = model.colouring();
    let shared = SharedPositions(x.as_mut_ptr());
    let lambda_ptr = SharedLambda(lambda.as_mut_ptr());
    for c in 0..colouring.colour_count() {
        // Model::new stores springs sorted by colour: this colour is a contiguous run.
        let range = colouring.ranges[c] as usize..colouring.ranges[c + 1] as usize;
        let run = |s: usize| {
            // SAFETY: springs of one colour touch disjoint particles and have distinct indices.
            unsafe { project_spring(model, shared, previous, lambda_ptr, s, h) }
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

/// Projects spring `s` (distance constraint C = l − L0 with compliance 1/ks and damping kd):
/// Δλ = −(ks h² C + λ + kd h ∇C·(x − x_prev)) / ((ks h² + kd h) w + 1), Δx_i = w_i ∇_i C Δλ,
/// which is XPBD's update multiplied through by ks h² so that ks = 0 is well defined.
///
/// # Safety
/// No other thread may touch spring `s`'s particles or λ while this runs.
unsafe fn project_spring(model: &Model, x: SharedPositions, previous: &[Vec3], lambda: SharedLambda, s: usize, h: f32) {
    let spring = model.springs[s];
    let (a, b) = (spring.a as usize, spring.b as usize);
    let (wa, wb) = (model.inv_mass[a], model.inv_mass[b]);
    let w = wa + wb;
    if w == 0.0 {
        return;
    }
    // SAFETY: a and b are in range (model invariant) and exclusively ours (caller's contract).
    let (xa, xb, l) = unsafe { (&mut *x.0.add(a), &mut *x.0.add(b), &mut *lambda.0.add(s)) };
    let d = *xb - *xa;
    let length = d.length();
    if length == 0.0 {
        return;
    }
    let e = d / length;
    let m = model.materials.get(spring.kind);
    let (k, c) = (m.stiffness * h * h, m.damping * h);
    let relative_motion = e.dot((*xb - previous[b]) - (*xa - previous[a]));
    let delta = -(k * (length - spring.rest) + *l + c * relative_motion) / ((k + c) * w + 1.0);
    *l += delta;
    *xa -= e * (wa * delta);
    *xb += e * (wb * delta);
}

/// Pulls the grabbed particle towards its target: a zero-length spring of stiffness k and
/// damping c, as a vector XPBD constraint C = x − target.
fn project_grab(model: &Model, grab: &Grab, x: &mut [Vec3], previous: &[Vec3], lambda: &mut Vec3, h: f32) {
    let i = grab.particle as usize;
    let w = model.inv_mass[i];
    if w == 0.0 {
        return;
    }
    let (k, c) = (grab.stiffness * h * h, grab.damping * h);
    let delta = -(k * (x[i] - grab.target) + *lambda + c * (x[i] - previous[i])) / ((k + c) * w + 1.0);
    *lambda += delta;
    x[i] += delta * w;
}
